"""Whole runs of the model: :func:`simulate` (adaptive DOP853 with exact contact switching) and
:func:`simulate_rk4` (the paper's fixed-step RK4, 0.5 ms), both returning a :class:`Trajectory`.

Units SI, physics convention (z positive DOWN from each body's unloaded position). The segment
runner and the model set-up they share with the stepping simulator and the steady-state solver
live in :mod:`.segments` (re-exported here).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import kernel as K
from .machine import DD138, MachineParams
from .segments import (MODELS, OMEGA_FLOOR, TWO_PI, ModelSetup, SegmentResult, run_rk4,
                       run_segments, static_equilibrium, wrap_angle)
from .soil import SoilParams
from .steady_state import steady_state_at

__all__ = ["MODELS", "OMEGA_FLOOR", "ModelSetup", "SegmentResult", "Trajectory", "run_segments",
           "run_rk4", "simulate", "simulate_rk4", "static_equilibrium", "wrap_angle"]


@dataclass
class Trajectory:
    """A whole run, physics convention (z, velocities, accelerations positive DOWN; SI).

    Accelerations are the true ones from the equations of motion at the output instants.
    ``events_t``/``events_kind``: exact contact-switch instants (1 lift-off, 2 impact, 3 touch).
    """

    t: np.ndarray
    zd: np.ndarray
    vd: np.ndarray
    zf: np.ndarray
    vf: np.ndarray
    zs: np.ndarray
    vs: np.ndarray
    ad: np.ndarray
    af: np.ndarray
    as_: np.ndarray
    fc: np.ndarray
    contact: np.ndarray
    theta: np.ndarray
    frequency: np.ndarray
    eccentric_moment: np.ndarray
    ks: np.ndarray
    cs: np.ndarray
    x: np.ndarray
    events_t: np.ndarray
    events_kind: np.ndarray
    n_steps: int = 0
    n_rejected: int = 0
    final_state: np.ndarray = field(default_factory=lambda: np.zeros(6))
    final_contact: bool = True

    @property
    def eccentric_force(self) -> np.ndarray:
        """Fe = m0e0 Ω² sin θ in N (positive down)."""
        om = TWO_PI * self.frequency
        return self.eccentric_moment * om * om * np.sin(self.theta)


def _trajectory(t, res: SegmentResult, **inputs) -> Trajectory:
    """A Trajectory from the outputs of a segment run at the times t and the input columns
    (theta, frequency, eccentric_moment, ks, cs, x; final_state/final_contact to override)."""
    y, a = res.y, res.acc
    fields = dict(t=t, zd=y[:, K.Y_ZD], vd=y[:, K.Y_VD], zf=y[:, K.Y_ZF], vf=y[:, K.Y_VF],
                  zs=y[:, K.Y_ZS], vs=y[:, K.Y_VS], ad=a[:, K.A_DRUM], af=a[:, K.A_FRAME],
                  as_=a[:, K.A_SOIL], fc=res.fc,
                  contact=res.mode == 1, events_t=res.event_t, events_kind=res.event_kind,
                  n_steps=res.n_steps, n_rejected=res.n_rejected, final_state=res.y_end,
                  final_contact=res.mode_end == 1)
    fields.update(inputs)
    return Trajectory(**fields)


def _as_input(v, t, name):
    if callable(v):
        out = np.asarray(v(t), float) * np.ones_like(t)
    else:
        out = np.asarray(v, float) * np.ones_like(t)
    if not np.all(np.isfinite(out)):
        raise ValueError(f"{name}: values must be finite")
    return out


def simulate(machine: MachineParams = DD138, soil: SoilParams | None = None, *, model: str = "3dof",
             t_end: float, frequency: float | Callable = 30.0, eccentric_moment: float | Callable = 0.98,
             travel_speed: float = 0.0, profile=None, initial="static", theta0: float = 0.0,
             output_rate: float = 2000.0, t_eval=None, input_rate: float = 2000.0,
             rtol: float = 1e-10) -> Trajectory:
    """Whole run from t = 0 to ``t_end`` (s).

    ``frequency`` (Hz) and ``eccentric_moment`` (kg·m) are constants or callables f(t) sampled
    (piecewise constant) at ``input_rate``; θ integrates Ω continuously from ``theta0``. (Steps
    in Ω carry no tangential force; for ramps with the −m0e0 Ω̇ cos θ term use
    :func:`run_segments` with ``omega_rate`` or the stepping simulator with an actuator.)
    With a ``profile`` (object with ``ks_cs(x)``), ks/cs follow x = travel_speed·t, sampled at
    ``input_rate``. ``initial``: "static" (static equilibrium, at rest), "steady" (on the
    periodic steady state of the inputs at t = 0, at eccentric angle theta0) or a 6-vector
    [zd, vd, zf, vf, zs, vs] (contact assumed if zs ≥ zd − 1e-12 m).
    Outputs at ``t_eval`` or on a grid at ``output_rate``.
    """
    setup = ModelSetup(machine, soil, model)
    soil = setup.soil
    if not (t_end > 0 and math.isfinite(t_end)):
        raise ValueError(f"t_end = {t_end!r} s: must be > 0")
    varying = callable(frequency) or callable(eccentric_moment) or profile is not None
    if varying:
        nseg = max(1, int(math.ceil(t_end * input_rate - 1e-9)))
        tseg = np.minimum(np.arange(nseg + 1) / input_rate, t_end)
    else:
        tseg = np.array([0.0, t_end])
    ts = tseg[:-1]
    f = _as_input(frequency, ts, "frequency")
    if np.any(f <= 0):
        raise ValueError("frequency: must be > 0 Hz")
    me = _as_input(eccentric_moment, ts, "eccentric_moment")
    if np.any(me < 0):
        raise ValueError("eccentric_moment: must be >= 0 kg*m")
    om = TWO_PI * f
    theta = theta0 + np.concatenate([[0.0], np.cumsum(om[:-1] * np.diff(ts))])
    x_seg = travel_speed * ts
    if profile is not None:
        ks, cs = profile.ks_cs(x_seg)
        ks = np.broadcast_to(np.asarray(ks, float), ts.shape)
        cs = np.broadcast_to(np.asarray(cs, float), ts.shape)
    else:
        ks = np.full(ts.shape, soil.ks)
        cs = np.full(ts.shape, soil.cs)
    gap = np.zeros(1)
    if isinstance(initial, str):
        if initial == "static":
            y0 = setup.static_state(float(ks[0]))
            mode0 = 1
        elif initial == "steady":
            y0, mode0, _ = steady_state_at(setup, float(f[0]), float(me[0]), float(ks[0]),
                                           float(cs[0]), theta0, rtol=rtol, gap_state=gap)
        else:
            raise ValueError(f"initial = {initial!r}: must be 'static', 'steady' or a state vector")
    else:
        y0 = np.asarray(initial, float)
        mode0 = 1 if (model == "2dof" or y0[4] >= y0[0] - 1e-12) else 0
    tout = np.asarray(t_eval, float) if t_eval is not None else \
        np.arange(int(math.floor(t_end * output_rate + 1e-9)) + 1) / output_rate
    res = run_segments(setup, y0, mode0, tseg, om, theta, me, ks, cs, tout, rtol=rtol, gap_state=gap)
    idx = np.clip(np.searchsorted(tseg, tout, side="right") - 1, 0, len(ts) - 1)
    th_out = wrap_angle(theta[idx] + om[idx] * (tout - ts[idx]))
    return _trajectory(tout, res, theta=th_out, frequency=f[idx], eccentric_moment=me[idx],
                       ks=ks[idx], cs=cs[idx], x=travel_speed * tout)

def simulate_rk4(machine: MachineParams = DD138, soil: SoilParams | None = None, *,
                 model: str = "3dof", t_end: float, frequency: float = 30.0,
                 eccentric_moment: float = 0.98, dt: float = 0.5e-3, initial="static",
                 theta0: float = 0.0) -> Trajectory:
    """The paper's reference scheme: fixed-step RK4 (default 0.5 ms), switching tested at step
    ends only, re-contact merged by Eqs. 7–8. Constant inputs; outputs at every step (n+1 rows,
    the first the initial state)."""
    setup = ModelSetup(machine, soil, model)
    if not (dt > 0 and t_end > 0):
        raise ValueError("dt and t_end must be > 0")
    if not frequency > 0:
        raise ValueError("frequency: must be > 0 Hz")
    n = int(round(t_end / dt))
    y = setup.static_state() if isinstance(initial, str) else np.asarray(initial, float).copy()
    mode = 1 if (model == "2dof" or y[4] >= y[0] - 1e-12) else 0
    om = TWO_PI * frequency
    steps = np.arange(n + 1)
    # one extra step so that the final state is also an output row
    r = run_rk4(setup, y, mode, dt, np.full(n + 1, om), theta0 + om * dt * steps,
                eccentric_moment, setup.soil.ks, setup.soil.cs)
    t = steps * dt
    ones = np.ones(n + 1)
    return _trajectory(t, r, theta=wrap_angle(theta0 + om * t), frequency=frequency * ones,
                       eccentric_moment=eccentric_moment * ones, ks=setup.soil.ks * ones,
                       cs=setup.soil.cs * ones, x=0.0 * t, final_state=r.y[-1].copy(),
                       final_contact=bool(r.mode[-1] == 1), n_steps=n)
