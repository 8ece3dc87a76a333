"""`roller-twin import-csv FILE -o OUT`: a DAQ CSV export -> RollerVibration bag.

Exit status (README): 0 done; 1 the file cannot be imported (one line: missing column, times
not increasing, not UTF-8, ...) or OUT cannot be written, nothing written; 2 bad command line;
3 damaged but imported (unreadable cells: their samples are NaN, one warning line per kind).
"""
from __future__ import annotations

import math
import sys

NAME = "import-csv"
HELP = ("convert a DAQ CSV export (time, drum/frame acceleration, eccentric angle or "
        "once-per-revolution pulse; units on the command line) into a RollerVibration bag")


def add_arguments(p) -> None:
    p.add_argument("csv", metavar="FILE", help="CSV file with a header row")
    p.add_argument("-o", "--output", metavar="OUT", required=True, help="output bag directory")
    p.add_argument("--overwrite", action="store_true")
    g = p.add_argument_group("columns and units")
    g.add_argument("--time-col", default="time")
    g.add_argument("--time-unit", choices=("s", "ms", "us", "ns"), default="s")
    g.add_argument("--start-time", type=float, default=0.0,
                   help="s since the epoch added to the times (relative DAQ clocks)")
    g.add_argument("--drum-col", default="drum")
    g.add_argument("--frame-col", default="", help="frame acceleration column (default: none)")
    g.add_argument("--acc-unit", choices=("m/s2", "g", "mm/s2"), required=True)
    g.add_argument("--gravity", choices=("included", "excluded"), required=True,
                   help="'included': a sensor at rest reads 1 g (DC/MEMS) and g is subtracted; "
                        "'excluded': AC-coupled sensors")
    g.add_argument("--frame-acc-unit", choices=("m/s2", "g", "mm/s2"), default="",
                   help="unit of the frame column (default: --acc-unit)")
    g.add_argument("--frame-gravity", choices=("included", "excluded"), default="",
                   help="gravity in the frame column (default: --gravity)")
    g.add_argument("--drum-sign", type=int, choices=(-1, 1), default=1, help="+1 sensor axis up, -1 down")
    g.add_argument("--frame-sign", type=int, choices=(-1, 1), default=1)
    a = g.add_mutually_exclusive_group(required=True)
    a.add_argument("--angle-col", default="", help="eccentric angle column")
    a.add_argument("--pulse-col", default="", help="once-per-revolution pulse column")
    g.add_argument("--angle-unit", choices=("rad", "deg"), default="rad")
    g.add_argument("--angle-sign", type=int, choices=(-1, 1), default=1)
    g.add_argument("--angle-offset", type=float, default=0.0,
                   help="rad, theta = sign*angle + offset (the eccentric is lowest at theta = pi/2)")
    g.add_argument("--pulse-threshold", type=float, default=0.0,
                   help="pulse level (default: half-way between min and max)")
    g.add_argument("--pulse-angle", type=float, default=math.pi / 2,
                   help="theta at the pulse, rad (default pi/2: pulse with the eccentric lowest)")
    g.add_argument("--frequency-col", default="", help="excitation frequency column (default: from the angle)")
    g.add_argument("--frequency-unit", choices=("Hz", "rpm"), default="Hz")
    g.add_argument("--eccentric-moment", type=float, required=True, help="m0e0 in kg*m")
    g.add_argument("--sample-rate", type=float, default=0.0, help="Hz (default: from the time column)")
    g.add_argument("--samples-per-message", type=int, default=200)
    g.add_argument("--topic", default="/roller/vibration")
    g.add_argument("--delimiter", default="", help="column delimiter (default: detected from the header row)")
    g.add_argument("--decimal", choices=(".", ","), default="",
                   help="decimal mark (default: detected; ',' for e.g. '1,5' numbers with ';' delimiters)")


def run(args) -> int:
    from ..bag.import_csv import CsvImportConfig, import_csv

    names = ("time_col", "time_unit", "start_time", "drum_col", "frame_col", "acc_unit", "gravity",
             "frame_acc_unit", "frame_gravity",
             "drum_sign", "frame_sign", "angle_col", "angle_unit", "angle_sign", "angle_offset", "pulse_col",
             "pulse_threshold", "pulse_angle", "frequency_col", "frequency_unit", "eccentric_moment",
             "sample_rate", "samples_per_message", "topic", "delimiter", "decimal")
    cfg = CsvImportConfig.from_params({n: getattr(args, n) for n in names})
    report = import_csv(args.csv, args.output, cfg, overwrite=args.overwrite)
    for problem in report.problems:
        print(f"roller-twin import-csv: warning: {problem}", file=sys.stderr)
    print(report.summary())
    print(f"wrote {args.output}")
    if report.problems:
        print(f"roller-twin import-csv: error: input damaged ({len(report.problems)} problem(s)); every "
              "readable sample was imported", file=sys.stderr)
    return report.exit_code
