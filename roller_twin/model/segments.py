"""Segment runs of the compiled integrator: the model set-up and one call across input segments.

Units SI, physics convention inside (z positive DOWN from each body's unloaded position).
:class:`ModelSetup` turns machine + soil + model choice into the kernel's parameter vector;
:func:`run_segments` integrates with inputs given per segment (the one low-level call shared by
the whole-run API :mod:`.integrate`, the stepping simulator, the steady-state solver and the
transient studies); :func:`run_rk4` is the paper's fixed-step RK4 reference scheme.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import ParamError
from . import kernel as K
from .machine import DD138, MachineParams
from .soil import SoilParams

__all__ = ["MODELS", "OMEGA_FLOOR", "TWO_PI", "ModelSetup", "SegmentResult", "check_status", "run_segments",
           "run_rk4", "static_equilibrium", "wrap_angle"]

MODELS = {"3dof": K.MODEL_3DOF, "2dof": K.MODEL_2DOF}
TWO_PI = 2.0 * math.pi
OMEGA_FLOOR = TWO_PI * 1.0  # rad/s: cdf = kdf·η/max(Ω, 2π·1 Hz) so a stopped eccentric stays finite
_NO_EVENT_SIDES = np.empty((0, 6))   # the integrator keeps no event sides (kernel.integrate's evs)


def wrap_angle(theta):
    """Angle(s) wrapped into [0, 2π) (a float stays a float: Python's ``%`` is ``np.mod``'s
    floating remainder, fmod with the sign of the divisor)."""
    if type(theta) is float:
        out = theta % TWO_PI
        return 0.0 if out >= TWO_PI else out
    out = np.mod(theta, TWO_PI)
    return np.where(out >= TWO_PI, 0.0, out) if np.ndim(out) else (0.0 if out >= TWO_PI else float(out))


class ModelSetup:
    """Machine + soil + model choice turned into the kernel's parameter vector (validated)."""

    def __init__(self, machine: MachineParams = DD138, soil: SoilParams | None = None,
                 model: str = "3dof"):
        soil = SoilParams() if soil is None else soil
        if not isinstance(machine, MachineParams):
            raise ParamError([f"machine must be a MachineParams, got {type(machine).__name__}"])
        if not isinstance(soil, SoilParams):
            raise ParamError([f"soil must be a SoilParams, got {type(soil).__name__}"])
        if model not in MODELS:
            raise ParamError([f"model = {model!r}: must be one of {', '.join(MODELS)}"])
        if model == "3dof" and soil.ms_ratio == 0.0 and soil.cs == 0.0:
            raise ParamError(["3dof with ms_ratio = 0 needs cs > 0 (a massless soil must relax "
                              "through its dashpot after lift-off)"])
        self.machine, self.soil, self.model = machine, soil, model
        md, mf = machine.drum_mass, machine.frame_mass
        ms = soil.soil_mass(machine)
        self.W = soil.static_load(machine)
        self.z0 = soil.static_deflection(machine)
        p = np.zeros(K.N_PARAMS)
        p[K.P_MD], p[K.P_MF], p[K.P_MS] = md, mf, ms
        p[K.P_KDF], p[K.P_ETA], p[K.P_G] = machine.mount_stiffness, machine.mount_loss_factor, machine.gravity
        p[K.P_LAW], p[K.P_K2], p[K.P_W] = soil.law_code, soil.k2, self.W
        p[K.P_MODEL], p[K.P_OMFLOOR] = MODELS[model], OMEGA_FLOOR
        p[K.P_FSCALE], p[K.P_ZSCALE] = self.W, self.z0
        self.p = p

    def atol(self, rtol: float, omega: float = TWO_PI * 30.0) -> np.ndarray:
        """Absolute tolerances: rtol × (static deflection, static deflection × Ω)."""
        z, v = self.z0, self.z0 * omega
        return rtol * np.array([z, v, z, v, z, v])

    def soil_coefficients(self, ks):
        """Per-segment Lundberg coefficients (la, lc) for stiffness values ks (zeros otherwise)."""
        ks = np.asarray(ks, float)
        if not self.soil.curved_drum:
            return np.zeros(ks.shape), np.zeros(ks.shape)
        _, _, la, lc = self.soil.law_coefficients(self.machine, ks)
        return np.broadcast_to(np.asarray(la, float), ks.shape).copy(), \
            np.broadcast_to(np.asarray(lc, float), ks.shape).copy()

    def static_state(self, ks: float | None = None) -> np.ndarray:
        """Static equilibrium [zd, vd, zf, vf, zs, vs] (m, m/s; z down): soil carries
        W = (md+mf+ms) g, mounts carry mf g."""
        z0 = self.soil.static_deflection(self.machine, ks)
        zf = z0 + self.machine.frame_mass * self.machine.gravity / self.machine.mount_stiffness
        return np.array([z0, 0.0, zf, 0.0, z0, 0.0])


def static_equilibrium(machine: MachineParams = DD138, soil: SoilParams | None = None,
                       model: str = "3dof") -> np.ndarray:
    """Static state [zd, vd, zf, vf, zs, vs] in m and m/s (z positive down)."""
    return ModelSetup(machine, soil, model).static_state()


@dataclass
class SegmentResult:
    """Outputs of one :func:`run_segments` call (physics convention, z down)."""

    y: np.ndarray          # (m, 6) states at the output times
    acc: np.ndarray        # (m, 3) accelerations z̈d, z̈f, z̈s (m/s^2, down, gravity included in dynamics)
    fc: np.ndarray         # (m,) contact force N
    mode: np.ndarray       # (m,) 1 contact / 0 separated
    y_end: np.ndarray      # (6,) final state
    mode_end: int
    event_t: np.ndarray    # event times (s, same clock as tseg)
    event_kind: np.ndarray  # 1 lift-off, 2 impact (re-contact), 3 touch without sticking
    n_steps: int
    n_rejected: int
    h_last: float
    event_sides: np.ndarray | None = None   # (events, 6): [vd, z̈d, z̈f] before, then after each event


def _vec(a, n):
    if isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == (n,) and a.flags.c_contiguous:
        return a
    return np.ascontiguousarray(np.broadcast_to(np.asarray(a, float), (n,)))


def check_status(status: int) -> None:
    """Raise RuntimeError naming why the integrator stopped (status of :func:`.kernel.integrate`)."""
    if status != 0:
        why = {1: "too many steps", 2: "step size underflow", 3: "state became non-finite"}[status]
        raise RuntimeError(f"integration failed ({why}) — check the parameters")


def run_segments(setup: ModelSetup, y0, mode0: int, tseg, omega, theta, m0e0, ks, cs, tout,
                 *, rtol: float = 1e-10, h0: float | None = None, event_capacity: int = 100000,
                 max_steps: int = 50_000_000, gap_state: np.ndarray | None = None,
                 omega_rate=None, atol: np.ndarray | None = None, event_sides: bool = False) -> SegmentResult:
    """Integrate with inputs piecewise constant on [tseg[i], tseg[i+1]).

    omega (rad/s, at each segment start), theta (eccentric angle at each segment start, rad),
    m0e0 (kg·m), ks (N/m), cs (N·s/m): arrays of len(tseg) − 1. ``omega_rate`` (rad/s², per
    segment; None = 0): the speed ramps linearly inside a segment, Ω = omega + omega_rate·τ, and
    the eccentric force includes the tangential term −m0e0 Ω̇ cos θ (the caller's theta must
    follow θ = ∫Ω dt). tout: sorted output times inside [tseg[0], tseg[-1]].
    ``gap_state``: 1-element array carrying the re-contact arming state between calls (the
    stepping simulator keeps one); None = armed. ``atol``: the absolute tolerances (6,), None =
    ``setup.atol(rtol)`` (a caller running many blocks computes them once). ``event_sides``:
    keep each event's two sides (:func:`.kernel.integrate`'s ``evs``) in the result.
    """
    tseg = np.ascontiguousarray(tseg, float)
    n = len(tseg) - 1
    om, th, me, kk, cc = [_vec(a, n) for a in (omega, theta, m0e0, ks, cs)]
    dom = np.zeros(n) if omega_rate is None else _vec(omega_rate, n)
    la, lc = setup.soil_coefficients(kk)
    tout = np.ascontiguousarray(tout, float)
    m = len(tout)
    y = np.array(y0, dtype=float)   # a copy: integrated in place
    if y.shape != (6,) or not np.isfinite(y).all():
        raise ValueError("initial state must be 6 finite numbers [zd, vd, zf, vf, zs, vs]")
    yout = np.empty((m, 6))
    aout = np.empty((m, 3))
    fout = np.empty(m)
    mout = np.empty(m, dtype=np.int64)
    cap = int(event_capacity)
    evt = np.empty(cap)
    evk = np.empty(cap, dtype=np.int64)
    evs = np.empty((cap, 6)) if event_sides else _NO_EVENT_SIDES
    if h0 is None:
        h0 = min(TWO_PI / max(float(om.max()) if n else 1.0, 1.0) / 64.0, 1e-3)
    mode, nev, status, h, nsteps, nrej = K.integrate(
        y, int(mode0), tseg, om, dom, th, me, kk, cc, la, lc, setup.p, setup.atol(rtol) if atol is None else atol,
        float(rtol),
        float(h0), tout, yout, aout, fout, mout, evt, evk, evs, int(max_steps),
        np.zeros(1) if gap_state is None else gap_state)
    check_status(status)
    nev_kept = min(nev, cap)
    return SegmentResult(yout, aout, fout, mout, y, int(mode), evt[:nev_kept].copy(),
                         evk[:nev_kept].copy(), int(nsteps), int(nrej), float(h),
                         evs[:nev_kept].copy() if event_sides else None)


def run_rk4(setup: ModelSetup, y0, mode0: int, dt: float, omega, theta, m0e0, ks, cs,
            omega_rate=0.0) -> SegmentResult:
    """The paper's fixed-step RK4: one step of ``dt`` per input interval (arrays of equal length,
    Ω and θ at each step start, Ω̇ = ``omega_rate`` on the step). Outputs at the step starts;
    switching tested there only."""
    om, dom, th, me, kk, cc = [np.ascontiguousarray(np.asarray(a, float)) for a in
                               np.broadcast_arrays(omega, omega_rate, theta, m0e0, ks, cs)]
    om, dom, th, me, kk, cc = [np.atleast_1d(a) for a in (om, dom, th, me, kk, cc)]
    n = len(om)
    la, lc = setup.soil_coefficients(kk)
    y = np.array(y0, float).copy()
    yout, aout = np.empty((n, 6)), np.empty((n, 3))
    fout, mout = np.empty(n), np.empty(n, dtype=np.int64)
    mode = K.rk4_steps(y, int(mode0), float(dt), om, dom, th, me, kk, cc, la, lc, setup.p, yout, aout,
                       fout, mout)
    if not np.all(np.isfinite(y)):
        raise RuntimeError("RK4 integration became non-finite — step too large for this stiffness?")
    return SegmentResult(yout, aout, fout, mout, y, int(mode), np.zeros(0), np.zeros(0, np.int64),
                         n, 0, float(dt))
