"""Plain data records exchanged between the pure core, the ROS nodes and bag I/O.

These mirror the messages in ``msg_defs/msg`` field for field (REP 103: vertical positive
up, SI units) so that converting to an rclpy message or a rosbags message is a mechanical
copy (see ``roller_twin.nodes.convert`` and ``roller_twin.bag.convert``). Time stamps are
integer nanoseconds (``stamp_ns``), exactly as ``builtin_interfaces/Time`` carries them.
No rclpy import here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

__all__ = ["VibrationBlock", "StiffnessEstimate", "ExcitationCommand", "TruthBlock", "GnssFix",
           "STATUS", "status_text", "FIX_STATUS", "VIBRATION_ARRAYS", "TRUTH_ARRAYS",
           "float_arrays", "split_stamp", "join_stamp"]

_NS_PER_S = 1_000_000_000


def split_stamp(stamp_ns: int) -> tuple[int, int]:
    """Integer nanoseconds -> (sec, nanosec) with 0 <= nanosec < 1e9 (builtin_interfaces/Time)."""
    sec, nsec = divmod(int(stamp_ns), _NS_PER_S)
    return sec, nsec


def join_stamp(sec: int, nanosec: int) -> int:
    """(sec, nanosec) of a builtin_interfaces/Time -> integer nanoseconds."""
    return int(sec) * _NS_PER_S + int(nanosec)


def _arr():
    """A dataclass field defaulting to a new empty float64 array (a message's float64[] field)."""
    return field(default_factory=lambda: np.zeros(0), metadata={"float64_array": True})


def float_arrays(cls) -> tuple[str, ...]:
    """Names of a record's float64[] fields, in message order."""
    return tuple(f.name for f in fields(cls) if f.metadata.get("float64_array"))


@dataclass
class VibrationBlock:
    """One RollerVibration message: a block of synchronously sampled channels.

    Sample k is at ``stamp_ns + k / sample_rate`` s. Accelerations are m/s^2, positive up,
    gravity excluded. ``eccentric_angle`` in rad in [0, 2 pi), eccentric lowest at pi/2.
    ``contact_force`` (N, compression positive) is empty when not measured.
    """

    stamp_ns: int
    first_index: int
    sample_rate: float
    eccentric_moment: float
    drum_acceleration: np.ndarray = _arr()
    frame_acceleration: np.ndarray = _arr()
    eccentric_angle: np.ndarray = _arr()
    excitation_frequency: np.ndarray = _arr()
    contact_force: np.ndarray = _arr()
    frame_id: str = "drum"

    def __len__(self) -> int:
        return len(self.drum_acceleration)


@dataclass
class ExcitationCommand:
    """One ExcitationCommand message: frequency in Hz, eccentric moment m0e0 in kg*m."""

    stamp_ns: int
    frequency: float
    eccentric_moment: float


@dataclass
class TruthBlock:
    """One TwinTruth message: what only the simulator knows, sample-aligned with the
    VibrationBlock of the same ``first_index``. Displacements/velocities positive up (m, m/s)."""

    stamp_ns: int
    first_index: int
    sample_rate: float
    model: str = "3dof"
    ks: np.ndarray = _arr()
    cs: np.ndarray = _arr()
    soil_mass: np.ndarray = _arr()
    drum_displacement: np.ndarray = _arr()
    soil_displacement: np.ndarray = _arr()
    frame_displacement: np.ndarray = _arr()
    drum_velocity: np.ndarray = _arr()
    contact_force: np.ndarray = _arr()
    in_contact: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    drum_roll: np.ndarray = _arr()
    frame_roll: np.ndarray = _arr()
    travel_distance: np.ndarray = _arr()
    travel_speed: np.ndarray = _arr()
    site_x: np.ndarray = _arr()
    site_y: np.ndarray = _arr()

    def __len__(self) -> int:
        return len(self.ks)


VIBRATION_ARRAYS = float_arrays(VibrationBlock)
TRUTH_ARRAYS = float_arrays(TruthBlock)


# sensor_msgs/NavSatStatus status values
FIX_STATUS = {"UNKNOWN": -2, "NO_FIX": -1, "FIX": 0, "SBAS_FIX": 1, "GBAS_FIX": 2}


@dataclass
class GnssFix:
    """One sensor_msgs/NavSatFix message: WGS84 latitude/longitude (deg), altitude (m above the
    ellipsoid), ``status`` (:data:`FIX_STATUS`; GBAS_FIX = RTK), ``service`` bits (GPS 1,
    GLONASS 2, COMPASS 4, GALILEO 8), ENU position covariance (m^2, row-major 3x3) and its type
    (0 unknown, 1 approximated, 2 diagonal known, 3 known)."""

    stamp_ns: int
    latitude: float
    longitude: float
    altitude: float = 0.0
    status: int = 0
    service: int = 1
    position_covariance: np.ndarray = field(default_factory=lambda: np.zeros(9))
    position_covariance_type: int = 0
    frame_id: str = "gnss"


# SoilStiffness status bits (identical to the constants in SoilStiffness.msg)
STATUS = {
    "NOT_STEADY": 1,
    "JUMP_MODE": 2,
    "GAP": 4,
    "SATURATED": 8,
    "BAD_SAMPLES": 16,
    "NO_FRAME": 32,
    "LOW_AMPLITUDE": 64,
    "FIT_POOR": 128,
    "CONTACT_LOSS": 256,
    "SOIL_MASS_IDENTIFIED": 512,
}


def status_text(status: int) -> str:
    """Names of the bits set in a SoilStiffness status word, '|'-joined ('OK' if none)."""
    names = [name for name, bit in STATUS.items() if status & bit]
    return "|".join(names) if names else "OK"


NAN = math.nan


@dataclass
class StiffnessEstimate:
    """One SoilStiffness message (see msg_defs/msg/SoilStiffness.msg for every field).

    ``stamp_ns`` is the end of the analysed interval. Angles in rad, forces in N,
    stiffness N/m, damping N*s/m, modulus Pa. Non-computable numbers are NaN. ``ks`` is a
    tangent (dynamic) stiffness, ``ks_secant`` the secant P / z at the drum's lowest point
    (:mod:`roller_twin.estimation.modulus`).
    """

    stamp_ns: int
    cycle_index: int = 0
    duration: float = NAN
    first_sample_index: int = 0
    sample_count: int = 0
    ks: float = NAN
    cs: float = NAN
    ks_uncertainty: float = NAN
    frequency: float = NAN
    eccentric_moment: float = NAN
    valid: bool = False
    status: int = 0
    method: str = ""
    reason: str = ""
    quality: float = NAN
    ks_regression: float = NAN
    cs_regression: float = NAN
    ks_harmonic: float = NAN
    cs_harmonic: float = NAN
    ks_model_fit: float = NAN
    cs_model_fit: float = NAN
    soil_mass: float = NAN
    soil_mass_identified: bool = False
    phase_lag: float = NAN
    drum_amplitude: float = NAN
    contact_loss_fraction: float = NAN
    contact_force_max: float = NAN
    contact_force_min: float = NAN
    cmv: float = NAN
    rmv: float = NAN
    ccv: float = NAN
    e_modulus: float = NAN
    pooled_cycles: int = 0
    ks_secant: float = NAN
    frame_id: str = "drum"

    @classmethod
    def field_names(cls) -> list[str]:
        """Message fields (everything except stamp_ns and frame_id, which go in the header)."""
        return [f.name for f in fields(cls) if f.name not in ("stamp_ns", "frame_id")]
