"""roller_twin.streams records <-> roller_twin_msgs messages (rclpy), vectorised.

float64[] fields are copied as whole buffers (numpy -> ``array.array('d')`` and back with
``np.frombuffer``), so a 2 kHz stream costs microseconds per message; values are copied bit
for bit (NaN included). Both sides are REP 103 (z up) already: no sign change here.
Time: ``stamp_ns`` (int ns) <-> ``builtin_interfaces/Time``.
"""
from __future__ import annotations

import array

import numpy as np
from builtin_interfaces.msg import Time
from roller_twin_msgs.msg import ExcitationCommand as ExcitationCommandMsg
from roller_twin_msgs.msg import RollerVibration, SoilStiffness, TwinTruth

from ..streams import (TRUTH_ARRAYS, VIBRATION_ARRAYS, ExcitationCommand, StiffnessEstimate,
                       TruthBlock, VibrationBlock, join_stamp, split_stamp)

__all__ = ["time_msg", "stamp_ns", "vibration_to_msg", "vibration_from_msg", "truth_to_msg",
           "truth_from_msg", "estimate_to_msg", "estimate_from_msg", "command_to_msg",
           "command_from_msg", "fix_to_msg"]

_EST_FIELDS = tuple(StiffnessEstimate.field_names())
_EST_UINT = ("cycle_index", "first_sample_index", "sample_count", "status", "pooled_cycles")
_EST_BOOL = ("valid", "soil_mass_identified")
_EST_STR = ("method", "reason")


def time_msg(ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds (>= 0)."""
    ns = int(ns)
    if ns < 0:
        raise ValueError(f"time stamp {ns} ns is negative")
    sec, nanosec = split_stamp(ns)
    return Time(sec=sec, nanosec=nanosec)


def stamp_ns(t: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return join_stamp(t.sec, t.nanosec)


def _to_seq(values) -> array.array:
    a = np.ascontiguousarray(values, dtype=np.float64).ravel()
    out = array.array("d")
    out.frombytes(a.tobytes())
    return out


def _from_seq(seq) -> np.ndarray:
    if len(seq) == 0:
        return np.zeros(0)
    return np.frombuffer(seq, dtype=np.float64).copy()


def vibration_to_msg(block: VibrationBlock, msg: RollerVibration | None = None) -> RollerVibration:
    msg = RollerVibration() if msg is None else msg
    msg.header.stamp = time_msg(block.stamp_ns)
    msg.header.frame_id = block.frame_id
    msg.first_index = int(block.first_index)
    msg.sample_rate = float(block.sample_rate)
    msg.eccentric_moment = float(block.eccentric_moment)
    for name in VIBRATION_ARRAYS:
        setattr(msg, name, _to_seq(getattr(block, name)))
    return msg


def vibration_from_msg(msg: RollerVibration) -> VibrationBlock:
    return VibrationBlock(stamp_ns=stamp_ns(msg.header.stamp), first_index=int(msg.first_index),
                          sample_rate=float(msg.sample_rate), eccentric_moment=float(msg.eccentric_moment),
                          frame_id=msg.header.frame_id,
                          **{name: _from_seq(getattr(msg, name)) for name in VIBRATION_ARRAYS})


def truth_to_msg(block: TruthBlock, msg: TwinTruth | None = None) -> TwinTruth:
    msg = TwinTruth() if msg is None else msg
    msg.header.stamp = time_msg(block.stamp_ns)
    msg.header.frame_id = "drum"
    msg.first_index = int(block.first_index)
    msg.sample_rate = float(block.sample_rate)
    msg.model = str(block.model)
    for name in TRUTH_ARRAYS:
        setattr(msg, name, _to_seq(getattr(block, name)))
    msg.in_contact = np.asarray(block.in_contact, dtype=bool).ravel().tolist()
    return msg


def truth_from_msg(msg: TwinTruth) -> TruthBlock:
    return TruthBlock(stamp_ns=stamp_ns(msg.header.stamp), first_index=int(msg.first_index),
                      sample_rate=float(msg.sample_rate), model=msg.model,
                      in_contact=np.array(msg.in_contact, dtype=bool),
                      **{name: _from_seq(getattr(msg, name)) for name in TRUTH_ARRAYS})


def estimate_to_msg(est: StiffnessEstimate, msg: SoilStiffness | None = None) -> SoilStiffness:
    msg = SoilStiffness() if msg is None else msg
    msg.header.stamp = time_msg(est.stamp_ns)
    msg.header.frame_id = est.frame_id
    for name in _EST_FIELDS:
        value = getattr(est, name)
        if name in _EST_UINT:
            value = int(value)
        elif name in _EST_BOOL:
            value = bool(value)
        elif name in _EST_STR:
            value = str(value)
        else:
            value = float(value)
        setattr(msg, name, value)
    return msg


def estimate_from_msg(msg: SoilStiffness) -> StiffnessEstimate:
    values = {name: getattr(msg, name) for name in _EST_FIELDS}
    return StiffnessEstimate(stamp_ns=stamp_ns(msg.header.stamp), frame_id=msg.header.frame_id, **values)


def command_to_msg(cmd: ExcitationCommand, msg: ExcitationCommandMsg | None = None) -> ExcitationCommandMsg:
    msg = ExcitationCommandMsg() if msg is None else msg
    msg.header.stamp = time_msg(cmd.stamp_ns)
    msg.header.frame_id = "drum"
    msg.frequency = float(cmd.frequency)
    msg.eccentric_moment = float(cmd.eccentric_moment)
    return msg


def command_from_msg(msg: ExcitationCommandMsg) -> ExcitationCommand:
    return ExcitationCommand(stamp_ns=stamp_ns(msg.header.stamp), frequency=float(msg.frequency),
                             eccentric_moment=float(msg.eccentric_moment))


def fix_to_msg(fix):
    """sensor_msgs/NavSatFix from a streams GnssFix."""
    from sensor_msgs.msg import NavSatFix, NavSatStatus
    msg = NavSatFix()
    msg.header.stamp = time_msg(fix.stamp_ns)
    msg.header.frame_id = fix.frame_id
    msg.status = NavSatStatus(status=int(fix.status), service=int(fix.service))
    msg.latitude, msg.longitude, msg.altitude = float(fix.latitude), float(fix.longitude), float(fix.altitude)
    msg.position_covariance = [float(c) for c in np.asarray(fix.position_covariance, float).ravel()]
    msg.position_covariance_type = int(fix.position_covariance_type)
    return msg
