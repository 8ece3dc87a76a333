"""Excitation actuator: how commanded frequency and eccentric moment become actual values.

The vibration motor cannot jump: the actual frequency f (Hz) moves toward the target at most
``frequency_slew`` Hz/s, the eccentric moment m0e0 (kg*m) at most ``eccentric_moment_rate``
kg*m/s (adjustable eccentrics), both ramps linear (rate-limited, no overshoot). Targets are
clamped into ``frequency_bounds`` and ``eccentric_moment_bounds``; NaN or inf commands are
rejected with ValueError. A slew or rate of 0 means "instantaneous".

For the eccentric phase the simulator needs the exact integral of the frequency over a step:
after :meth:`ExcitationActuator.update`, ``last_mean_frequency`` is the mean of f over that step
(theta advances by 2 pi * last_mean_frequency * dt, exact for the piecewise-linear ramp).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..params import ParamError, param, record_from_params, record_params, validate_record
from .machine import ECCENTRIC_MOMENT_LOW
from .ramp import approach, ramp_pair

__all__ = ["ExcitationActuator", "ActuatorConfig", "ACTUATOR_PARAMS", "ACTUATOR_PREFIX"]

ACTUATOR_PREFIX = "actuator."

_SOURCE = "ExcitationActuator"


@dataclass(frozen=True)
class ActuatorConfig:
    """The drive's bounds, rate limits and initial state (parameters ``actuator.*``), each
    declared once. Checked on construction: every bad value named at once, then min <= max of
    each bound pair and the initial values inside their bounds."""

    frequency_min: float = param(0.0, "lowest excitation frequency the drive allows (0: vibration "
                                 "off)", "Hz", min=0.0, max=200.0)
    frequency_max: float = param(45.0, "highest excitation frequency the drive allows", "Hz",
                                 min=0.0, max=200.0)
    eccentric_moment_min: float = param(0.0, "smallest eccentric moment m0e0", "kg*m", min=0.0,
                                        max=100.0)
    eccentric_moment_max: float = param(2.32, "largest eccentric moment m0e0 (DD138 high setting)",
                                        "kg*m", min=0.0, max=100.0)
    frequency_slew: float = param(5.0, "largest rate of change of the frequency (0: instantaneous)",
                                  "Hz/s", min=0.0)
    eccentric_moment_rate: float = param(0.5, "largest rate of change of m0e0 (0: instantaneous)",
                                         "kg*m/s", min=0.0)
    frequency: float = param(30.0, "initial (and initial target) frequency", "Hz", min=0.0,
                             max=200.0)
    eccentric_moment: float = param(ECCENTRIC_MOMENT_LOW, "initial (and initial target) m0e0 (DD138 low setting)",
                                    "kg*m", min=0.0, max=100.0)

    def __post_init__(self):
        validate_record(self, _SOURCE)
        fmin, fmax = self.frequency_bounds
        mmin, mmax = self.eccentric_moment_bounds
        problems = []
        if fmin > fmax:
            problems.append(f"frequency bounds ({fmin:g}, {fmax:g}) Hz: min must be <= max")
        if mmin > mmax:
            problems.append(f"eccentric moment bounds ({mmin:g}, {mmax:g}) kg*m: min must be <= max")
        if problems:
            raise ParamError(problems, _SOURCE)
        if not fmin <= self.frequency <= fmax:
            raise ParamError([f"initial frequency {self.frequency:g} Hz outside bounds "
                              f"[{fmin:g}, {fmax:g}]"], _SOURCE)
        if not mmin <= self.eccentric_moment <= mmax:
            raise ParamError([f"initial eccentric moment {self.eccentric_moment:g} kg*m outside "
                              f"bounds [{mmin:g}, {mmax:g}]"], _SOURCE)

    @property
    def frequency_bounds(self) -> tuple[float, float]:
        return float(self.frequency_min), float(self.frequency_max)

    @property
    def eccentric_moment_bounds(self) -> tuple[float, float]:
        return float(self.eccentric_moment_min), float(self.eccentric_moment_max)

    @classmethod
    def from_params(cls, values: Mapping[str, Any], prefix: str = ACTUATOR_PREFIX) -> "ActuatorConfig":
        """Build from flat parameters (keys ``prefix + name``; others ignored, unknown ones under
        the prefix rejected, every bad value named)."""
        mine = {k: v for k, v in values.items() if k.startswith(prefix)}
        return record_from_params(cls, mine, source="actuator parameters", prefix=prefix)


ACTUATOR_PARAMS = record_params(ActuatorConfig)
_DEFAULT = ActuatorConfig()


def _finite(name: str, value: Any) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


class ExcitationActuator:
    """Rate-limited, bounded excitation drive (frequency in Hz, eccentric moment in kg*m)."""

    def __init__(self, frequency_bounds: tuple[float, float] = _DEFAULT.frequency_bounds,
                 eccentric_moment_bounds: tuple[float, float] = _DEFAULT.eccentric_moment_bounds,
                 frequency_slew: float = _DEFAULT.frequency_slew,
                 eccentric_moment_rate: float = _DEFAULT.eccentric_moment_rate,
                 frequency: float = _DEFAULT.frequency,
                 eccentric_moment: float = _DEFAULT.eccentric_moment):
        fmin, fmax = (_finite("frequency_bounds", b) for b in frequency_bounds)
        mmin, mmax = (_finite("eccentric_moment_bounds", b) for b in eccentric_moment_bounds)
        self._init(ActuatorConfig(frequency_min=fmin, frequency_max=fmax,
                                  eccentric_moment_min=mmin, eccentric_moment_max=mmax,
                                  frequency_slew=frequency_slew,
                                  eccentric_moment_rate=eccentric_moment_rate,
                                  frequency=frequency, eccentric_moment=eccentric_moment))

    def _init(self, cfg: ActuatorConfig) -> None:
        #: the (checked) settings the actuator was built from
        self.config = cfg
        self.frequency_bounds = cfg.frequency_bounds
        self.eccentric_moment_bounds = cfg.eccentric_moment_bounds
        self.frequency_slew = float(cfg.frequency_slew)
        self.eccentric_moment_rate = float(cfg.eccentric_moment_rate)
        self.frequency = float(cfg.frequency)
        self.eccentric_moment = float(cfg.eccentric_moment)
        self.target_frequency = self.frequency
        self.target_eccentric_moment = self.eccentric_moment
        self.last_mean_frequency = self.frequency
        self.last_mean_eccentric_moment = self.eccentric_moment
        #: True when the last set_target had to clamp a value into the bounds
        self.clamped = False

    @classmethod
    def from_config(cls, cfg: ActuatorConfig) -> "ExcitationActuator":
        """An actuator at the initial state of ``cfg``."""
        act = cls.__new__(cls)
        act._init(cfg)
        return act

    @classmethod
    def from_params(cls, values: Mapping[str, Any], prefix: str = ACTUATOR_PREFIX
                    ) -> "ExcitationActuator":
        """Build from flat parameters (keys ``prefix + name``; others ignored, unknown ones under
        the prefix rejected)."""
        return cls.from_config(ActuatorConfig.from_params(values, prefix))

    def set_target(self, frequency: float, eccentric_moment: float) -> tuple[float, float]:
        """Command new targets (Hz, kg*m); values outside the bounds are clamped (``clamped``
        tells). Returns the (clamped) targets. NaN/inf raise ValueError, state unchanged."""
        f = _finite("commanded frequency", frequency)
        m = _finite("commanded eccentric moment", eccentric_moment)
        fc = min(max(f, self.frequency_bounds[0]), self.frequency_bounds[1])
        mc = min(max(m, self.eccentric_moment_bounds[0]), self.eccentric_moment_bounds[1])
        self.clamped = (fc != f) or (mc != m)
        self.target_frequency, self.target_eccentric_moment = fc, mc
        return fc, mc

    def update(self, dt: float) -> tuple[float, float]:
        """Advance ``dt`` s (>= 0): move toward the targets within the rate limits; return the
        actual (frequency Hz, eccentric moment kg*m) at the end of the step."""
        dt = _finite("dt", dt)
        if dt < 0.0:
            raise ValueError(f"dt must be >= 0, got {dt!r}")
        self.frequency, self.last_mean_frequency = approach(
            self.frequency, self.target_frequency, self.frequency_slew, dt)
        self.eccentric_moment, self.last_mean_eccentric_moment = approach(
            self.eccentric_moment, self.target_eccentric_moment, self.eccentric_moment_rate, dt)
        return self.frequency, self.eccentric_moment

    def ramp(self, n: int, dt: float):
        """``n`` consecutive :meth:`update` steps of ``dt`` s (> 0) at once, bit-identical to them
        (:func:`.ramp.ramp_steps`). Returns arrays of length n: frequency (Hz) at each step's
        start, its mean over the step, m0e0 (kg*m) at the start, its mean."""
        f0, fm, m0, mm = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        self.frequency, self.eccentric_moment = ramp_pair(
            float(self.frequency), float(self.target_frequency), float(self.frequency_slew),
            float(self.eccentric_moment), float(self.target_eccentric_moment), float(self.eccentric_moment_rate),
            float(dt), f0, fm, m0, mm)
        if n:
            self.last_mean_frequency, self.last_mean_eccentric_moment = float(fm[-1]), float(mm[-1])
        return f0, fm, m0, mm

    def time_to_target(self) -> float:
        """Seconds until both actual values reach their targets (0 if there)."""
        t = 0.0
        for actual, target, rate in ((self.frequency, self.target_frequency, self.frequency_slew),
                                     (self.eccentric_moment, self.target_eccentric_moment,
                                      self.eccentric_moment_rate)):
            if actual != target and rate > 0.0:
                t = max(t, abs(target - actual) / rate)
        return t

    @property
    def at_target(self) -> bool:
        return (self.frequency == self.target_frequency and
                self.eccentric_moment == self.target_eccentric_moment)

    def __repr__(self):
        return (f"ExcitationActuator(frequency={self.frequency:g} Hz -> {self.target_frequency:g}, "
                f"eccentric_moment={self.eccentric_moment:g} kg*m -> "
                f"{self.target_eccentric_moment:g})")
