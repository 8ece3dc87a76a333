"""What the roller's accelerometers report: noise, offset, drift, range saturation, quantisation.

Input and output are accelerations in m/s^2, positive **up** (the message-boundary convention,
REP 103), gravity excluded, sampled at ``sample_rate`` (Hz; the model does not resample — the
simulator delivers samples at this rate; the rate sets the time step of the drift).

Per channel (drum, frame; independent noise streams), in this order::

    measured = quantise(clip(true + offset + bias(t) + noise, -range, +range))

- ``noise_rms``: white Gaussian noise, absolute RMS in m/s^2 over the full bandwidth
  (0 .. sample_rate / 2). From a noise density n (m/s^2/sqrt(Hz)): noise_rms = n*sqrt(fs/2).
- ``offset``: constant bias, m/s^2.
- ``drift``: bias random walk, m/s^2/sqrt(s): bias(t + dt) = bias(t) + drift*sqrt(dt)*N(0, 1),
  starting at 0 (so the bias is ``offset + bias``). 0 disables it.
- ``range``: full scale, m/s^2 (> 0): readings are clipped at +-range and flagged as saturated
  (``last_saturated``, :meth:`measure_with_flags`). ``0`` means unlimited.
- ``quantisation``: LSB in m/s^2 (0 disables): readings are rounded to the nearest multiple.

Noise and drift of each channel come from their own generators spawned from ``seed``; generator
and drift states persist across calls, so splitting a record into consecutive blocks gives the same
readings as one call (up to rounding of the drift's running sum). Defaults: noise 0.05 m/s^2 RMS, +-50 g range, no offset, drift or quantisation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

import numpy as np

from ..params import param, record_from_params, record_params, validate
from .checks import all_finite
from .sensor_kernel import channel_readings

__all__ = ["SensorModel", "Measurement", "SENSOR_PARAMS", "SENSOR_PREFIX", "measure_like_a_roller"]

STANDARD_GRAVITY = 9.80665

SENSOR_PREFIX = "sensors."
_EMPTY = np.zeros(0)


@dataclass
class Measurement:
    """One block as measured: readings (m/s^2, up) and saturation masks (True where clipped)."""

    drum: np.ndarray
    frame: np.ndarray | None
    drum_saturated: np.ndarray
    frame_saturated: np.ndarray | None

    @property
    def any_saturated(self) -> bool:
        return bool(np.any(self.drum_saturated) or
                    (self.frame_saturated is not None and np.any(self.frame_saturated)))


@dataclass(eq=False, repr=False)
class SensorModel:
    """Drum and frame accelerometers (see module docstring for the model and units). Each
    setting is a field declaring its parameter (``SENSOR_PARAMS``); the noise and drift state
    starts from ``seed`` (:meth:`reset`)."""

    sample_rate: float = param(2000.0, "accelerometer sample rate", "Hz", min=0.0,
                               min_exclusive=True, max=1.0e6)
    noise_rms: float = param(0.05, "white noise RMS over the full bandwidth (absolute)", "m/s^2",
                             min=0.0)
    offset: float = param(0.0, "constant bias (drum and frame)", "m/s^2", min=-1000.0, max=1000.0)
    drift: float = param(0.0, "bias random walk intensity (bias step = drift*sqrt(dt)*N(0,1))",
                         "m/s^2/sqrt(s)", min=0.0)
    range: float = param(50.0 * STANDARD_GRAVITY, "full scale: readings clip at +-range "
                         "(0: unlimited)", "m/s^2", min=0.0)
    quantisation: float = param(0.0, "resolution (LSB); readings round to multiples (0: ideal)",
                                "m/s^2", min=0.0)
    seed: int = param(0, "seed of the noise generator", "", min=0)

    def __post_init__(self):
        values = validate(record_params(type(self)), {f.name: getattr(self, f.name)
                                                      for f in fields(self)}, source="SensorModel")
        for name, value in values.items():   # coerced (ints to floats)
            setattr(self, name, value)
        if self.range > 0 and self.quantisation > self.range:
            raise ValueError(f"SensorModel: quantisation {self.quantisation:g} m/s^2 exceeds the "
                             f"range {self.range:g} m/s^2")
        self.reset()

    @classmethod
    def from_params(cls, values: Mapping[str, Any], prefix: str = SENSOR_PREFIX) -> "SensorModel":
        """Build from flat parameters: keys ``prefix + name`` (others ignored; unknown ones under
        the prefix rejected with a :class:`~roller_twin.params.ParamError`)."""
        mine = {k: v for k, v in values.items() if k.startswith(prefix)}
        return record_from_params(cls, mine, source="sensor parameters", prefix=prefix)

    def reset(self) -> None:
        """Restart the noise stream and the drift from the seed."""
        # one generator per channel and source, so block boundaries do not change the stream
        seeds = np.random.SeedSequence(self.seed).spawn(4)
        self._noise_rng = [np.random.default_rng(seeds[0]), np.random.default_rng(seeds[1])]
        self._drift_rng = [np.random.default_rng(seeds[2]), np.random.default_rng(seeds[3])]
        self._bias = np.zeros(2)  # drift state of (drum, frame), m/s^2
        self.last_saturated: tuple[np.ndarray, np.ndarray | None] = (np.zeros(0, bool), None)

    @property
    def dt(self) -> float:
        """Sample interval, s."""
        return 1.0 / self.sample_rate

    @property
    def bias(self) -> tuple[float, float]:
        """Current total bias (offset + drift state) of (drum, frame), m/s^2."""
        return (self.offset + float(self._bias[0]), self.offset + float(self._bias[1]))

    def _channel(self, true: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        n = true.size
        walk = z = _EMPTY
        use_walk, use_noise = self.drift > 0.0 and n > 0, self.noise_rms > 0.0 and n > 0
        if use_walk:
            steps = self.drift * math.sqrt(self.dt) * self._drift_rng[k].standard_normal(n)
            walk = self._bias[k] + np.cumsum(steps)
            self._bias[k] = walk[-1]
        if use_noise:
            z = self._noise_rng[k].standard_normal(n)
        out = np.empty(n)
        saturated = np.empty(n, dtype=bool)
        channel_readings(true, self.offset, walk, use_walk, self.noise_rms, z, use_noise, self.range, out,
                         saturated)
        if self.quantisation > 0.0:
            q = self.quantisation
            out = q * np.round(out / q)
            if self.range > 0.0:  # the largest code inside the range
                top = q * math.floor(self.range / q + 1e-9)
                out = np.clip(out, -top, top)
        return out, saturated

    def measure_with_flags(self, drum_acc_up, frame_acc_up=None) -> Measurement:
        """Measure one block; ``frame_acc_up`` may be None (no frame sensor)."""
        drum = self._checked("drum_acc_up", drum_acc_up)
        frame = None if frame_acc_up is None else self._checked("frame_acc_up", frame_acc_up)
        if frame is not None and frame.shape != drum.shape:
            raise ValueError(f"drum and frame accelerations need the same shape, got "
                             f"{drum.shape} and {frame.shape}")
        d, ds = self._channel(drum, 0)
        if frame is not None:
            f, fs = self._channel(frame, 1)
        else:
            f = fs = None
        self.last_saturated = (ds, fs)
        return Measurement(d, f, ds, fs)

    def measure(self, drum_acc_up, frame_acc_up=None):
        """(drum_meas, frame_meas) in m/s^2, up; new arrays. Saturation masks of this block are
        in ``last_saturated`` (drum, frame)."""
        m = self.measure_with_flags(drum_acc_up, frame_acc_up)
        return m.drum, m.frame

    @staticmethod
    def _checked(name: str, values) -> np.ndarray:
        if isinstance(values, np.ndarray) and values.dtype == np.float64 and values.ndim == 1:
            arr = values   # read only: _channel makes new arrays
        else:
            try:
                arr = np.atleast_1d(np.asarray(values, dtype=float))
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be an array of numbers") from None
        if arr.ndim != 1:
            raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
        if not all_finite(arr):
            raise ValueError(f"{name} contains NaN or inf")
        return arr

    def __repr__(self):
        return (f"SensorModel(sample_rate={self.sample_rate:g}, noise_rms={self.noise_rms:g}, "
                f"offset={self.offset:g}, quantisation={self.quantisation:g}, "
                f"range={self.range:g}, drift={self.drift:g}, seed={self.seed})")


SENSOR_PARAMS = record_params(SensorModel)


def measure_like_a_roller(vib, noise: float = 0.02, offset: float = 0.5, drift: float = 0.01,
                          seed: int = 0):
    """A simulated VibrationBlock as an instrumented roller records it, in place: both
    accelerometers through one :class:`SensorModel` with white noise of ``noise`` times the
    block's drum acceleration RMS, ``offset`` (m/s^2) and bias ``drift`` (m/s^2/sqrt(s)); the
    contact force emptied (real rollers do not measure it). Returns ``vib``."""
    rms = float(np.sqrt(np.mean(vib.drum_acceleration**2)))
    sensors = SensorModel(sample_rate=vib.sample_rate, noise_rms=noise * rms, offset=offset,
                          drift=drift, seed=seed)
    vib.drum_acceleration, vib.frame_acceleration = sensors.measure(vib.drum_acceleration,
                                                                    vib.frame_acceleration)
    vib.contact_force = np.zeros(0)
    return vib
