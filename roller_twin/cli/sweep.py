"""`roller-twin sweep`: steady-state frequency response of the roller on soil, to CSV (+ PNG).

Example (paper Fig. 5, low eccentric):
  roller-twin sweep --model 3dof --ks 58e6 --cs 210e3 --m0e0 0.98 --freq 10:45:1 --out sweep.csv
Columns: frequency_hz, top_mm, bottom_mm, phase_bot_deg, separated_fraction, fc_min_kn,
fc_max_kn (top/bottom = max downward/upward drum acceleration / Ω² in mm; phase_bot = lag of
the drum's lowest point behind the eccentric's lowest point, deg; separated_fraction = part of
the cycle with Fc <= 0). Every point is a verified periodic steady state (shooting).
Soil laws (--soil): linear, power (--k2), lundberg (--E, --nu, --drum-length, --drum-radius) and
lundberg+power (curved drum with hardening, paper Fig. 9: --E, --nu and --k2), e.g.
  roller-twin sweep --m0e0 2.32 --soil lundberg+power --E 100e6 --k2 1.06 --cs 180e3 --out f9.csv
"""
from __future__ import annotations

import sys
import time

from ..model.actuator import ActuatorConfig
from ..model.machine import MachineParams
from ..model.soil import CURVED_DRUM_LAWS, HARDENING_LAWS, SOIL_PARAMS, SoilParams
from ..model.sweep import frequency_sweep, parse_frequencies, plot_sweep, write_csv
from ..output import atomic_output, check_outputs
from .options import add_param_option

NAME = "sweep"
HELP = "steady-state frequency response (top/bottom amplitude, phase, contact loss) to CSV"


def add_arguments(parser) -> None:
    parser.add_argument("--model", choices=("3dof", "2dof"), default="3dof",
                        help="3dof: drum-frame-soil with loss of contact; 2dof: contact only")
    soil, machine = SoilParams(), MachineParams()    # defaults: the declared ones
    add_param_option(parser, SOIL_PARAMS, "ks", "soil stiffness, N/m (default %(default)g)")
    add_param_option(parser, SOIL_PARAMS, "cs", "soil damping, N*s/m (default %(default)g)")
    parser.add_argument("--m0e0", type=float, default=ActuatorConfig().eccentric_moment,
                        help="eccentric moment, kg*m (default %(default)g)")
    parser.add_argument("--freq", default="10:45:1", help="start:stop:step or comma list, Hz (default 10:45:1)")
    add_param_option(parser, SOIL_PARAMS, "ms_ratio", "apparent soil mass / drum mass (default %(default)g)")
    add_param_option(parser, SOIL_PARAMS, "law", "soil spring law: linear, power (hardening/softening), "
                     "lundberg (curved drum) or lundberg+power (curved drum with hardening, the "
                     "paper's Fig. 9 model); default %(default)s", flag="--soil")
    parser.add_argument("--k2", type=float, default=None,
                        help=f"power-law exponent (--soil power or lundberg+power; default {soil.k2:g})")
    parser.add_argument("--E", type=float, default=None,
                        help=f"soil modulus, Pa (--soil lundberg or lundberg+power; default {soil.E:g})")
    parser.add_argument("--nu", type=float, default=None,
                        help=f"Poisson's ratio (--soil lundberg or lundberg+power; default {soil.nu:g})")
    parser.add_argument("--drum-length", type=float, default=None,
                        help=f"drum length L, m (default {machine.drum_length:g})")
    parser.add_argument("--drum-radius", type=float, default=None,
                        help=f"drum radius R, m (default {machine.drum_radius:g})")
    parser.add_argument("--out", required=True, help="CSV file to write")
    parser.add_argument("--plot", metavar="FILE.png", default=None, help="also write a PNG plot")
    parser.add_argument("--overwrite", action="store_true", help="replace --out / --plot if they exist")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")


def run(args) -> int:
    if args.k2 is not None and args.law not in HARDENING_LAWS:
        raise ValueError(f"--k2 applies to --soil power or lundberg+power only (got --soil {args.law})")
    if (args.E is not None or args.nu is not None) and args.law not in CURVED_DRUM_LAWS:
        raise ValueError(f"--E/--nu apply to --soil lundberg or lundberg+power only "
                         f"(got --soil {args.law})")
    given = {k: getattr(args, k) for k in ("k2", "E", "nu") if getattr(args, k) is not None}
    soil = SoilParams(ks=args.ks, cs=args.cs, ms_ratio=args.ms_ratio, law=args.law, **given)
    mkw = {}
    if args.drum_length is not None:
        mkw["drum_length"] = args.drum_length
    if args.drum_radius is not None:
        mkw["drum_radius"] = args.drum_radius
    machine = MachineParams(**mkw)
    freqs = parse_frequencies(args.freq)
    check_outputs([(args.out, "file", "--out"), (args.plot, "file", "--plot")], overwrite=args.overwrite)
    t0 = time.perf_counter()
    tty = sys.stderr.isatty()
    not_steady = []

    def progress(i, n, r):
        if not r.steady:
            not_steady.append(r.frequency_hz)
        if args.quiet:
            return
        line = (f"sweep: {i}/{n}  {r.frequency_hz:g} Hz  top {r.top_mm:.3f} mm  "
                f"sep {r.separated_fraction:.2f}  ({time.perf_counter() - t0:.1f} s)")
        if tty:
            print("\r" + line.ljust(78), end="" if i < n else "\n", file=sys.stderr, flush=True)
        elif i == n or i % max(1, n // 10) == 0:
            print(line, file=sys.stderr, flush=True)

    rows = frequency_sweep(machine, soil, model=args.model, frequencies=freqs,
                           eccentric_moment=args.m0e0, progress=progress)
    with atomic_output(args.out, overwrite=args.overwrite, label="--out") as tmp:
        write_csv(rows, tmp)
    if not_steady:
        print(f"sweep: warning: no verified steady state at {', '.join(f'{f:g}' for f in not_steady)} Hz "
              f"(values from the best orbit found)", file=sys.stderr)
    if args.plot:
        with atomic_output(args.plot, overwrite=args.overwrite, label="--plot") as tmp:
            plot_sweep({f"m0e0 {args.m0e0:g} kg·m": rows}, tmp,
                       title=f"{args.model}, ks {args.ks:.3g} N/m, cs {args.cs:.3g} N·s/m, {args.law}")
    if not args.quiet:
        print(f"sweep: wrote {args.out} ({len(rows)} frequencies)"
              + (f" and {args.plot}" if args.plot else ""), file=sys.stderr)
    return 0
