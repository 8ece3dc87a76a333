"""Measured input: sensor_msgs/Imu (drum, frame) and JointState (the eccentric) batches of a bag
into vibration blocks through :class:`~.adapters.ImuJointAdapter`, counting what does not
decode; the drum samples outside the streams' common span are trimmed (a note, not damage).
"""
from __future__ import annotations

import math

from ..streams import VibrationBlock
from .adapters import AdapterConfig, ImuJointAdapter, decode_imu_accels
from .reader import RawMessage
from .typestore import IMU, JOINT_STATE, typestore

__all__ = ["ImuFeed"]


class ImuFeed:
    """Imu/JointState batches -> blocks through ImuJointAdapter."""

    def __init__(self, config: AdapterConfig, problems: list[str]):
        self.config = config
        self.adapter = ImuJointAdapter(config)
        self.problems = problems
        self.bad = 0
        self.missing_joint = False

    def __call__(self, batch: list[RawMessage]) -> list[VibrationBlock]:
        c = self.config
        by_topic: dict[str, list[RawMessage]] = {}
        for m in batch:
            by_topic.setdefault(m.topic, []).append(m)
        for topic, msgs in by_topic.items():
            if topic in (c.drum_topic, c.frame_topic):
                try:
                    stamps, acc = decode_imu_accels([m.data for m in msgs])
                except ValueError:
                    stamps, acc = self._imu_slow(msgs)
                (self.adapter.add_drum if topic == c.drum_topic else self.adapter.add_frame)(stamps, acc)
            elif topic == c.joint_topic:
                self._joints(msgs)
        return self.adapter.pop_blocks()

    def _imu_slow(self, msgs):
        import numpy as np
        ts = typestore()
        stamps, acc = [], []
        for m in msgs:
            try:
                msg = ts.deserialize_cdr(m.data, IMU)
            except Exception:  # rosbags raises assorted errors on bad bytes
                self.bad += 1
                continue
            stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
            a = msg.linear_acceleration
            acc.append((a.x, a.y, a.z))
        return np.asarray(stamps, dtype=np.int64), np.asarray(acc, dtype=float).reshape(-1, 3)

    def _joints(self, msgs):
        import numpy as np
        ts = typestore()
        stamps, pos, vel = [], [], []
        for m in msgs:
            try:
                msg = ts.deserialize_cdr(m.data, JOINT_STATE)
            except Exception:  # rosbags raises assorted errors on bad bytes
                self.bad += 1
                continue
            names = list(msg.name)
            if self.config.joint_name:
                if self.config.joint_name not in names:
                    self.missing_joint = True
                    continue
                k = names.index(self.config.joint_name)
            else:
                k = 0
            if len(msg.position) <= k:
                self.bad += 1
                continue
            stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
            pos.append(msg.position[k])
            vel.append(msg.velocity[k] if len(msg.velocity) > k else math.nan)
        if stamps:
            v = np.asarray(vel)
            self.adapter.add_joint(np.asarray(stamps, dtype=np.int64), np.asarray(pos),
                                   None if np.all(np.isnan(v)) else v)

    def finish(self) -> list[VibrationBlock]:
        return self.adapter.flush()

    def notes(self) -> list[str]:
        """The drum samples left out as outside the streams' common span (not damage)."""
        a = self.adapter
        fs = a.sample_rate or 0.0
        parts = [f"{n} drum sample(s){f' ({1e3 * n / fs:.1f} ms)' if fs else ''} {where}"
                 for n, where in ((a.trimmed_start, "before"), (a.trimmed_end, "after")) if n]
        return [f"trimmed {' and '.join(parts)} the streams' common span"] if parts else []

    def report(self) -> None:
        if self.bad:
            self.problems.append(f"{self.bad} Imu/JointState message(s) did not decode and were skipped")
        if self.missing_joint:
            self.problems.append(f"joint {self.config.joint_name!r} missing from some JointState messages "
                                 "(those were skipped)")
