"""The options of a DAQ CSV import (:mod:`.import_csv`), each declared once as a field of
:class:`CsvImportConfig`; :data:`CSV_IMPORT_PARAMS` (derived) gives the command line of
``roller-twin import-csv`` its defaults, choices and help. Light (no numpy): the command line
is built from it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..model.machine import ECCENTRIC_MOMENT_LOW
from ..params import param, record_from_params, record_params, validate_record
from ..topics import TOPICS

__all__ = ["CSV_IMPORT_PARAMS", "CsvImportConfig", "G0", "TIME_UNITS", "ACC_UNITS", "ANGLE_UNITS", "FREQ_UNITS"]

G0 = 9.80665   # m/s^2, standard gravity (the unit g)
#: factors to the message units (ns, m/s^2, rad, Hz) of the units the options accept
TIME_UNITS = {"s": 1e9, "ms": 1e6, "us": 1e3, "ns": 1.0}
ACC_UNITS = {"m/s2": 1.0, "g": G0, "mm/s2": 1e-3}
ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}
FREQ_UNITS = {"Hz": 1.0, "rpm": 1.0 / 60.0}

_SIGN = (-1, 1)


@dataclass(frozen=True)
class CsvImportConfig:
    """How to read one DAQ CSV export (conversions: :mod:`.import_csv`); each option declared once."""

    time_col: str = param("time", "time column")
    time_unit: str = param("s", "unit of the time column", choices=tuple(TIME_UNITS))
    start_time: float = param(0.0, "added to the times (s since the epoch) ", "s", min=0.0)
    drum_col: str = param("drum", "drum acceleration column")
    frame_col: str = param("", "frame acceleration column ('' = none)")
    acc_unit: str = param("m/s2", "unit of the acceleration columns", choices=tuple(ACC_UNITS))
    gravity: str = param("excluded", "does a sensor at rest read 1 g ('included') or 0 ('excluded')?",
                         choices=("included", "excluded"))
    frame_acc_unit: str = param("", "unit of the frame column ('' = acc_unit)",
                                choices=("",) + tuple(ACC_UNITS))
    frame_gravity: str = param("", "gravity in the frame column ('' = as gravity)",
                               choices=("", "included", "excluded"))
    drum_sign: int = param(1, "+1 if the drum sensor axis points up, -1 if down", choices=_SIGN)
    frame_sign: int = param(1, "+1 if the frame sensor axis points up, -1 if down", choices=_SIGN)
    angle_col: str = param("", "eccentric angle column ('' = use pulse_col)")
    angle_unit: str = param("rad", "unit of the angle column", choices=tuple(ANGLE_UNITS))
    angle_sign: int = param(1, "+1 if the angle increases with the eccentric rotation", choices=_SIGN)
    angle_offset: float = param(0.0, "theta = angle_sign * angle + angle_offset", "rad",
                                min=-2 * math.pi, max=2 * math.pi)
    pulse_col: str = param("", "once-per-revolution pulse column ('' = use angle_col)")
    pulse_threshold: float = param(0.0, "pulse level (0 = half-way between the first chunk's min "
                                   "and max)")
    pulse_angle: float = param(math.pi / 2, "theta at the pulse's rising edge", "rad", min=0.0,
                               max=2 * math.pi)
    frequency_col: str = param("", "excitation frequency column ('' = from the angle)")
    frequency_unit: str = param("Hz", "unit of the frequency column", choices=tuple(FREQ_UNITS))
    eccentric_moment: float = param(ECCENTRIC_MOMENT_LOW, "eccentric moment m0e0 in force", "kg*m", min=0.0,
                                    min_exclusive=True, max=20.0)
    sample_rate: float = param(0.0, "sample rate (0 = from the time column)", "Hz", min=0.0, max=1e6)
    samples_per_message: int = param(200, "samples per RollerVibration message", "", min=1,
                                     max=100000)
    topic: str = param(TOPICS["vibration"], "topic of the messages")
    frame_id: str = param("drum", "header.frame_id of the messages")
    delimiter: str = param("", "column delimiter ('' = detect from the header row)")
    decimal: str = param("", "decimal mark ('' = detect: ',' when the delimiter is ';' and the "
                         "numbers use commas)", choices=("", ".", ","))

    def __post_init__(self):
        validate_record(self, "CSV import")
        if bool(self.angle_col) == bool(self.pulse_col):
            raise ValueError("give exactly one of the eccentric angle column and the pulse column")
        if self.delimiter and self.decimal and self.delimiter == self.decimal:
            raise ValueError(f"delimiter and decimal mark are both {self.delimiter!r}")

    @classmethod
    def from_params(cls, values: dict) -> "CsvImportConfig":
        return record_from_params(cls, values, source="CSV import")


CSV_IMPORT_PARAMS = record_params(CsvImportConfig)
