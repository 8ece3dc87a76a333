"""Stepping roller–soil simulator for the ROS node (and for closed-loop studies).

:class:`RollerSimulator` advances the 3DOF (or 2DOF) model sample by sample at ``sample_rate``
and returns :class:`~roller_twin.streams.VibrationBlock` / :class:`~roller_twin.streams.TruthBlock`
records (REP 103: positive UP, SI). Sample k of a block is the exact state at
t_k = (first_index + k) / sample_rate; accelerations are the true ones from the equations of
motion at those instants (gravity excluded, i.e. kinematic accelerations), not differences.

Inputs on the interval [t_k, t_{k+1}) are held constant: m0e0 (from the commands, through
the actuator's rate limit if one is given: its mean over the interval) and soil ks/cs taken
from the profile at x_k = x_0 + v·k/sample_rate. The eccentric speed follows the commands; with
an actuator it ramps linearly over the interval from its value at t_k with the actuator's exact
mean, so θ = ∫Ω dt is exact at the samples and never jumps, and the eccentric force includes
the tangential term −m0e0 Ω̇ cos θ of the ramp (:func:`.kernel.eccentric_force`; ≈ 73 N at the
default 5 Hz/s slew with m0e0 2.32 kg·m). Without an actuator a command changes Ω at once. Contact switches inside an interval are located
exactly by the event-locating integrator (:mod:`.kernel`).

With a ``site`` (:class:`.site.Site`) the drum follows the site's pass plan instead: ks/cs at
sample k are those of the cells under the drum at t_k (the site's compaction state), the truth
carries the path distance, the signed speed and the lift-frame position (``site_x``,
``site_y``), and after every block the contact force loads the cells (:mod:`.compaction`).

A block of n samples (:meth:`RollerSimulator.advance`) is a few compiled passes, each over the
whole block: the actuator's ramps (:mod:`.ramp`), the per-sample inputs Ω, Ω̇, θ, x
(:mod:`.block_inputs`), the soil at x (the profile, :mod:`.profile_kernel`), the integration
of the n intervals (:mod:`.block_run`), the sensors (:mod:`.sensor_kernel`) and the message
channels (:mod:`.block_outputs`); the arrays of the records are those passes' own results.
"""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from ..params import ParamError
from ..streams import TruthBlock, VibrationBlock
from .block_inputs import block_inputs
from .block_outputs import (ANGLE, DRUM_UP, DRUM_V, DRUM_Z, FC_TRUTH, FC_VIB, FRAME_UP, FRAME_Z, SOIL_MASS, SOIL_Z,
                            SPEED, block_rows)
from .block_run import run_block
from .daq import SimulatedDaq
from .integrate import ModelSetup, run_rk4, wrap_angle
from .machine import DD138, MachineParams
from .profile import SoilProfile
from .profile_kernel import soil_valid
from .segments import TWO_PI
from .sensor_chain import SensorChain
from .soil import SoilParams

__all__ = ["RollerSimulator"]

#: switching events a block keeps (the simulator reports none; the integrator counts them all)
_EVENTS_KEPT = 16
#: the channels a simulator does not have (drum and frame roll: the rocking model's); size 0,
#: so one array serves every record
_NO_SAMPLES = np.zeros(0)


def _number(name, value, *, positive=False, nonneg=False):
    if isinstance(value, bool):
        raise ParamError([f"{name} = {value!r}: must be a number"])
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParamError([f"{name} = {value!r}: must be a number"]) from None
    if not math.isfinite(v):
        raise ParamError([f"{name} = {value!r}: must be finite"])
    if positive and v <= 0:
        raise ParamError([f"{name} = {v:g}: must be > 0"])
    if nonneg and v < 0:
        raise ParamError([f"{name} = {v:g}: must be >= 0"])
    return v


class RollerSimulator:
    """Roller on soil, advanced in blocks of samples.

    machine, soil: constants; model "3dof" (loss of contact) or "2dof" (contact only).
    frequency (Hz, > 0) and eccentric_moment (kg·m, ≥ 0): initial excitation (with an
    ``actuator`` these are its initial targets; its own current values are the start values).
    travel_speed (m/s) with an optional ``profile`` (``ks_cs(x)``); ``sensors`` (``measure``)
    distorts the VibrationBlock accelerations (the TruthBlock stays exact). settle=True starts on
    the periodic steady state of the initial excitation (shooting, :mod:`.steady_state`) at
    eccentric angle 0, so the first samples are already steady; settle=False starts from static
    equilibrium at rest. rtol: integrator tolerance. scheme: "events" (default, event-located
    DOP853) or "rk4" (the paper's reference scheme: one fixed RK4 step per sample — 0.5 ms at
    2 kHz — with switching tested at the samples only; biases loss-of-contact peaks by 1–2 %).
    ``chain`` (:class:`.sensor_chain.SensorChain`, None: ideal): the DAQ's analog filters and
    delays applied to the continuous response before the ``sensors`` (:mod:`.daq`); the ideal
    chain leaves every sample as it was, bit for bit.
    """

    def __init__(self, machine: MachineParams = DD138, soil: SoilParams | None = None, *,
                 model: str = "3dof", sample_rate: float = 2000.0, frequency: float = 30.0,
                 eccentric_moment: float = 0.98, travel_speed: float = 0.0, profile=None,
                 sensors=None, actuator=None, start_time_ns: int = 0, settle: bool = True,
                 rtol: float = 1e-10, scheme: str = "events", site=None, chain: SensorChain | None = None):
        self._setup = ModelSetup(machine, SoilParams() if soil is None else soil, model)
        self.sample_rate = _number("sample_rate", sample_rate, positive=True)
        f = _number("frequency", frequency, positive=True)
        me = _number("eccentric_moment", eccentric_moment, nonneg=True)
        self.travel_speed = _number("travel_speed", travel_speed)
        if isinstance(start_time_ns, bool) or not isinstance(start_time_ns, (int, np.integer)):
            raise ParamError([f"start_time_ns = {start_time_ns!r}: must be an integer (ns)"])
        self.start_time_ns = int(start_time_ns)
        self.rtol = _number("rtol", rtol, positive=True)
        self._atol = self._setup.atol(self.rtol)
        if scheme not in ("events", "rk4"):
            raise ParamError([f"scheme = {scheme!r}: must be one of events, rk4"])
        self.scheme = scheme
        if profile is not None and not callable(getattr(profile, "ks_cs", None)):
            raise ParamError(["profile must provide ks_cs(x) -> (ks, cs)"])
        if sensors is not None and not callable(getattr(sensors, "measure", None)):
            raise ParamError(["sensors must provide measure(drum_acc_up, frame_acc_up)"])
        if actuator is not None and not all(callable(getattr(actuator, m, None))
                                            for m in ("set_target", "update", "ramp")):
            raise ParamError(["actuator must provide set_target(f, m0e0), update(dt) and ramp(n, dt)"])
        if chain is not None and not isinstance(chain, SensorChain):
            raise ParamError([f"chain must be a SensorChain, got {type(chain).__name__}"])
        self.chain = SensorChain() if chain is None else chain
        self._daq = None if self.chain.ideal else SimulatedDaq(self.chain, 1.0 / self.sample_rate)
        if self._daq is not None and self._daq.grid and scheme != "events":
            raise ParamError([f"scheme = {scheme!r}: the sensor chain's filters and accelerometer delays "
                              "need the continuous response (scheme events)"])
        self.profile, self.sensors, self.actuator = profile, sensors, actuator
        self.site = site
        self.model = model
        self._dt = 1.0 / self.sample_rate
        r = Fraction(10 ** 9) / Fraction(self.sample_rate)
        self._ns_per_sample = (r.numerator, r.denominator)   # ns per sample, an exact fraction
        self._soil_mass = self._setup.soil.soil_mass(self._setup.machine)
        self._index = 0
        self._x = 0.0
        self._theta = 0.0
        self._gap = np.zeros(1)
        if actuator is not None:
            actuator.set_target(f, me)
            self._freq, self._me = float(actuator.frequency), float(actuator.eccentric_moment)
        else:
            self._freq, self._me = f, me
        if site is None:
            ks0, cs0 = self._soil_at(np.array([0.0]))
        else:
            start = site.soil_at(np.array([0.0]))
            ks0, cs0 = start["ks"], start["cs"]
        self._y = self._setup.static_state(float(ks0[0]))
        self._mode = 1
        orbit = None
        if settle and self._freq > 0 and self._me > 0:
            orbit = self._settle(float(ks0[0]), float(cs0[0]))
        if self._daq is not None:
            self._start_daq(orbit, float(ks0[0]), float(cs0[0]))

    # ------------------------------------------------------------------ inputs
    def set_excitation(self, frequency: float, eccentric_moment: float) -> None:
        """Command the excitation (Hz ≥ 0, 0 = vibration off; kg·m ≥ 0). Applied from the next
        sample on (through the actuator's limits if any); θ stays continuous."""
        f = _number("frequency", frequency, nonneg=True)
        me = _number("eccentric_moment", eccentric_moment, nonneg=True)
        if self.actuator is not None:
            self.actuator.set_target(f, me)
        else:
            self._freq, self._me = f, me

    def set_travel_speed(self, speed: float) -> None:
        """Travel speed v in m/s (x = ∫v dt selects ks/cs from the profile)."""
        self.travel_speed = _number("travel_speed", speed)

    def _soil_at(self, x):
        """(ks N/m, cs N·s/m) at the positions x (m) from the profile, new arrays (a profile
        other than a :class:`.profile.SoilProfile` is copied); raises ValueError when a ks is
        not finite and > 0 or a cs not finite and >= 0."""
        if self.profile is None:
            s = self._setup.soil
            return np.full(x.shape, s.ks), np.full(x.shape, s.cs)
        if isinstance(self.profile, SoilProfile):   # x: this block's finite positions
            ks, cs = self.profile.ks_cs_path(x)
        else:
            ks, cs = (np.array(a, float) if np.shape(a) == x.shape else
                      np.broadcast_to(np.asarray(a, float), x.shape).copy() for a in self.profile.ks_cs(x))
        if not soil_valid(ks, cs):
            raise ValueError("soil profile returned non-finite or non-positive ks / negative cs")
        return ks, cs

    def _settle(self, ks, cs):
        from .steady_state import steady_state_at  # local import: steady_state imports integrate

        y, mode, orbit = steady_state_at(self._setup, self._freq, self._me, ks, cs, 0.0, rtol=self.rtol,
                                         gap_state=self._gap)
        self._y, self._mode, self._theta = y.copy(), int(mode), 0.0
        return orbit

    def _start_daq(self, orbit, ks, cs):
        """The sensor chain's past (t < 0): the settled orbit, else rest (:mod:`.daq`)."""
        omega = TWO_PI * self._freq
        if orbit is None or not self._daq.grid:   # (the angle turns at the start speed either way)
            self._daq.at_rest(self._theta, omega)
            return
        self._daq.preroll(self._setup, self._y, self._mode, orbit.periods / self._freq, omega, self._me, ks,
                          cs, rtol=self.rtol, atol=self._atol, gap_state=self._gap)

    # ------------------------------------------------------------------ stepping
    def advance(self, n_samples: int) -> tuple[VibrationBlock, TruthBlock]:
        """Integrate n samples; return the records of samples first_index .. first_index+n−1
        (sample 0 is the current state, the state after the last interval starts the next block)."""
        if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 0:
            raise ValueError(f"n_samples = {n_samples!r}: must be a whole number >= 0")
        n = int(n_samples)
        dt = self._dt
        i0 = self._index
        f_s, f_mean, me_s, me = self._excitation(n, dt)
        inp = block_inputs(f_s, f_mean, me_s, dt, self._theta, self._x, self.travel_speed)
        where = None
        if self.site is None:
            x = inp.x
            ks, cs = self._soil_at(x)
        else:
            where = self.site.soil_at((i0 + np.arange(n)) * dt)
            x, ks, cs = where["s"], where["ks"], where["cs"]
        y, acc, fc, mode, drum_up, frame_up = self._run(dt, inp.om, inp.dom, inp.theta, me, ks, cs)
        if n:
            self._theta = wrap_angle(self._theta + inp.step_sum)
        self._index += n
        if where is None:
            self._x += self.travel_speed * dt * n
        else:
            self.site.load(where, dt, f_s, fc, mode == 1)
            self._x = float(self.site.plan.at(self._index * dt)[2])
        rows = block_rows(y, acc, fc, inp.theta, self._soil_mass, self.travel_speed)
        if self._daq is not None and n:
            self._measured_rows(rows, drum_up, frame_up, inp)
        return self._records(i0, rows, f_s, inp.me_sum, ks, cs, mode, x, where)

    def _measured_rows(self, rows, drum_up, frame_up, inp) -> None:
        """The accelerations and the angle as the sensor chain reports them, into the rows of
        the measured channels (the truth rows stay exact)."""
        if drum_up is not None:
            rows[DRUM_UP], rows[FRAME_UP] = drum_up, frame_up
        angle = self._daq.angle(inp.theta, inp.om, inp.dom)
        if angle is not None:
            rows[ANGLE] = angle

    def _records(self, i0, rows, f_s, me_sum, ks, cs, mode, x, where) -> tuple[VibrationBlock, TruthBlock]:
        """The block's VibrationBlock (accelerations through the sensors) and TruthBlock from
        its channel rows (:mod:`.block_outputs`) and inputs; stamp = start + round-half-up of
        i0·10⁹/sample_rate ns, exact in integers."""
        n = len(f_s)
        num, den = self._ns_per_sample
        stamp = self.start_time_ns + (2 * i0 * num + den) // (2 * den)
        if self.sensors is not None and n:
            drum_meas, frame_meas = self.sensors.measure(rows[DRUM_UP], rows[FRAME_UP])
        else:
            drum_meas, frame_meas = rows[DRUM_UP], rows[FRAME_UP]
        act = self.actuator
        # the mean m0e0 of the block (as np.mean: the sum divided by n)
        block_me = me_sum / n if n else (self._me if act is None else float(act.eccentric_moment))
        vib = VibrationBlock(stamp_ns=stamp, first_index=i0, sample_rate=self.sample_rate,
                             eccentric_moment=block_me, drum_acceleration=np.asarray(drum_meas, float),
                             frame_acceleration=np.asarray(frame_meas, float),
                             eccentric_angle=rows[ANGLE], excitation_frequency=f_s, contact_force=rows[FC_VIB])
        truth = TruthBlock(stamp_ns=stamp, first_index=i0, sample_rate=self.sample_rate,
                           model=self.model, ks=self._reported_ks(ks), cs=cs,
                           soil_mass=rows[SOIL_MASS],
                           drum_displacement=rows[DRUM_Z], soil_displacement=rows[SOIL_Z],
                           frame_displacement=rows[FRAME_Z], drum_velocity=rows[DRUM_V],
                           contact_force=rows[FC_TRUTH], in_contact=mode == 1,
                           drum_roll=_NO_SAMPLES, frame_roll=_NO_SAMPLES,
                           travel_distance=x, travel_speed=rows[SPEED] if where is None else where["speed"],
                           **({} if where is None else {"site_x": where["x"], "site_y": where["y"]}))
        return vib, truth

    def _excitation(self, n, dt):
        """Per-sample excitation of the next n intervals: (f at the start Hz, its interval mean
        Hz, m0e0 at the start kg·m, its interval mean kg·m); constant without an actuator."""
        act = self.actuator
        if act is None:
            f_s = np.full(n, self._freq)
            me_s = np.full(n, self._me)
            return f_s, f_s, me_s, me_s
        return act.ramp(n, dt)

    def _run(self, dt, om, dom, th, me, ks, cs):
        """Integrate len(om) sample intervals of dt from the current state with the per-sample
        inputs (Ω, Ω̇, θ at the interval start, m0e0, ks, cs); consecutive equal samples form
        one segment. Returns the (states, accelerations, Fc, mode) at the sample starts and the
        drum and frame accelerations as the sensor chain measures them (None: the true ones)."""
        n = len(om)
        if n == 0:
            return np.zeros((0, 6)), np.zeros((0, 3)), np.zeros(0), np.zeros(0, int), None, None
        drum_up = frame_up = None
        if self._daq is not None and self._daq.grid:
            res, drum_up, frame_up = self._daq.run(self._setup, self._y, self._mode, om, dom, th, me, ks, cs,
                                                   rtol=self.rtol, atol=self._atol, gap_state=self._gap)
        elif self.scheme == "rk4":
            res = run_rk4(self._setup, self._y, self._mode, dt, om, th, me, ks, cs, omega_rate=dom)
        else:
            res = run_block(self._setup, self._y, self._mode, dt, om, dom, th, me, ks, cs, rtol=self.rtol,
                            atol=self._atol, gap_state=self._gap, event_capacity=_EVENTS_KEPT)
        self._y, self._mode = res.y_end, res.mode_end   # y_end: the result's own array
        return res.y, res.acc, res.fc, res.mode, drum_up, frame_up

    def _reported_ks(self, ks):
        """Stiffness in force: ks for linear/power (power: the secant at the static point);
        Lundberg (alone or with power-law hardening): secant W/z0 at the static point for the
        local (profile-scaled) modulus."""
        s = self._setup.soil
        if not s.curved_drum or len(ks) == 0:
            return ks.copy()
        W = self._setup.W
        uniq, inv = np.unique(ks, return_inverse=True)
        sec = np.array([W / s.static_deflection(self._setup.machine, k) for k in uniq])
        return sec[inv]

    # ------------------------------------------------------------------ state
    @property
    def time(self) -> float:
        """Simulated time in s (of the next sample to be produced)."""
        return self._index * self._dt

    @property
    def sample_index(self) -> int:
        """Index of the next sample to be produced (samples since start)."""
        return self._index

    def state(self) -> dict:
        """Current state, REP 103 (positive up, m, m/s) plus the physics vector (z down)."""
        y = self._y
        f = self._freq if self.actuator is None else float(self.actuator.frequency)
        me = self._me if self.actuator is None else float(self.actuator.eccentric_moment)
        return {
            "time": self.time, "sample_index": self._index,
            "drum_displacement": -y[0], "drum_velocity": -y[1],
            "frame_displacement": -y[2], "frame_velocity": -y[3],
            "soil_displacement": -y[4], "soil_velocity": -y[5],
            "in_contact": self._mode == 1, "travel_distance": self._x,
            "travel_speed": self.travel_speed, "eccentric_angle": self._theta,
            "frequency": f, "eccentric_moment": me,
            "physics_state": y.copy(),  # [zd, vd, zf, vf, zs, vs], z positive down
        }
