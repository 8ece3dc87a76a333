"""Transient response to a step in soil stiffness (paper Figs. 11-12), pure core.

The 2DOF contact model (drum + apparent soil mass, frame; linear soil) vibrates in its periodic
steady state at stiffness ks; at eccentric angle theta_step (rad; eccentric lowest at pi/2) ks
jumps to ks (1 + step). The state (positions, velocities) is continuous across the step, the
static point is not: under the static weight the drum settles by W/ks_new - W/ks (gravity is in
the equations, zero displacement before any force acts, as in the paper), which is most of the
transient. After the step the response is integrated with the shared event-locating integrator
(:func:`roller_twin.model.integrate.run_segments`, model "2dof") and compared with the exact new
steady state (:func:`roller_twin.model.steady_state.linear_contact_response`):

- transient amplitude: max |z''d(t) - z''d,ss,new(t)| after the step, in % of the new
  steady-state acceleration amplitude (the transient part of the response; Fig. 12a),
- settling time: time after the step until that deviation stays below ``tolerance`` (2 %) of
  the new steady-state amplitude, in excitation cycles T = 1/f (Fig. 12b),
- also the largest total |z''d| after the step in % of the new steady-state amplitude, and the
  smallest contact force (a negative value means a real drum would lift off: the contact-only
  2DOF model is then outside its validity).

Accelerations in m/s^2 (physics convention, positive down; amplitudes are sign-free).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from .segments import TWO_PI, ModelSetup, run_segments
from .machine import DD138, ECCENTRIC_MOMENT_LOW, MachineParams
from .soil import MS_RATIO, SoilParams
from .steady_state import linear_contact_response

#: the Fig. 12 study's operating point (paper): excitation frequency (Hz), soil stiffness before
#: the step (N/m) and soil damping (N*s/m)
STUDY_FREQUENCY, STUDY_KS, STUDY_CS = 30.0, 30e6, 210e3

__all__ = ["StepResponse", "TransientCase", "TransientStudy", "step_response", "transient_study",
           "PAPER_FIG12"]

#: what the paper reports for Fig. 12 (2DOF, ks 30 MN/m, cs 210 kN*s/m, steps up to +-50 %)
PAPER_FIG12 = {"ks": 30e6, "cs": 210e3, "transient_pct": (20.0, 150.0), "settling_cycles": (1.0, 7.0)}


@dataclass
class StepResponse:
    """One step run. ``t`` in s from the step (negative: before it, on the old steady state),
    ``acc`` the drum acceleration (m/s^2, down), ``acc_ss`` the new steady state at the same
    instants, ``fc`` the contact force (N)."""

    frequency: float
    eccentric_moment: float
    ks_old: float
    ks_new: float
    theta_step: float
    t: np.ndarray
    acc: np.ndarray
    acc_ss: np.ndarray
    fc: np.ndarray
    amplitude_old: float
    amplitude_new: float
    tolerance: float

    @property
    def after(self) -> np.ndarray:
        return self.t >= 0.0

    @property
    def deviation(self) -> np.ndarray:
        """Transient part z''d - z''d,ss,new (m/s^2)."""
        return self.acc - self.acc_ss

    @property
    def transient_pct(self) -> float:
        return 100.0 * float(np.max(np.abs(self.deviation[self.after]))) / self.amplitude_new

    @property
    def peak_pct(self) -> float:
        return 100.0 * float(np.max(np.abs(self.acc[self.after]))) / self.amplitude_new

    @property
    def settled(self) -> bool:
        """The deviation ends below the tolerance within the simulated window."""
        dev = np.abs(self.deviation[self.after])
        tail = dev[-max(1, len(dev) // 20):]
        return bool(np.all(tail <= self.tolerance * self.amplitude_new))

    @property
    def settling_cycles(self) -> float:
        """Cycles after the step until |deviation| stays within tolerance (NaN if not settled).
        The crossing is interpolated between samples."""
        if not self.settled:
            return math.nan
        t, dev = self.t[self.after], np.abs(self.deviation[self.after])
        lim = self.tolerance * self.amplitude_new
        above = np.nonzero(dev > lim)[0]
        if above.size == 0:
            return 0.0
        j = above[-1]
        if j + 1 < len(t):
            tc = t[j] + (dev[j] - lim) / (dev[j] - dev[j + 1]) * (t[j + 1] - t[j])
        else:  # pragma: no cover - excluded by `settled`
            tc = t[j]
        return float(tc * self.frequency)

    @property
    def fc_min(self) -> float:
        return float(np.min(self.fc[self.after]))


def _steady_state(setup: ModelSetup, frequency: float, m0e0: float, ks: float, cs: float,
                  theta: float):
    """State [zd, vd, zf, vf, zs, vs] (z down) of the linear steady state at eccentric angle
    theta, and the complex drum amplitude Zd."""
    om = TWO_PI * frequency
    zd, zf = linear_contact_response(setup, frequency, m0e0, ks, cs)
    st = setup.static_state(ks)
    e = np.exp(1j * theta)
    y = st.copy()
    y[0] += (zd * e).imag
    y[1] += (1j * om * zd * e).imag
    y[2] += (zf * e).imag
    y[3] += (1j * om * zf * e).imag
    y[4], y[5] = y[0], y[1]
    return y, zd


def step_response(machine: MachineParams = DD138, soil: SoilParams | None = None, *,
                  frequency: float = STUDY_FREQUENCY, eccentric_moment: float = ECCENTRIC_MOMENT_LOW,
                  ks: float = STUDY_KS, cs: float = STUDY_CS, step: float = 0.5,
                  theta_step: float = 0.0, cycles_before: float = 1.0, cycles_after: float = 30.0,
                  samples_per_cycle: int = 200, tolerance: float = 0.02,
                  rtol: float = 1e-10) -> StepResponse:
    """Simulate one step ks -> ks (1 + step) at eccentric angle ``theta_step`` (rad).
    ``soil`` supplies the apparent soil mass (ms_ratio; law must be linear); ks and cs are the
    arguments."""
    for name, v in (("frequency", frequency), ("ks", ks), ("cycles_after", cycles_after),
                    ("tolerance", tolerance)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    for name, v in (("eccentric_moment", eccentric_moment), ("cs", cs),
                    ("cycles_before", cycles_before)):
        if not (math.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
    if not (math.isfinite(step) and step > -1.0):
        raise ValueError(f"step must be finite and > -1 (ks stays positive), got {step!r}")
    if not math.isfinite(theta_step):
        raise ValueError("theta_step must be finite")
    if int(samples_per_cycle) < 16:
        raise ValueError("samples_per_cycle must be >= 16")
    soil = SoilParams(ks=ks, cs=cs) if soil is None else soil
    if soil.law != "linear":
        raise ValueError("the transient study uses the linear 2DOF model (soil law 'linear')")
    setup = ModelSetup(machine, soil, "2dof")
    om = TWO_PI * frequency
    T = 1.0 / frequency
    ks_new = ks * (1.0 + step)
    t_pre = cycles_before * T
    y0, zd_old = _steady_state(setup, frequency, eccentric_moment, ks, cs, theta_step - om * t_pre)
    _, zd_new = _steady_state(setup, frequency, eccentric_moment, ks_new, cs, 0.0)
    n_pre = int(round(cycles_before * samples_per_cycle))
    n_post = int(round(cycles_after * samples_per_cycle))
    tout = np.arange(-n_pre, n_post + 1) * (T / samples_per_cycle) + t_pre
    tout = np.clip(tout, 0.0, t_pre + cycles_after * T)
    tseg = np.array([0.0, t_pre, t_pre + cycles_after * T]) if t_pre > 0 else \
        np.array([0.0, cycles_after * T])
    if t_pre > 0:
        theta = np.array([theta_step - om * t_pre, theta_step])
        kk, cc = np.array([ks, ks_new]), np.array([cs, cs])
    else:
        theta, kk, cc = np.array([theta_step]), np.array([ks_new]), np.array([cs])
    n = len(tseg) - 1
    res = run_segments(setup, y0, 1, tseg, np.full(n, om), theta, np.full(n, eccentric_moment),
                       kk, cc, tout, rtol=rtol)
    t = tout - t_pre
    # exact new steady state: z''d = Im(-Omega^2 Zd e^{i theta(t)})
    acc_ss = (-om * om * zd_new * np.exp(1j * (theta_step + om * t))).imag
    return StepResponse(frequency, eccentric_moment, ks, ks_new, theta_step, t, res.acc[:, 0],
                        acc_ss, res.fc, om * om * abs(zd_old), om * om * abs(zd_new), tolerance)


@dataclass
class TransientCase:
    """One (step, phase) result of the study."""

    step: float             # relative stiffness change, e.g. -0.5
    phase_deg: float        # eccentric angle at the step, degrees (90: eccentric lowest)
    transient_pct: float    # max |deviation from new steady state| / new amplitude, %
    settling_cycles: float  # cycles to stay within tolerance (NaN: not within the window)
    peak_pct: float         # max |z''d| after the step / new amplitude, %
    amplitude_old: float    # m/s^2
    amplitude_new: float    # m/s^2
    fc_min: float           # N, smallest contact force after the step (< 0: would lift off)


@dataclass
class TransientStudy:
    """Fig. 12: every step at every phase."""

    frequency: float
    eccentric_moment: float
    ks: float
    cs: float
    tolerance: float
    cases: list[TransientCase] = field(default_factory=list)

    def column(self, name: str, step: float | None = None) -> np.ndarray:
        return np.array([getattr(c, name) for c in self.cases
                         if step is None or c.step == step], dtype=float)

    @property
    def steps(self) -> list[float]:
        return sorted({c.step for c in self.cases})

    def range(self, name: str, step: float | None = None) -> tuple[float, float]:
        v = self.column(name, step)
        v = v[np.isfinite(v)]
        return (float(v.min()), float(v.max())) if v.size else (math.nan, math.nan)

    @property
    def all_settled(self) -> bool:
        return bool(np.all(np.isfinite(self.column("settling_cycles"))))

    @property
    def contact_kept(self) -> bool:
        return bool(np.all(self.column("fc_min") > 0.0))

    CSV_HEADER = ("step_pct,phase_deg,transient_pct,settling_cycles,peak_pct,"
                  "amplitude_old_m_s2,amplitude_new_m_s2,fc_min_kN")

    def csv_rows(self) -> list[str]:
        return [f"{100 * c.step:g},{c.phase_deg:g},{c.transient_pct:.3f},{c.settling_cycles:.3f},"
                f"{c.peak_pct:.3f},{c.amplitude_old:.5g},{c.amplitude_new:.5g},{c.fc_min / 1e3:.4g}"
                for c in self.cases]


def transient_study(machine: MachineParams = DD138, *, frequency: float = STUDY_FREQUENCY,
                    eccentric_moment: float = ECCENTRIC_MOMENT_LOW, ks: float = STUDY_KS, cs: float = STUDY_CS,
                    ms_ratio: float = MS_RATIO, steps: Sequence[float] = (-0.5, -0.25, 0.25, 0.5),
                    n_phases: int = 8, cycles_after: float = 30.0, samples_per_cycle: int = 200,
                    tolerance: float = 0.02,
                    progress: Callable[[int, int], None] | None = None) -> TransientStudy:
    """Fig. 12 study: each relative step in ``steps`` introduced at ``n_phases`` equally spaced
    eccentric angles (0, 360/n, ... degrees). ``progress(done, total)`` is called per run."""
    if int(n_phases) < 1:
        raise ValueError("n_phases must be >= 1")
    if len(steps) == 0:
        raise ValueError("give at least one step")
    soil = SoilParams(ks=ks, cs=cs, ms_ratio=ms_ratio)
    study = TransientStudy(frequency, eccentric_moment, ks, cs, tolerance)
    total, done = len(steps) * int(n_phases), 0
    for step in steps:
        if step == 0.0:
            raise ValueError("a step of 0 has no transient")
        for k in range(int(n_phases)):
            theta = TWO_PI * k / n_phases
            r = step_response(machine, soil, frequency=frequency, eccentric_moment=eccentric_moment,
                              ks=ks, cs=cs, step=float(step), theta_step=theta,
                              cycles_after=cycles_after, samples_per_cycle=samples_per_cycle,
                              tolerance=tolerance)
            study.cases.append(TransientCase(float(step), math.degrees(theta), r.transient_pct,
                                             r.settling_cycles, r.peak_pct, r.amplitude_old,
                                             r.amplitude_new, r.fc_min))
            done += 1
            if progress is not None:
                progress(done, total)
    return study
