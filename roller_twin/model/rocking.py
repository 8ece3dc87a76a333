"""4DOF drum-frame rocking model (drum/soil contact only; linear).

Degrees of freedom ``q = (zd, phid, zf, phif)``: drum (with the apparent soil mass merged into it)
and frame vertical displacement (m, positive DOWN, paper convention) and roll about the travel
axis (rad). y is the position along the drum axle (m, y = 0 at the drum centre); roll is signed
so that a point at +y moves down: z(y) = z + y * phi. The "right" drum end is y = +sensor_arm,
"left" is y = -sensor_arm.

Documented choices (the paper gives only Ixx_d = 400 and Ixx_f = 600 kg*m^2, ks = 58 MN/m,
cs = 180 kN*s/m, soil and drum merged in contact, and "the right and left end peak amplitudes
indicate rocking resonance occurs around 29 Hz"):

- Soil along the drum, ``soil_distribution``:

  * ``"parabolic"`` (default): ks and cs spread over the contact length Lc (default: the drum
    length L) as k(y) ∝ 1 − (2 (y − y0) / Lc)^2 — the classical contact pressure of a rigid
    footing on sand (largest at the centre, zero at the free edges, where the unconfined sand
    is soft; e.g. Terzaghi & Peck, Das: *Principles of Foundation Engineering*). The paper's
    tests were on sandy soil. Roll stiffness ks * (Lc^2/20 + y0^2).
  * ``"distributed"``: uniform Winkler support, roll stiffness ks * (Lc^2/12 + y0^2) (the
    pressure of a flexible load).
  * ``"ends"``: ks/2 at each end, roll stiffness ks * Lc^2 / 4 (the mode moves far higher).

  Coupling ks * y0 for an off-centre support (zero for a centred soil).
- Roll damping, ``roll_damping_factor`` (default 0.3) scales the roll dashpot (cs spread like ks).
  The soil dashpot of the lumped model is mostly radiation damping: with cs = 180 kN*s/m the
  vertical mode has ζ ≈ 21 %, against a few % of material damping in compacted sand. A rocking
  footing radiates far less than a vertically vibrating one at low dimensionless frequency
  (Gazetas 1991; Wolf 1994, rocking cone), so only the material part stays: factor 0.3 leaves
  the rocking mode ζ ≈ 7 %. (Factor 1 = the dashpots spread like the springs, ζ ≈ 25 %: the
  roll is then so damped that one end shows no rocking peak at all.)
- The apparent soil mass ms = ms_ratio * md moves with the drum; with ``soil_roll_inertia``
  (default) it is spread like the soil pressure (parabolic: ms * Lc^2/20; uniform for
  "distributed" and "ends", ms * Lc^2/12 — the soil under the drum moves along its whole
  length) plus ms y0^2, added to the drum roll inertia.
- Mounts: the drum-frame mounts (total kdf, loss factor eta) sit at the drum end plates, two
  halves at y = +-a, a = ``mount_arm`` (default L/2): roll stiffness kdf * a^2. Mount damping is
  hysteretic, cdf = kdf * eta / Omega (complex stiffness kdf * (1 + i eta)).
- Excitation: the eccentric force Fe = m0e0 Omega^2 sin(theta) acts at y = ``eccentric_offset``
  (an asymmetry along the axle; without any asymmetry a symmetric roller does not rock). It gives
  a roll moment Fe * eccentric_offset. A soil offset y0 is a second, independent asymmetry.
- End sensors at y = +-``sensor_arm`` (default L/2, the non-rotating drum end mounts).

What the defaults give (DD138, L = 2.13 m, m0e0 0.98): undamped modes 4.2 (frame bounce), 10.9
(frame roll), 22.2 (vertical) and 29.5 Hz (drum rocking; phase resonance 29.5 Hz, roll amplitude
peak 29.8 Hz); the end amplitudes (|acc|/Omega^2 at y = +-L/2, the paper's Fig. 7 quantity)
peak at 30.3 Hz (the end on the eccentric's side) and 28.4 Hz (the other end) — the paper's
"around 29 Hz". For comparison (all else default): uniform soil 33.4 Hz mode / end peaks
34.5 and 31.8 Hz; uniform soil and factor 1 33.4 Hz with a single end
peak at 37.0 Hz; parabolic soil with factor 1: 29.5 Hz mode, one end peak at 31.1 Hz; no soil
roll inertia: 31.8 Hz; soil at the drum ends: 54 Hz.

Frequency domain: a force amplitude F e^{i Omega t} (Fe = Im(...)) gives q = Im(Q e^{i Omega t});
:func:`frequency_response` returns the complex amplitudes Q. Time domain: :func:`simulate`
integrates the full equations (gravity included, from rest at the static equilibrium or from the
periodic steady state) with scipy's DOP853.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import eigh

from ..params import param, record_from_params, record_params, validate_record
from .machine import DD138, ECCENTRIC_MOMENT_LOW, MachineParams
from .soil import MS_RATIO

__all__ = ["RockingModel", "RockingResponse", "RockingSimulation", "ROCKING_PARAMS",
           "natural_frequencies", "frequency_response", "rocking_resonance", "simulate"]

DOF_NAMES = ("drum_vertical", "drum_roll", "frame_vertical", "frame_roll")

@dataclass(frozen=True)
class RockingModel:
    """Parameters of the 4DOF contact model (see the module docstring for the choices); each
    field but ``machine`` declares its parameter (``ROCKING_PARAMS``)."""

    machine: MachineParams = DD138
    ks: float = param(58.0e6, "soil stiffness (paper Fig. 7: 58 MN/m)", "N/m", min=0.0,
                      min_exclusive=True)
    cs: float = param(180.0e3, "soil damping (paper Fig. 7: 180 kN*s/m)", "N*s/m", min=0.0)
    ms_ratio: float = param(MS_RATIO, "apparent soil mass / drum mass", "", min=0.0, max=5.0)
    contact_length: float = param(0.0, "length of drum-soil contact Lc (0: the drum length)", "m",
                                  min=0.0, max=5.0)
    soil_distribution: str = param(
        "parabolic", "soil along the drum: parabolic over Lc (rigid drum on sand), uniform over "
        "Lc, or ks/2 at each end", choices=("parabolic", "distributed", "ends"))
    soil_roll_inertia: bool = param(True, "spread the apparent soil mass along Lc like the soil "
                                    "pressure (adds to the drum roll inertia)")
    soil_offset: float = param(0.0, "centre of the soil support along the axle y0", "m", min=-2.5,
                               max=2.5)
    mount_arm: float = param(0.0, "half distance between the two mount groups a (0: L/2)", "m",
                             min=0.0, max=5.0)
    eccentric_offset: float = param(0.1, "position of the eccentric force along the axle", "m",
                                    min=-2.5, max=2.5)
    sensor_arm: float = param(0.0, "position of the end sensors (+-) along the axle (0: L/2)", "m",
                              min=0.0, max=5.0)
    roll_damping_factor: float = param(
        0.3, "soil roll damping relative to the dashpots spread like ks (< 1: rocking footings "
        "radiate far less than vertical ones; 0.3 keeps ~material damping)", "", min=0.0, max=10.0)

    def __post_init__(self):
        validate_record(self, "RockingModel")

    @classmethod
    def from_params(cls, values: Mapping[str, Any], prefix: str = "rocking.",
                    machine: MachineParams = DD138) -> "RockingModel":
        """Build from flat parameters ``prefix + name`` (others ignored, unknown ones rejected)."""
        mine = {k: v for k, v in values.items() if k.startswith(prefix)}
        return record_from_params(cls, mine, source="rocking parameters", prefix=prefix,
                                  machine=machine)

    # geometry with defaults resolved -------------------------------------------------------
    @property
    def lc(self) -> float:
        """Contact length, m."""
        return self.contact_length or self.machine.drum_length

    @property
    def a(self) -> float:
        """Mount lever arm, m."""
        return self.mount_arm or 0.5 * self.machine.drum_length

    @property
    def arm(self) -> float:
        """End sensor position, m."""
        return self.sensor_arm or 0.5 * self.machine.drum_length

    @property
    def soil_mass(self) -> float:
        return self.ms_ratio * self.machine.drum_mass

    def _spread(self) -> float:
        """Second moment per unit total of the soil support about y0: Lc^2/20 (parabolic),
        Lc^2/12 (uniform) or Lc^2/4 (ends)."""
        return self.lc ** 2 / {"parabolic": 20.0, "distributed": 12.0, "ends": 4.0}[self.soil_distribution]

    def _mass_spread(self) -> float:
        """Second moment per unit mass of the apparent soil mass about y0: like the soil
        pressure for the parabolic support, uniform (Lc^2/12) otherwise."""
        return self.lc ** 2 / (20.0 if self.soil_distribution == "parabolic" else 12.0)

    # matrices --------------------------------------------------------------------------------
    def mass_matrix(self) -> np.ndarray:
        m, ms, y0 = self.machine, self.soil_mass, self.soil_offset
        M = np.diag([m.drum_mass, m.drum_roll_inertia, m.frame_mass, m.frame_roll_inertia])
        M[0, 0] += ms
        if self.soil_roll_inertia:
            M[0, 1] += ms * y0
            M[1, 0] += ms * y0
            M[1, 1] += ms * (self._mass_spread() + y0 ** 2)
        return M

    def soil_matrix(self, k: float, roll_factor: float = 1.0) -> np.ndarray:
        """Soil support of total value k (stiffness or damping) as a 4x4 matrix; ``roll_factor``
        scales the roll term about the soil centre (the parallel-axis part k y0^2 is kept)."""
        y0 = self.soil_offset
        S = np.zeros((4, 4))
        S[0, 0] = k
        S[0, 1] = S[1, 0] = k * y0
        S[1, 1] = k * (roll_factor * self._spread() + y0 ** 2)
        return S

    def mount_matrix(self, k: float) -> np.ndarray:
        """Mounts of total value k (two halves at +-a) as a 4x4 matrix."""
        a2 = self.a ** 2
        B = np.array([[1.0, 0, -1.0, 0], [0, a2, 0, -a2], [-1.0, 0, 1.0, 0], [0, -a2, 0, a2]])
        return k * B

    def stiffness_matrix(self) -> np.ndarray:
        return self.soil_matrix(self.ks) + self.mount_matrix(self.machine.mount_stiffness)

    def damping_matrix(self, omega: float) -> np.ndarray:
        """Viscous damping at excitation circular frequency omega (rad/s): soil cs plus the
        mounts' equivalent cdf = kdf eta / omega."""
        return self.soil_matrix(self.cs, self.roll_damping_factor) + \
            self.mount_matrix(self.machine.mount_damping(omega))

    def force_vector(self) -> np.ndarray:
        """Generalised load of a unit downward eccentric force (per N)."""
        return np.array([1.0, self.eccentric_offset, 0.0, 0.0])

    def gravity_load(self) -> np.ndarray:
        """Weight of drum + soil and frame as a generalised load (N, N*m; down positive)."""
        return self.machine.gravity * self.mass_matrix() @ np.array([1.0, 0.0, 1.0, 0.0])

    def static_displacement(self) -> np.ndarray:
        """Static equilibrium q under gravity (m, rad; down positive)."""
        return np.linalg.solve(self.stiffness_matrix(), self.gravity_load())


ROCKING_PARAMS = record_params(RockingModel)


@dataclass
class RockingResponse:
    """Complex amplitudes vs frequency: q(t) = Im(Q e^{i Omega t}), Fe = m0e0 Omega^2 sin(Omega t).

    ``q`` has shape (n_freq, 4) in the order (zd m, phid rad, zf m, phif rad), z down.
    Peak acceleration / Omega^2 equals the displacement amplitude |Q| (the paper's Figs. 5, 7).
    """

    frequency: np.ndarray
    eccentric_moment: float
    q: np.ndarray
    model: RockingModel

    def point(self, y: float, body: str = "drum") -> np.ndarray:
        """Complex vertical amplitude (m, down) of the drum or frame at axle position y."""
        i = 0 if body == "drum" else 2
        return self.q[:, i] + y * self.q[:, i + 1]

    @property
    def drum_right(self) -> np.ndarray:
        return self.point(+self.model.arm)

    @property
    def drum_left(self) -> np.ndarray:
        return self.point(-self.model.arm)

    def phase_lag(self, y: float = 0.0, body: str = "drum") -> np.ndarray:
        """Lag (rad, in [0, 2 pi)) of the displacement at y behind the eccentric force; equals
        the paper's phi_bot (eccentric lowest -> drum lowest) in steady state."""
        return np.mod(-np.angle(self.point(y, body)), 2 * math.pi)


def natural_frequencies(model: RockingModel) -> tuple[np.ndarray, np.ndarray]:
    """Undamped natural frequencies (Hz, ascending) and mass-normalised mode shapes (columns)."""
    w2, vec = eigh(model.stiffness_matrix(), model.mass_matrix())
    return np.sqrt(np.clip(w2, 0.0, None)) / (2 * math.pi), vec


def frequency_response(model: RockingModel, frequencies, eccentric_moment: float
                       ) -> RockingResponse:
    """Steady-state complex amplitudes at each excitation frequency (Hz, > 0)."""
    f = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ValueError("frequencies must be finite and > 0 Hz")
    if not (math.isfinite(eccentric_moment) and eccentric_moment >= 0):
        raise ValueError(f"eccentric moment must be finite and >= 0, got {eccentric_moment!r}")
    M, K = model.mass_matrix(), model.stiffness_matrix()
    b = model.force_vector()
    q = np.empty((f.size, 4), dtype=complex)
    for i, fi in enumerate(f):
        w = 2 * math.pi * fi
        A = K + 1j * w * model.damping_matrix(w) - w * w * M
        q[i] = np.linalg.solve(A, eccentric_moment * w * w * b)
    return RockingResponse(f, eccentric_moment, q, model)


def rocking_resonance(model: RockingModel, f_min: float = 15.0, f_max: float = 50.0,
                      step: float = 0.02, eccentric_moment: float = ECCENTRIC_MOMENT_LOW) -> dict[str, float]:
    """Where the rocking shows, in Hz:

    - ``natural``: undamped natural frequency of the rocking (drum-roll dominated) mode,
    - ``phase``: phase resonance, the drum roll lagging the roll moment by 90 degrees,
    - ``roll_peak``: peak of the drum roll amplitude under eccentric excitation (~Omega^2 load),
    - ``right_end_peak`` / ``left_end_peak``: the rocking peak of the vertical amplitude at the
      drum ends y = +-sensor_arm (the paper's Fig. 7 quantity): the local maximum closest to
      ``natural`` among those above the midpoint between the vertical drum mode and the
      rocking mode (NaN when that end shows no rocking peak, e.g. under heavy roll damping),
    - ``end_peaks_mean``: their mean (NaN if either is missing).
    """
    if not 0 < f_min < f_max or not step > 0:
        raise ValueError("need 0 < f_min < f_max and step > 0")
    freqs, shapes = natural_frequencies(model)
    M = model.mass_matrix()
    # mass-normalised shapes: the drum-roll share of each mode's kinetic energy
    drum_roll_energy = M[1, 1] * shapes[1] ** 2
    drum_vertical_energy = M[0, 0] * shapes[0] ** 2
    f_rock = float(freqs[int(np.argmax(drum_roll_energy))])
    f_vert = float(freqs[int(np.argmax(drum_vertical_energy))])
    f = np.arange(f_min, f_max + 0.5 * step, step)
    r = frequency_response(model, f, eccentric_moment)
    lag = np.mod(-np.angle(r.q[:, 1] * np.sign(model.eccentric_offset or 1.0)), 2 * math.pi)
    cross = np.nonzero((lag[:-1] < math.pi / 2) & (lag[1:] >= math.pi / 2))[0]
    phase = math.nan
    if cross.size:
        j = cross[0]
        phase = float(f[j] + (math.pi / 2 - lag[j]) / (lag[j + 1] - lag[j]) * (f[j + 1] - f[j]))

    def end_peak(a):
        a = np.abs(a)
        j = np.nonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:]))[0] + 1
        j = j[f[j] > 0.5 * (f_vert + f_rock)]
        if not j.size:
            return math.nan
        k = j[int(np.argmin(np.abs(f[j] - f_rock)))]
        # parabola through the neighbours
        y0, y1, y2 = a[k - 1], a[k], a[k + 1]
        den = y0 - 2 * y1 + y2
        return float(f[k] + (0.5 * (y0 - y2) / den * step if den < 0 else 0.0))

    right, left = end_peak(r.drum_right), end_peak(r.drum_left)
    return {
        "natural": f_rock,
        "phase": phase,
        "roll_peak": float(f[int(np.argmax(np.abs(r.q[:, 1])))]),
        "right_end_peak": right,
        "left_end_peak": left,
        "end_peaks_mean": 0.5 * (right + left),
    }


@dataclass
class RockingSimulation:
    """Time history: ``t`` (s), ``q``/``qd``/``qdd`` (n, 4) displacement, velocity, acceleration
    (z down, m; roll rad), ``contact_force`` (N, compression positive; the linear contact model
    allows negative values, which flag where the contact assumption breaks)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    contact_force: np.ndarray
    model: RockingModel

    def point(self, y: float, body: str = "drum", derivative: int = 0) -> np.ndarray:
        """Vertical displacement (0), velocity (1) or acceleration (2) of the drum/frame at y."""
        x = (self.q, self.qd, self.qdd)[derivative]
        i = 0 if body == "drum" else 2
        return x[:, i] + y * x[:, i + 1]


def simulate(model: RockingModel, frequency: float, eccentric_moment: float, duration: float,
             sample_rate: float = 2000.0, start: str = "static", theta0: float = 0.0,
             initial_displacement=None, initial_velocity=None,
             rtol: float = 1e-9, atol: float = 1e-12) -> RockingSimulation:
    """Integrate M q'' + C q' + K q = g M e + Fe b, Fe = m0e0 Omega^2 sin(Omega t + theta0),
    at constant frequency (Hz), sampled at ``sample_rate``. ``start``: "static" (at rest at the
    static equilibrium, eccentric starting abruptly) or "steady" (on the periodic steady state,
    so no transient: a check of time integration against :func:`frequency_response`);
    ``initial_displacement``/``initial_velocity`` (4 values) are added to that start state
    (e.g. a mode shape for a free-vibration check).
    Contact force Fc = soil spring + dashpot - soil inertia share (Eq. 3 with rocking terms)."""
    for name, v in (("frequency", frequency), ("duration", duration), ("sample_rate", sample_rate)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    if not (math.isfinite(eccentric_moment) and eccentric_moment >= 0):
        raise ValueError(f"eccentric moment must be finite and >= 0, got {eccentric_moment!r}")
    if start not in ("static", "steady"):
        raise ValueError(f"start must be 'static' or 'steady', got {start!r}")
    w = 2 * math.pi * frequency
    M, C, K = model.mass_matrix(), model.damping_matrix(w), model.stiffness_matrix()
    Minv = np.linalg.inv(M)
    b, p0 = model.force_vector(), model.gravity_load()
    q_static = model.static_displacement()
    amp = eccentric_moment * w * w

    def rhs(t, y):
        q, qd = y[:4], y[4:]
        fe = amp * math.sin(w * t + theta0)
        return np.concatenate([qd, Minv @ (p0 + fe * b - C @ qd - K @ q)])

    q0, v0 = q_static.copy(), np.zeros(4)
    if start == "steady":
        Q = frequency_response(model, [frequency], eccentric_moment).q[0] * np.exp(1j * theta0)
        q0 = q0 + Q.imag
        v0 = (1j * w * Q).imag
    for name, extra, target in (("initial_displacement", initial_displacement, q0),
                                ("initial_velocity", initial_velocity, v0)):
        if extra is not None:
            extra = np.asarray(extra, dtype=float)
            if extra.shape != (4,) or not np.all(np.isfinite(extra)):
                raise ValueError(f"{name} must be 4 finite numbers (zd, phid, zf, phif)")
            target += extra
    n = int(math.floor(duration * sample_rate + 1e-9)) + 1
    t = np.arange(n) / sample_rate
    sol = solve_ivp(rhs, (0.0, t[-1]), np.concatenate([q0, v0]), method="DOP853", t_eval=t,
                    rtol=rtol, atol=atol)
    if not sol.success:  # pragma: no cover - linear system, should not happen
        raise RuntimeError(f"rocking integration failed: {sol.message}")
    q, qd = sol.y[:4].T, sol.y[4:].T
    fe = amp * np.sin(w * t + theta0)
    qdd = (Minv @ (p0[:, None] + np.outer(b, fe) - C @ qd.T - K @ q.T)).T
    # contact force on the drum: soil spring + dashpot acting on the merged drum, minus the
    # apparent soil mass's own inertia and weight (vertical row of Eq. 3)
    ms, g = model.soil_mass, model.machine.gravity
    S_k, S_c = model.soil_matrix(model.ks), model.soil_matrix(model.cs, model.roll_damping_factor)
    fc = (S_k[0] @ q.T + S_c[0] @ qd.T) + ms * (qdd[:, 0] + model.soil_offset * qdd[:, 1]
                                               * model.soil_roll_inertia - g)
    return RockingSimulation(t, q, qd, qdd, fc, model)
