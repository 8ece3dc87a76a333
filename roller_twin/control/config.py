"""Excitation-controller parameters: the validated config record and its specs (``CONTROLLER_PARAMS``).

Units: frequency Hz, eccentric moment m0e0 kg*m, rates per second, times s, phase angles in
degrees in the parameter file (converted to rad in :class:`ControllerConfig`). Cross-parameter
rules (nominal and safe excitation inside the envelope, min < max) are checked too, with a
message naming the parameters. No rclpy import here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from ..model.machine import ECCENTRIC_MOMENT_LOW
from ..params import ParamError, param, record_from_params, record_params

__all__ = ["CONTROLLER_PARAMS", "STRATEGIES", "ControllerConfig"]

STRATEGIES = ("fixed", "resonance_tracking", "decoupling_guard")

_POS = dict(min=0.0, min_exclusive=True)


@dataclass(frozen=True)
class ControllerConfig:
    """Validated controller settings (SI; phase angles in rad). Each field declares its
    parameter (dotted name, default in file units, bounds) once; ``CONTROLLER_PARAMS`` is
    derived from them."""

    strategy: str = param("fixed", "excitation strategy", choices=STRATEGIES)
    command_rate: float = param(
        20.0, "how often the command is re-evaluated without a new estimate (staleness checks, "
        "slews); a command also follows every estimate", "Hz", min=0.1, max=1000.0)
    nominal_frequency: float = param(
        30.0, "nominal (fixed-strategy, start) excitation frequency", "Hz",
        name="nominal.frequency", min=0.0, max=100.0)
    nominal_eccentric_moment: float = param(
        ECCENTRIC_MOMENT_LOW, "nominal (fixed-strategy, start) eccentric moment m0e0", "kg*m",
        name="nominal.eccentric_moment", min=0.0, max=20.0)
    # envelope: every command stays inside it, whatever the input
    frequency_min: float = param(20.0, "lowest frequency ever commanded", "Hz",
                                 name="envelope.frequency_min", min=0.0, max=100.0)
    frequency_max: float = param(40.0, "highest frequency ever commanded", "Hz",
                                 name="envelope.frequency_max", min=0.0, max=100.0)
    eccentric_moment_min: float = param(0.0, "lowest eccentric moment ever commanded", "kg*m",
                                        name="envelope.eccentric_moment_min", min=0.0, max=20.0)
    eccentric_moment_max: float = param(2.32, "highest eccentric moment ever commanded", "kg*m",
                                        name="envelope.eccentric_moment_max", min=0.0, max=20.0)
    frequency_rate: float = param(2.0, "largest commanded frequency change per second", "Hz/s",
                                  name="envelope.frequency_rate", max=100.0, **_POS)
    eccentric_moment_rate: float = param(
        0.5, "largest commanded eccentric-moment change per second", "kg*m/s",
        name="envelope.eccentric_moment_rate", max=20.0, **_POS)
    # resonance tracking: phase lag of the drum behind the eccentric rises with frequency
    phase_setpoint: float = param(
        100.0, "phase-lag set point (drum lowest point behind eccentric lowest point)", "deg",
        name="resonance_tracking.phase_setpoint", to_record=math.radians, min=1.0, max=179.0)
    kp: float = param(2.0, "proportional gain: frequency per phase-lag error", "Hz/rad",
                      name="resonance_tracking.kp", min=0.0, max=100.0)
    ki: float = param(8.0, "integral gain: frequency rate per phase-lag error", "Hz/(rad*s)",
                      name="resonance_tracking.ki", min=0.0, max=1000.0)
    phase_deadband: float = param(1.0, "phase-lag errors below this are treated as zero", "deg",
                                  name="resonance_tracking.deadband", to_record=math.radians,
                                  min=0.0, max=30.0)
    max_estimate_interval: float = param(
        0.2, "integration step cap: a longer gap between usable estimates integrates this long",
        "s", name="resonance_tracking.max_estimate_interval", max=10.0, **_POS)
    # decoupling guard: keep contact loss / RMV under a threshold (prevent jump mode)
    guard_action: str = param("eccentric_moment", "what to lower when contact loss or RMV is too high",
                              name="decoupling_guard.action", choices=("eccentric_moment", "frequency"))
    contact_loss_max: float = param(0.1, "largest tolerated contact-loss fraction of a cycle", "",
                                    name="decoupling_guard.contact_loss_max", min=0.0, max=1.0,
                                    min_exclusive=True)
    rmv_max: float = param(0.2, "largest tolerated RMV (A(Omega/2)/A(Omega))", "",
                           name="decoupling_guard.rmv_max", max=10.0, **_POS)
    recover_ratio: float = param(
        0.5, "raise back toward nominal only when both measures are below this fraction of their "
        "maxima", "", name="decoupling_guard.recover_ratio", min=0.0, max=1.0, max_exclusive=True)
    filter_time: float = param(
        0.3, "time constant of the exponential average of the measures (0: use each estimate as "
        "is)", "s", name="decoupling_guard.filter_time", min=0.0, max=60.0)
    recover_delay: float = param(
        1.0, "the averaged measures must stay below recover_ratio this long before raising", "s",
        name="decoupling_guard.recover_delay", min=0.0, max=600.0)
    recover_rate_ratio: float = param(
        0.2, "recovery speed as a fraction of the envelope rate (lowering uses the full rate)", "",
        name="decoupling_guard.recover_rate_ratio", max=1.0, **_POS)
    # safety supervisor
    safety_enabled: bool = param(True, "supervise the estimate stream (hold, then ramp to the safe "
                                 "default)", name="safety.enabled")
    stale_timeout: float = param(0.5, "an estimate older than this is stale", "s",
                                 name="safety.stale_timeout", max=60.0, **_POS)
    startup_timeout: float = param(
        5.0, "before the first usable estimate, the stream counts as stale only after this long "
        "(nodes start in any order)", "s", name="safety.startup_timeout", max=600.0, **_POS)
    hold_time: float = param(2.0, "hold the last command this long before ramping to the safe "
                             "default", "s", name="safety.hold_time", min=0.0, max=600.0)
    recover_count: int = param(3, "consecutive usable estimates needed to leave hold/fallback", "",
                               name="safety.recover_count", min=1, max=1000)
    safe_frequency: float = param(30.0, "safe default frequency", "Hz", name="safety.frequency",
                                  min=0.0, max=100.0)
    safe_eccentric_moment: float = param(ECCENTRIC_MOMENT_LOW, "safe default eccentric moment", "kg*m",
                                         name="safety.eccentric_moment", min=0.0, max=20.0)

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None = None, source: str = "controller parameters",
                    allow_unknown: bool = False) -> "ControllerConfig":
        """Build from a flat dotted-name dict (``CONTROLLER_PARAMS``); raises ParamError."""
        cfg = record_from_params(cls, values, source=source, allow_unknown=allow_unknown)
        cfg.check(source)
        return cfg

    def check(self, source: str = "controller parameters") -> None:
        """Cross-parameter rules; raises ParamError listing every violation."""
        problems = []
        if not self.frequency_min < self.frequency_max:
            problems.append(f"envelope.frequency_min = {self.frequency_min:g} Hz must be below "
                            f"envelope.frequency_max = {self.frequency_max:g} Hz")
        if not self.eccentric_moment_min < self.eccentric_moment_max:
            problems.append(f"envelope.eccentric_moment_min = {self.eccentric_moment_min:g} kg*m must be "
                            f"below envelope.eccentric_moment_max = {self.eccentric_moment_max:g} kg*m")
        for name, value, lo, hi, unit in (
                ("nominal.frequency", self.nominal_frequency, self.frequency_min, self.frequency_max, "Hz"),
                ("safety.frequency", self.safe_frequency, self.frequency_min, self.frequency_max, "Hz"),
                ("nominal.eccentric_moment", self.nominal_eccentric_moment, self.eccentric_moment_min,
                 self.eccentric_moment_max, "kg*m"),
                ("safety.eccentric_moment", self.safe_eccentric_moment, self.eccentric_moment_min,
                 self.eccentric_moment_max, "kg*m")):
            if not lo <= value <= hi:
                problems.append(f"{name} = {value:g} {unit}: must be inside the envelope [{lo:g}, {hi:g}]")
        if problems:
            raise ParamError(problems, source)


CONTROLLER_PARAMS = record_params(ControllerConfig)
