"""Excitation-controller parameters: specs (``CONTROLLER_PARAMS``) and the validated config.

Units: frequency Hz, eccentric moment m0e0 kg*m, rates per second, times s, phase angles in
degrees in the parameter file (converted to rad in :class:`ControllerConfig`). Cross-parameter
rules (nominal and safe excitation inside the envelope, min < max) are checked too, with a
message naming the parameters. No rclpy import here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from ..params import Param, ParamError, validate

__all__ = ["CONTROLLER_PARAMS", "STRATEGIES", "ControllerConfig"]

STRATEGIES = ("fixed", "resonance_tracking", "decoupling_guard")

_POS = dict(min=0.0, min_exclusive=True)

CONTROLLER_PARAMS = (
    Param("strategy", "fixed", "excitation strategy", choices=STRATEGIES),
    Param("command_rate", 20.0, "how often the command is re-evaluated without a new estimate "
          "(staleness checks, slews); a command also follows every estimate", "Hz", min=0.1, max=1000.0),
    Param("nominal.frequency", 30.0, "nominal (fixed-strategy, start) excitation frequency", "Hz",
          min=0.0, max=100.0),
    Param("nominal.eccentric_moment", 0.98, "nominal (fixed-strategy, start) eccentric moment m0e0",
          "kg*m", min=0.0, max=20.0),
    # envelope: every command stays inside it, whatever the input
    Param("envelope.frequency_min", 20.0, "lowest frequency ever commanded", "Hz", min=0.0, max=100.0),
    Param("envelope.frequency_max", 40.0, "highest frequency ever commanded", "Hz", min=0.0, max=100.0),
    Param("envelope.eccentric_moment_min", 0.0, "lowest eccentric moment ever commanded", "kg*m",
          min=0.0, max=20.0),
    Param("envelope.eccentric_moment_max", 2.32, "highest eccentric moment ever commanded", "kg*m",
          min=0.0, max=20.0),
    Param("envelope.frequency_rate", 2.0, "largest commanded frequency change per second", "Hz/s",
          max=100.0, **_POS),
    Param("envelope.eccentric_moment_rate", 0.5, "largest commanded eccentric-moment change per second",
          "kg*m/s", max=20.0, **_POS),
    # resonance tracking: phase lag of the drum behind the eccentric rises with frequency
    Param("resonance_tracking.phase_setpoint", 100.0,
          "phase-lag set point (drum lowest point behind eccentric lowest point)", "deg",
          min=1.0, max=179.0),
    Param("resonance_tracking.kp", 2.0, "proportional gain: frequency per phase-lag error", "Hz/rad",
          min=0.0, max=100.0),
    Param("resonance_tracking.ki", 8.0, "integral gain: frequency rate per phase-lag error",
          "Hz/(rad*s)", min=0.0, max=1000.0),
    Param("resonance_tracking.deadband", 1.0, "phase-lag errors below this are treated as zero", "deg",
          min=0.0, max=30.0),
    Param("resonance_tracking.max_estimate_interval", 0.2,
          "integration step cap: a longer gap between usable estimates integrates this long", "s",
          max=10.0, **_POS),
    # decoupling guard: keep contact loss / RMV under a threshold (prevent jump mode)
    Param("decoupling_guard.action", "eccentric_moment",
          "what to lower when contact loss or RMV is too high",
          choices=("eccentric_moment", "frequency")),
    Param("decoupling_guard.contact_loss_max", 0.1, "largest tolerated contact-loss fraction of a cycle",
          "", min=0.0, max=1.0, min_exclusive=True),
    Param("decoupling_guard.rmv_max", 0.2, "largest tolerated RMV (A(Omega/2)/A(Omega))", "",
          max=10.0, **_POS),
    Param("decoupling_guard.recover_ratio", 0.5,
          "raise back toward nominal only when both measures are below this fraction of their maxima",
          "", min=0.0, max=1.0, max_exclusive=True),
    Param("decoupling_guard.filter_time", 0.3,
          "time constant of the exponential average of the measures (0: use each estimate as is)", "s",
          min=0.0, max=60.0),
    Param("decoupling_guard.recover_delay", 1.0,
          "the averaged measures must stay below recover_ratio this long before raising", "s",
          min=0.0, max=600.0),
    Param("decoupling_guard.recover_rate_ratio", 0.2,
          "recovery speed as a fraction of the envelope rate (lowering uses the full rate)", "",
          max=1.0, **_POS),
    # safety supervisor
    Param("safety.enabled", True, "supervise the estimate stream (hold, then ramp to the safe default)"),
    Param("safety.stale_timeout", 0.5, "an estimate older than this is stale", "s", max=60.0, **_POS),
    Param("safety.startup_timeout", 5.0, "before the first usable estimate, the stream counts as stale "
          "only after this long (nodes start in any order)", "s", max=600.0, **_POS),
    Param("safety.hold_time", 2.0, "hold the last command this long before ramping to the safe default",
          "s", min=0.0, max=600.0),
    Param("safety.recover_count", 3, "consecutive usable estimates needed to leave hold/fallback", "",
          min=1, max=1000),
    Param("safety.frequency", 30.0, "safe default frequency", "Hz", min=0.0, max=100.0),
    Param("safety.eccentric_moment", 0.98, "safe default eccentric moment", "kg*m", min=0.0, max=20.0),
)


@dataclass(frozen=True)
class ControllerConfig:
    """Validated controller settings (SI; phase angles in rad)."""

    strategy: str = "fixed"
    command_rate: float = 20.0
    nominal_frequency: float = 30.0
    nominal_eccentric_moment: float = 0.98
    frequency_min: float = 20.0
    frequency_max: float = 40.0
    eccentric_moment_min: float = 0.0
    eccentric_moment_max: float = 2.32
    frequency_rate: float = 2.0
    eccentric_moment_rate: float = 0.5
    phase_setpoint: float = math.radians(100.0)
    kp: float = 2.0
    ki: float = 8.0
    phase_deadband: float = math.radians(1.0)
    max_estimate_interval: float = 0.2
    guard_action: str = "eccentric_moment"
    contact_loss_max: float = 0.1
    rmv_max: float = 0.2
    recover_ratio: float = 0.5
    filter_time: float = 0.3
    recover_delay: float = 1.0
    recover_rate_ratio: float = 0.2
    safety_enabled: bool = True
    stale_timeout: float = 0.5
    startup_timeout: float = 5.0
    hold_time: float = 2.0
    recover_count: int = 3
    safe_frequency: float = 30.0
    safe_eccentric_moment: float = 0.98

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None = None, source: str = "controller parameters",
                    allow_unknown: bool = False) -> "ControllerConfig":
        """Build from a flat dotted-name dict (``CONTROLLER_PARAMS``); raises ParamError."""
        v = validate(CONTROLLER_PARAMS, dict(values or {}), source=source, allow_unknown=allow_unknown)
        cfg = cls(
            strategy=v["strategy"],
            command_rate=v["command_rate"],
            nominal_frequency=v["nominal.frequency"],
            nominal_eccentric_moment=v["nominal.eccentric_moment"],
            frequency_min=v["envelope.frequency_min"],
            frequency_max=v["envelope.frequency_max"],
            eccentric_moment_min=v["envelope.eccentric_moment_min"],
            eccentric_moment_max=v["envelope.eccentric_moment_max"],
            frequency_rate=v["envelope.frequency_rate"],
            eccentric_moment_rate=v["envelope.eccentric_moment_rate"],
            phase_setpoint=math.radians(v["resonance_tracking.phase_setpoint"]),
            kp=v["resonance_tracking.kp"],
            ki=v["resonance_tracking.ki"],
            phase_deadband=math.radians(v["resonance_tracking.deadband"]),
            max_estimate_interval=v["resonance_tracking.max_estimate_interval"],
            guard_action=v["decoupling_guard.action"],
            contact_loss_max=v["decoupling_guard.contact_loss_max"],
            rmv_max=v["decoupling_guard.rmv_max"],
            recover_ratio=v["decoupling_guard.recover_ratio"],
            filter_time=v["decoupling_guard.filter_time"],
            recover_delay=v["decoupling_guard.recover_delay"],
            recover_rate_ratio=v["decoupling_guard.recover_rate_ratio"],
            safety_enabled=v["safety.enabled"],
            stale_timeout=v["safety.stale_timeout"],
            startup_timeout=v["safety.startup_timeout"],
            hold_time=v["safety.hold_time"],
            recover_count=v["safety.recover_count"],
            safe_frequency=v["safety.frequency"],
            safe_eccentric_moment=v["safety.eccentric_moment"],
        )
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
