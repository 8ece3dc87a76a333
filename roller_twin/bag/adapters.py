"""Measured-roller input: sensor_msgs/Imu (drum, frame) + sensor_msgs/JointState (eccentric)
-> VibrationBlock, with stream synchronisation. Pure numpy (no rclpy).

Accelerometers follow REP 145: ``linear_acceleration`` is the specific force in the sensor
frame, *gravity included* (a sensor at rest with its z axis up reads +g on z). The vertical
acceleration the estimator wants (positive up, gravity excluded) is
``a_up = sign * a[axis] - g`` where ``sign`` is +1 when the chosen sensor axis points up, -1
when it points down, and ``g`` is 0 when the device already removed gravity
(``gravity_included = False``).

The eccentric angle comes from a JointState joint (``position`` in rad, ``velocity`` in
rad/s): ``theta = wrap(angle_sign * position + angle_offset)`` in [0, 2 pi), with the
roller_twin convention that the eccentric is lowest (force straight down) at theta = pi/2;
``excitation_frequency = |velocity| / (2 pi)`` (from position differences when velocity is
empty). Positions are unwrapped across messages (using the velocity when present, so a joint
sampled slower than twice per revolution still unwraps correctly).

Synchronisation: the drum stream is the sample clock. Frame acceleration, angle and speed are
linearly interpolated at each drum sample time; a drum sample is emitted once every other
stream has data at or past it, or after ``max_latency`` s (the missing channel is then NaN,
which the estimator flags). Drum stamps define the blocks: a stamp that is off the nominal
``1 / sample_rate`` grid by more than a quarter period starts a new block (with its own stamp),
and a gap advances ``first_index`` by the number of missing samples, so the estimator sees
lost samples, jitter and time going backwards exactly as they were recorded.

The common span: streams never start and stop at the same instant (a 500 Hz encoder's last
sample lies up to 1.5 ms before the 2 kHz IMU's). Drum samples before the first sample of the
stream that starts last, and (at the end of the input) after the last sample of the stream
that stops first, are outside the streams' common span: they are *trimmed* (not emitted,
counted in :attr:`ImuJointAdapter.trimmed_start` / :attr:`~ImuJointAdapter.trimmed_end`),
not made NaN. Damage is what lies inside the span: a gap in the frame or joint stream (its
channel is NaN between two of its samples more than 2.5 of its own steps apart, never
interpolated across), a stream that lags more than ``max_latency`` or starts that much after
the drum stream (NaN until its data come), and the drum stream's own gaps (``first_index``).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..model.machine import ECCENTRIC_MOMENT_LOW
from ..params import param, record_from_params, record_params, validate_record
from ..streams import VibrationBlock

__all__ = ["ADAPTER_PARAMS", "AdapterConfig", "ImuJointAdapter", "decode_imu_accels", "wrap_angle",
           "split_blocks", "block_starts"]

TWO_PI = 2.0 * math.pi

_AXES = ("x", "y", "z")
_SIGNS = (-1, 1)


@dataclass(frozen=True)
class AdapterConfig:
    """How the Imu/JointState streams of a measured roller map onto a VibrationBlock (each field
    declares its parameter once; ``ADAPTER_PARAMS`` is derived from them)."""

    drum_topic: str = param("/drum/imu", "sensor_msgs/Imu topic of the drum (axle) accelerometer")
    frame_topic: str = param("/frame/imu", "sensor_msgs/Imu topic of the frame accelerometer "
                             "('' = none)")
    joint_topic: str = param("/eccentric/joint_states", "sensor_msgs/JointState topic of the eccentric")
    joint_name: str = param("", "joint name of the eccentric shaft ('' = the first joint)")
    drum_axis: str = param("z", "accelerometer axis that is vertical", choices=_AXES)
    drum_sign: int = param(1, "+1 if that axis points up, -1 if down", choices=_SIGNS)
    frame_axis: str = param("z", "frame accelerometer axis that is vertical", choices=_AXES)
    frame_sign: int = param(1, "+1 if that axis points up, -1 if down", choices=_SIGNS)
    gravity_included: bool = param(True, "accelerations include gravity (REP 145); subtract it")
    gravity: float = param(9.81, "gravity subtracted from the vertical reading", "m/s^2", min=0.0,
                           max=20.0)
    angle_sign: int = param(1, "+1 if the joint position increases with the eccentric angle",
                            choices=_SIGNS)
    angle_offset: float = param(0.0, "theta = angle_sign * position + angle_offset (eccentric "
                                "lowest at pi/2)", "rad", min=-2 * math.pi, max=2 * math.pi)
    eccentric_moment: float = param(ECCENTRIC_MOMENT_LOW, "eccentric moment m0e0 in force (not carried by the "
                                    "messages)", "kg*m", min=0.0, min_exclusive=True, max=20.0)
    sample_rate: float = param(0.0, "drum sample rate; 0 = estimate from the drum stamps", "Hz",
                               min=0.0, max=1e6)
    max_latency: float = param(0.5, "longest wait for the frame/joint streams before emitting NaN",
                               "s", min=0.0, max=60.0)

    def __post_init__(self):
        validate_record(self, "Imu/JointState adapter")

    @classmethod
    def from_params(cls, values: dict) -> "AdapterConfig":
        return record_from_params(cls, values, source="Imu/JointState adapter")

    @property
    def topics(self) -> list[str]:
        return [t for t in (self.drum_topic, self.frame_topic, self.joint_topic) if t]


ADAPTER_PARAMS = record_params(AdapterConfig)


def wrap_angle(theta: np.ndarray) -> np.ndarray:
    """Wrap angles (rad) into [0, 2 pi)."""
    out = np.mod(theta, TWO_PI)
    out[out >= TWO_PI] = 0.0
    return out


def decode_imu_accels(datas: Sequence[bytes]) -> tuple[np.ndarray, np.ndarray]:
    """(stamps ns int64[n], linear_acceleration float[n, 3]) of sensor_msgs/Imu CDR messages.

    Vectorised for messages of equal length (the usual case); others one by one.
    Raises ValueError for a message that is not an Imu.
    """
    n = len(datas)
    stamps = np.empty(n, dtype=np.int64)
    acc = np.empty((n, 3))
    i = 0
    while i < n:
        d = datas[i]
        if len(d) < 16 or d[:2] != b"\x00\x01":
            raise ValueError("not a little-endian CDR sensor_msgs/Imu message")
        (flen,) = struct.unpack_from("<I", d, 12)
        p = 12 + flen
        p += -p % 8
        off = 4 + p + 200
        if off + 24 + 72 != len(d):
            raise ValueError(f"message of {len(d)} bytes is not a sensor_msgs/Imu")
        j = i + 1
        while j < n and len(datas[j]) == len(d) and datas[j][12:16] == d[12:16]:
            j += 1
        raw = np.frombuffer(b"".join(datas[i:j]), np.uint8).reshape(j - i, len(d))
        sec = raw[:, 4:8].copy().view("<i4")[:, 0].astype(np.int64)
        nsec = raw[:, 8:12].copy().view("<u4")[:, 0].astype(np.int64)
        stamps[i:j] = sec * 1_000_000_000 + nsec
        acc[i:j] = raw[:, off:off + 24].copy().view("<f8")
        i = j
    return stamps, acc


class _Series:
    """Growable (time ns, values) buffer of one input stream; ``first``: its first stamp ever
    (None before any sample)."""

    def __init__(self, width: int):
        self.t = np.zeros(0, dtype=np.int64)
        self.v = np.zeros((0, width))
        self.first: int | None = None
        self.step: float | None = None

    def add(self, t: np.ndarray, v: np.ndarray) -> None:
        t = np.asarray(t, dtype=np.int64)
        if self.first is None and t.size:
            self.first = int(t.min())
        self.t = np.concatenate([self.t, t])
        self.v = np.concatenate([self.v, np.asarray(v, dtype=float).reshape(len(t), -1)])

    def drop_before(self, t: int) -> None:
        """Keep the last sample at or before t (for interpolation) and everything after."""
        k = int(np.searchsorted(self.t, t, side="right")) - 1
        if k > 0:
            self.t = self.t[k:]
            self.v = self.v[k:]

    def last(self) -> int | None:
        return int(self.t[-1]) if self.t.size else None

    def _step(self) -> float | None:
        """The stream's own sample step (ns): the median of its first steps, fixed once 16 are
        known (None before)."""
        if self.step is None and self.t.size > 16:
            d = np.diff(self.t[:65])
            d = d[d > 0]
            if d.size >= 16:
                self.step = float(np.median(d))
        return self.step

    def at(self, t: np.ndarray, tol_ns: float) -> np.ndarray:
        """Linear interpolation at times t; NaN outside [first - tol, last + tol] and inside a
        gap of the stream (two samples more than 2.5 of its steps and ``tol`` apart)."""
        out = np.full((len(t), self.v.shape[1]), np.nan)
        if self.t.size == 0:
            return out
        order_ok = self.t.size < 2 or bool(np.all(np.diff(self.t) > 0))
        ts, vs = (self.t, self.v) if order_ok else _monotonic(self.t, self.v)
        inside = (t >= ts[0] - tol_ns) & (t <= ts[-1] + tol_ns)
        step = self._step()
        if step is not None and ts.size > 1:
            k = np.clip(np.searchsorted(ts, t), 1, ts.size - 1)
            inside &= (ts[k] - ts[k - 1] <= max(2.5 * step, tol_ns)) | (t <= ts[k - 1] + tol_ns) \
                | (t >= ts[k] - tol_ns)
        x = (t - ts[0]).astype(float)
        xp = (ts - ts[0]).astype(float)
        for c in range(vs.shape[1]):
            out[inside, c] = np.interp(x[inside], xp, vs[:, c])
        return out


def _monotonic(t, v):
    """Keep samples whose time increases (a stream going back in time is cut at the jump)."""
    keep = np.ones(t.size, dtype=bool)
    keep[1:] = t[1:] > np.maximum.accumulate(t)[:-1]
    return t[keep], v[keep]


def block_starts(ts, fs: float, prev_t: int | None = None, max_len: int = 0):
    """(block start indices, stamp steps ns, irregular mask) of :func:`split_blocks`: a new
    block at every irregular step and every ``max_len`` samples from the last irregular one."""
    period = 1e9 / fs
    ts = np.asarray(ts, dtype=np.int64)
    steps = np.diff(np.concatenate([[prev_t], ts])) if prev_t is not None else \
        np.concatenate([[period], np.diff(ts)])
    irregular = np.abs(steps - period) > 0.25 * period
    cuts = set(np.flatnonzero(irregular).tolist()) | {0}
    if max_len > 0:
        regular = sorted(cuts) + [ts.size]
        for a, b in zip(regular[:-1], regular[1:]):
            cuts.update(range(a, b, max_len))
    return sorted(cuts), steps, irregular


def split_blocks(ts, drum, frame, theta, freq, fs: float, eccentric_moment: float, next_index: int,
                 prev_t: int | None = None, max_len: int = 0, frame_id: str = "drum"
                 ) -> tuple[list[VibrationBlock], int]:
    """Cut sample arrays (stamps ``ts`` in ns) into VibrationBlocks.

    A stamp off the nominal ``1/fs`` step from the previous sample by more than a quarter
    period starts a new block with its own stamp; a step of more than 1.5 periods also
    advances ``first_index`` over the missing samples. ``prev_t``: stamp of the sample before
    ``ts[0]`` (None at stream start). ``max_len`` > 0 caps the samples per block.
    Returns (blocks, the next first_index).
    """
    period = 1e9 / fs
    ts = np.asarray(ts, dtype=np.int64)
    if ts.size == 0:
        return [], next_index
    starts, steps, irregular = block_starts(ts, fs, prev_t, max_len)
    out = []
    for a, b in zip(starts, starts[1:] + [ts.size]):
        if irregular[a] and (a > 0 or prev_t is not None) and steps[a] > 1.5 * period:
            next_index += int(round(steps[a] / period)) - 1
        out.append(VibrationBlock(
            stamp_ns=int(ts[a]), first_index=int(next_index), sample_rate=float(fs),
            eccentric_moment=float(eccentric_moment), drum_acceleration=np.array(drum[a:b], dtype=float),
            frame_acceleration=np.array(frame[a:b], dtype=float) if frame is not None else np.zeros(0),
            eccentric_angle=np.array(theta[a:b], dtype=float),
            excitation_frequency=np.array(freq[a:b], dtype=float), frame_id=frame_id))
        next_index += b - a
    return out, next_index


class ImuJointAdapter:
    """Streaming Imu + JointState -> VibrationBlock converter (see module docstring).

    Feed decoded samples with :meth:`add_drum`, :meth:`add_frame`, :meth:`add_joint`
    (times in ns), collect blocks with :meth:`pop_blocks`; :meth:`flush` at end of stream.
    """

    def __init__(self, config: AdapterConfig | None = None):
        self.config = config or AdapterConfig()
        c = self.config
        self._axis = {"x": 0, "y": 1, "z": 2}
        self._g = c.gravity if c.gravity_included else 0.0
        self._drum = _Series(1)
        self._frame = _Series(1) if c.frame_topic else None
        self._joint = _Series(2)            # unwrapped position, velocity (joint units)
        self._joint_prev: tuple[int, float, float] | None = None
        self._fs = c.sample_rate or None
        self._next_index = 0
        self._last_t: int | None = None     # stamp of the last emitted drum sample
        self.samples_in = 0
        self.samples_out = 0
        self.trimmed_start = 0              # drum samples before / after the common span
        self.trimmed_end = 0

    @property
    def sample_rate(self) -> float | None:
        """The drum sample rate (configured, or estimated from the stamps; None: not yet)."""
        return self._fs

    # ------------------------------------------------------------------ input
    def _vertical(self, acc: np.ndarray, axis: str, sign: int) -> np.ndarray:
        acc = np.asarray(acc, dtype=float).reshape(-1, 3)
        return sign * acc[:, self._axis[axis]] - self._g

    def add_drum(self, stamps_ns, accel_xyz) -> None:
        """Drum accelerometer samples: stamps (ns) and linear_acceleration (m/s^2, [n, 3])."""
        self._drum.add(stamps_ns, self._vertical(accel_xyz, self.config.drum_axis, self.config.drum_sign))
        self.samples_in += len(stamps_ns)

    def add_frame(self, stamps_ns, accel_xyz) -> None:
        if self._frame is not None:
            self._frame.add(stamps_ns, self._vertical(accel_xyz, self.config.frame_axis,
                                                      self.config.frame_sign))

    def add_joint(self, stamps_ns, position, velocity=None) -> None:
        """Eccentric joint samples: position (rad, wrapped or not), velocity (rad/s) or None."""
        t = np.asarray(stamps_ns, dtype=np.int64)
        p = np.asarray(position, dtype=float)
        v = None if velocity is None else np.asarray(velocity, dtype=float)
        if t.size == 0:
            return
        if self._joint_prev is not None:
            t0, p0, v0 = self._joint_prev
            tt = np.concatenate([[t0], t])
            pp = np.concatenate([[p0], p])
            vv = None if v is None else np.concatenate([[v0], v])
        else:
            tt, pp, vv = t, p, v
        dp = np.diff(pp)
        if vv is not None and np.all(np.isfinite(vv)):
            pred = 0.5 * (vv[1:] + vv[:-1]) * np.diff(tt) * 1e-9
            inc = dp - TWO_PI * np.round((dp - pred) / TWO_PI)
        else:
            inc = dp - TWO_PI * np.round(dp / TWO_PI)
        unwrapped = pp[0] + np.concatenate([[0.0], np.cumsum(inc)])
        if self._joint_prev is not None:
            unwrapped = unwrapped[1:]
        if v is None:
            v = np.full(t.size, np.nan)
        self._joint.add(t, np.column_stack([unwrapped, v]))
        self._joint_prev = (int(t[-1]), float(unwrapped[-1]), float(v[-1]))

    # ------------------------------------------------------------------ output
    def _estimate_rate(self, final: bool) -> bool:
        if self._fs:
            return True
        t = self._drum.t
        if t.size < 64 and not (final and t.size >= 2):
            return False
        d = np.diff(t)
        d = d[d > 0]
        if d.size == 0:
            return False
        self._fs = 1e9 / float(np.median(d))
        return True

    def pop_blocks(self, final: bool = False) -> list[VibrationBlock]:
        """Blocks of every drum sample that can be synchronised now (all, with ``final``);
        samples outside the streams' common span are trimmed (module docstring)."""
        if not self._estimate_rate(final) or self._drum.t.size == 0:
            return []
        k = self._ready_count(final)
        if k == 0:
            return []
        ts = self._drum.t[:k]
        drum = self._drum.v[:k, 0]
        period = 1e9 / self._fs
        keep = self._in_span(ts, final, 1.5 * period)
        blocks = self._synchronised(ts[keep], drum[keep], period) if keep.any() else []
        # drop what was taken
        self._drum.t = self._drum.t[k:]
        self._drum.v = self._drum.v[k:]
        if keep.any():
            self._last_t = int(ts[keep][-1])
            for s in (self._frame, self._joint):
                if s is not None:
                    s.drop_before(self._last_t)
        self.samples_out += int(keep.sum())
        return blocks

    def _ready_count(self, final: bool) -> int:
        """How many of the buffered drum samples can go out now: those every other stream has
        reached, or older than ``max_latency`` (all of them with ``final``)."""
        t = self._drum.t
        if final:
            return len(t)
        horizon = t[-1] - int(self.config.max_latency * 1e9)
        ready = t[-1]
        for s in (self._frame, self._joint):
            if s is not None:
                ready = min(ready, s.last() if s.last() is not None else -2**62)
        limit = max(ready, horizon)
        # samples already emitted stay behind; emit t <= limit (in stream order)
        return int(np.searchsorted(np.maximum.accumulate(t), limit, side="right"))

    def _in_span(self, ts: np.ndarray, final: bool, tol: float) -> np.ndarray:
        """Mask of the drum samples ``ts`` inside the streams' common span: before anything was
        emitted, the leading ones earlier than the latest first sample of the other streams are
        out; at the end of the input (``final``) the trailing ones later than their earliest last
        sample. Counted in trimmed_start / trimmed_end (leading ones keep their first_index)."""
        keep = np.ones(ts.size, dtype=bool)
        others = [s for s in (self._frame, self._joint) if s is not None]
        firsts = [s.first for s in others if s.first is not None]
        if self._last_t is None and firsts:
            inside = ts >= max(firsts) - tol
            lead = int(np.argmax(inside)) if inside.any() else ts.size
            keep[:lead] = False
            self.trimmed_start += lead
            self._next_index += lead
        lasts = [s.last() for s in others]
        if final and others and None not in lasts:
            inside = ts <= min(lasts) + tol
            tail = ts.size - 1 - int(np.flatnonzero(inside)[-1]) if inside.any() else ts.size
            tail = min(tail, int(keep.sum()))
            if tail:
                keep[ts.size - tail:] = False
                self.trimmed_end += tail
        return keep

    def _synchronised(self, ts: np.ndarray, drum: np.ndarray, period: float) -> list[VibrationBlock]:
        """Blocks of the drum samples ``ts``: the other streams interpolated at their times."""
        tol = 1.5 * period
        frame = self._frame.at(ts, tol)[:, 0] if self._frame is not None else None
        joint = self._joint.at(ts, tol)
        pos, vel = joint[:, 0], joint[:, 1]
        if np.all(np.isnan(vel)) and ts.size >= 2 and np.all(np.diff(ts) > 0):
            vel = np.gradient(pos, (ts - ts[0]).astype(float) * 1e-9)  # no velocity in the messages
        c = self.config
        theta = wrap_angle(c.angle_sign * pos + c.angle_offset)
        theta[~np.isfinite(pos)] = np.nan
        freq = np.abs(vel) / TWO_PI
        return self._blocks(ts, drum, frame, theta, freq, period)

    def _blocks(self, ts, drum, frame, theta, freq, period) -> list[VibrationBlock]:
        blocks, self._next_index = split_blocks(ts, drum, frame, theta, freq, self._fs,
                                                self.config.eccentric_moment, self._next_index,
                                                self._last_t)
        return blocks

    def flush(self) -> list[VibrationBlock]:
        """End of stream: emit everything left."""
        return self.pop_blocks(final=True)
