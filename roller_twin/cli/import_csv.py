"""`roller-twin import-csv FILE -o OUT`: a DAQ CSV export -> RollerVibration bag.

Exit status (README): 0 done; 1 the file cannot be imported (one line: missing column, times
not increasing, not UTF-8, ...) or OUT cannot be written, nothing written; 2 bad command line;
3 damaged but imported (unreadable cells: their samples are NaN, one warning line per kind).
"""
from __future__ import annotations

import sys

from .options import add_param_option

NAME = "import-csv"
HELP = ("convert a DAQ CSV export (time, drum/frame acceleration, eccentric angle or "
        "once-per-revolution pulse; units on the command line) into a RollerVibration bag")


def _option(group, name: str, help: str | None = None, required: bool = False) -> None:
    """``--name`` for the import option ``name``, from its declaration (type, default, choices)."""
    from ..bag.csv_config import CSV_IMPORT_PARAMS
    add_param_option(group, CSV_IMPORT_PARAMS, name, help, required=required)


def add_arguments(p) -> None:
    p.add_argument("csv", metavar="FILE", help="CSV file with a header row")
    p.add_argument("-o", "--output", metavar="OUT", required=True, help="output bag directory")
    p.add_argument("--overwrite", action="store_true")
    g = p.add_argument_group("columns and units")
    _option(g, "time_col")
    _option(g, "time_unit")
    _option(g, "start_time", "s since the epoch added to the times (relative DAQ clocks)")
    _option(g, "drum_col")
    _option(g, "frame_col", "frame acceleration column (default: none)")
    _option(g, "acc_unit", required=True)
    _option(g, "gravity", "'included': a sensor at rest reads 1 g (DC/MEMS) and g is subtracted; "
                          "'excluded': AC-coupled sensors", required=True)
    _option(g, "frame_acc_unit", "unit of the frame column (default: --acc-unit)")
    _option(g, "frame_gravity", "gravity in the frame column (default: --gravity)")
    _option(g, "drum_sign", "+1 sensor axis up, -1 down")
    _option(g, "frame_sign")
    a = g.add_mutually_exclusive_group(required=True)
    _option(a, "angle_col", "eccentric angle column")
    _option(a, "pulse_col", "once-per-revolution pulse column")
    _option(g, "angle_unit")
    _option(g, "angle_sign")
    _option(g, "angle_offset", "rad, theta = sign*angle + offset (the eccentric is lowest at "
                               "theta = pi/2)")
    _option(g, "pulse_threshold", "pulse level (default: half-way between min and max)")
    _option(g, "pulse_angle", "theta at the pulse, rad (default pi/2: pulse with the eccentric "
                              "lowest)")
    _option(g, "frequency_col", "excitation frequency column (default: from the angle)")
    _option(g, "frequency_unit")
    _option(g, "eccentric_moment", "m0e0 in kg*m", required=True)
    _option(g, "sample_rate", "Hz (default: from the time column)")
    _option(g, "samples_per_message")
    _option(g, "topic")
    _option(g, "delimiter", "column delimiter (default: detected from the header row)")
    _option(g, "decimal", "decimal mark (default: detected; ',' for e.g. '1,5' numbers with ';' "
                          "delimiters)")


def run(args) -> int:
    from ..bag.import_csv import CsvImportConfig, import_csv

    from ..bag.csv_config import CSV_IMPORT_PARAMS

    # every import option the command line has (frame_id: the default, "drum")
    cfg = CsvImportConfig.from_params({p.name: getattr(args, p.name) for p in CSV_IMPORT_PARAMS
                                       if hasattr(args, p.name)})
    report = import_csv(args.csv, args.output, cfg, overwrite=args.overwrite)
    for problem in report.problems:
        print(f"roller-twin import-csv: warning: {problem}", file=sys.stderr)
    print(report.summary())
    print(f"wrote {args.output}")
    if report.problems:
        print(f"roller-twin import-csv: error: input damaged ({len(report.problems)} problem(s)); every "
              "readable sample was imported", file=sys.stderr)
    return report.exit_code
