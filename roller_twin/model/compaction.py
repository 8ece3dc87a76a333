"""Compaction of a lift, cell by cell, by the passes of a vibratory roller.

Every cell of the site grid (:mod:`.site`) carries one state variable, the *compaction effort*
``E`` it has received, in *reference passes*: one reference pass is the effort of one pass of
the drum at the reference speed ``v_ref``, frequency ``f_ref`` and contact-force amplitude
``F_ref``. The cell's soil stiffness follows E towards a plateau:

    ks(E) = ks0 * (r - (r - 1) * exp(-E / E_c))                                  (1)

with ks0 the cell's initial stiffness (the scenario's 2-D soil field), ``r`` =
``plateau_ratio`` (ks after many passes / ks0) and ``E_c`` = ``effort_scale`` (reference
passes per e-folding of the remaining gain); cs follows ks as cs = cs0 (ks / ks0)^d
(``damping_exponent``, the radiation-damping scaling of :mod:`.profile`). A pass adds

    dE = (v_ref / v) (f / f_ref) (F_a / F_ref)^alpha (1 - beta * lambda)          (2)

The first three factors are the load the cell received: (v_ref / v)(f / f_ref) is the number
of load cycles at the cell relative to the reference (the drum rests on it for a time
proportional to 1 / v, and applies f cycles per second), F_a is the contact-force amplitude
of those cycles, ``alpha`` = ``load_exponent``. The last factor is the optional *surface
loosening in jump mode*: lambda is the share of the time under the drum the drum was off the
soil (loss of contact), ``beta`` = ``loosening`` (0: none; beta > 1 / lambda loosens: dE < 0).
E never drops below 0.

Computed from the simulation, sample by sample while the drum is over the cell:
F_a = (pi / 2) * mean |Fc - W| (W the static weight of drum and frame; for a sinusoidal contact
force this is its amplitude, and in jump mode the lift-off part counts with |0 - W|), the
cycles = integral of f dt, v = cell length along the travel / time under the drum, lambda =
time out of contact / time under the drum. The dose of a pass is applied when the drum has
left the cell (:meth:`CompactionState.commit`), so **during pass n the drum meets the state
after pass n - 1**; the next pass meets a stiffer soil.

Anchoring (defaults): roller-measured stiffness of granular and cohesive lifts rises quickly
over the first passes and levels off: NCHRP Report 676 (Mooney et al. 2010, "Intelligent soil
compaction systems"), kB and Evib versus pass on the test beds — most of the change in the
first 3-6 passes, little after about 6-8; ratios of final to first-pass stiffness of roughly
1.3-2.5. E_c = 1.5 reference passes gives 86 % of the gain after 3 passes and 98 % after 6;
r = 1.8. A higher eccentric moment (greater F_a) compacts faster, as observed (Adam 1996;
Mooney & Adam 2007; NCHRP 676: high amplitude reaches the plateau in fewer passes);
alpha = 1 (effort proportional to the force amplitude, per cycle). Slower travel and higher
frequency give more impacts per metre (f / v), the usual rule for the impact spacing. Jump
mode (double jump, chaotic motion) loosens the surface of granular soils (Adam & Kopf 2004;
Anderegg & Kaufmann 2004); beta defaults to 0 (off). F_ref = 40 kN, F_a of the DD138 at
0.98 kg*m and 30 Hz on 60-90 MN/m (simulated: 0.8-1.4 reference passes per pass there), so a
standard low-amplitude pass at 1 m/s is about one reference pass; f_ref = 30 Hz; v_ref = 1 m/s.
Consequence of (2) with the simulated force: far above resonance (soft soil at a fixed 30 Hz)
the drum's force amplitude is small and a pass compacts less (0.45 reference passes on 40 MN/m)
— the reason the excitation strategy changes the passes needed.

Units: N/m, N*s/m, N, Hz, m/s, s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import param, record_from_params, record_params

__all__ = ["CompactionParams", "COMPACTION_PARAMS", "CompactionState", "stiffness_at", "pass_dose"]

_POS = dict(min=0.0, min_exclusive=True)


@dataclass(frozen=True)
class CompactionParams:
    """The parameters of eqs. (1) and (2), each declared once (defaults: see the module text)."""

    enabled: bool = param(True, "cells stiffen with every pass (false: the soil field stays as built)")
    plateau_ratio: float = param(1.8, "ks after many passes / initial ks (eq. 1: r)", "",
                                 min=1.0, max=20.0)
    effort_scale: float = param(1.5, "reference passes per e-folding of the remaining gain "
                                "(eq. 1: E_c)", "", max=1000.0, **_POS)
    reference_force: float = param(40.0e3, "contact-force amplitude of a reference pass "
                                   "(eq. 2: F_ref)", "N", **_POS)
    reference_frequency: float = param(30.0, "frequency of a reference pass (eq. 2: f_ref)", "Hz",
                                       **_POS)
    reference_speed: float = param(1.0, "travel speed of a reference pass (eq. 2: v_ref)", "m/s",
                                   **_POS)
    load_exponent: float = param(1.0, "effort grows as (F_a / F_ref)^alpha (eq. 2: alpha)", "",
                                 min=0.0, max=5.0)
    loosening: float = param(0.0, "surface loosening in jump mode: effort times (1 - beta * "
                             "contact-loss share) (eq. 2: beta; 0 off)", "", min=0.0, max=100.0)
    damping_exponent: float = param(0.5, "cs = cs0 * (ks / ks0)^d as the cell stiffens", "",
                                    min=0.0, max=2.0)

    @classmethod
    def from_params(cls, values, prefix: str = "") -> "CompactionParams":
        """Build from a flat parameter dict (keys ``prefix + name``; others ignored, unknown ones
        under the prefix rejected, every bad value named)."""
        mine = {k[len(prefix):]: v for k, v in values.items() if k.startswith(prefix)}
        return record_from_params(cls, mine, source="compaction parameters")


COMPACTION_PARAMS = record_params(CompactionParams)


def stiffness_at(ks0, effort, p: CompactionParams):
    """Eq. (1): ks of cells with initial stiffness ks0 after effort E (reference passes)."""
    e = np.maximum(np.asarray(effort, float), 0.0)
    r = p.plateau_ratio
    return np.asarray(ks0, float) * (r - (r - 1.0) * np.exp(-e / p.effort_scale))


def pass_dose(speed, frequency, force_amplitude, loss_share, p: CompactionParams):
    """Eq. (2): the effort of one pass (reference passes)."""
    load = (p.reference_speed / np.maximum(speed, 1e-6)) * (np.asarray(frequency, float) / p.reference_frequency) \
        * (np.maximum(force_amplitude, 0.0) / p.reference_force) ** p.load_exponent
    return load * (1.0 - p.loosening * np.asarray(loss_share, float))


class CompactionState:
    """The state of every cell (flat arrays over the site grid) and the pass being applied.

    ``ks0``, ``cs0``: initial soil per cell; ``effort``: E per cell; ``passes``: passes applied;
    ``history``: per cell, the ks after each applied pass (lists, for the truth maps).
    :meth:`accumulate` adds samples while the drum is over cells; :meth:`commit` applies the
    pass of cells the drum has left (eq. 2, then eq. 1)."""

    def __init__(self, ks0: np.ndarray, cs0: np.ndarray, cell: float, weight: float,
                 params: CompactionParams):
        self.ks0 = np.asarray(ks0, float).ravel().copy()
        self.cs0 = np.asarray(cs0, float).ravel().copy()
        if self.ks0.shape != self.cs0.shape or not (np.all(self.ks0 > 0) and np.all(self.cs0 >= 0)):
            raise ValueError("ks0 must be > 0 and cs0 >= 0, one value per cell each")
        if not (math.isfinite(cell) and cell > 0 and math.isfinite(weight) and weight > 0):
            raise ValueError("cell size and static weight must be > 0")
        self.cell, self.weight, self.params = float(cell), float(weight), params
        n = self.ks0.size
        self.effort = np.zeros(n)
        self.passes = np.zeros(n, dtype=int)
        self.ks = self.ks0.copy()
        self.cs = self.cs0.copy()
        self.history: dict[int, list[float]] = {}
        # the pass in progress, per cell: time under the drum, cycles, |Fc - W| dt, time off the soil
        self._time = np.zeros(n)
        self._cycles = np.zeros(n)
        self._dev = np.zeros(n)
        self._off = np.zeros(n)

    def accumulate(self, cells: np.ndarray, dt: float, frequency: np.ndarray,
                   contact_force: np.ndarray, in_contact: np.ndarray) -> None:
        """Samples k = 0..n-1 (each ``dt`` s): ``cells[k]`` the cells under the drum (2-D int
        array, -1 = none), the excitation frequency, the contact force and contact state."""
        cells = np.asarray(cells)
        if cells.size == 0:
            return
        m = cells.shape[1]
        flat = cells.ravel()
        ok = flat >= 0
        idx = flat[ok]
        rep = lambda a: np.repeat(np.asarray(a, float), m)[ok]  # noqa: E731
        np.add.at(self._time, idx, dt)
        np.add.at(self._cycles, idx, rep(frequency) * dt)
        np.add.at(self._dev, idx, np.abs(rep(contact_force) - self.weight) * dt)
        np.add.at(self._off, idx, rep(~np.asarray(in_contact, bool)) * dt)

    def pending(self) -> np.ndarray:
        """Cells with a pass in progress."""
        return np.flatnonzero(self._time > 0)

    def commit(self, cells: np.ndarray) -> None:
        """Apply the passes in progress of ``cells`` (the drum has left them)."""
        cells = np.asarray(cells, int)
        cells = cells[self._time[cells] > 0]
        if cells.size == 0:
            return
        t = self._time[cells]
        speed = self.cell / t
        freq = self._cycles[cells] / t
        amp = 0.5 * math.pi * self._dev[cells] / t
        loss = self._off[cells] / t
        if self.params.enabled:
            dose = pass_dose(speed, freq, amp, loss, self.params)
            self.effort[cells] = np.maximum(self.effort[cells] + dose, 0.0)
            self.ks[cells] = stiffness_at(self.ks0[cells], self.effort[cells], self.params)
            self.cs[cells] = self.cs0[cells] * (self.ks[cells] / self.ks0[cells]) ** self.params.damping_exponent
        self.passes[cells] += 1
        for c, k in zip(cells.tolist(), self.ks[cells].tolist()):
            self.history.setdefault(c, []).append(k)
        for a in (self._time, self._cycles, self._dev, self._off):
            a[cells] = 0.0
