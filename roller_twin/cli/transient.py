"""`roller-twin transient`: the paper's Fig. 12 study (2DOF, step in ks at several phases).

Prints one line per (step, phase) with the transient amplitude (% of the new steady-state drum
acceleration amplitude) and the settling time to the tolerance (cycles), then the ranges next to
the paper's (20-150 %, 1-7 cycles). ``--csv`` writes the table, ``--plot`` a PNG.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

NAME = "transient"
HELP = "Fig. 12 study: transient drum response to +-steps in soil stiffness at 8 phases"


def add_arguments(parser) -> None:
    from ..model.machine import ECCENTRIC_MOMENT_LOW
    from ..model.soil import MS_RATIO
    from ..model.transient import STUDY_CS, STUDY_FREQUENCY, STUDY_KS

    parser.add_argument("--frequency", type=float, default=STUDY_FREQUENCY,
                        help="excitation frequency, Hz (default %(default)g)")
    parser.add_argument("--eccentric-moment", type=float, default=ECCENTRIC_MOMENT_LOW,
                        help="m0e0, kg*m (default %(default)g)")
    parser.add_argument("--ks", type=float, default=STUDY_KS, help="soil stiffness before the step, N/m (default %(default)g)")
    parser.add_argument("--cs", type=float, default=STUDY_CS, help="soil damping, N*s/m (default %(default)g)")
    parser.add_argument("--ms-ratio", type=float, default=MS_RATIO, help="apparent soil mass / drum mass (default %(default)g)")
    parser.add_argument("--steps", default="-50,-25,25,50",
                        help="comma-separated stiffness steps in %% (default -50,-25,25,50)")
    parser.add_argument("--phases", type=int, default=8, help="phases per cycle (default 8)")
    parser.add_argument("--cycles", type=float, default=30.0, help="cycles simulated after the step (default %(default)g)")
    parser.add_argument("--tolerance", type=float, default=2.0, help="settling band, %% (default 2)")
    parser.add_argument("--csv", type=Path, help="write the table as CSV")
    parser.add_argument("--plot", type=Path, help="write a PNG of transient %% and settling cycles")
    parser.add_argument("--overwrite", action="store_true", help="replace --csv / --plot if they exist")


def parse_steps(text: str) -> list[float]:
    """'-50,25' -> [-0.5, 0.25]; clear ValueError on bad entries."""
    out = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            v = float(part)
        except ValueError:
            raise ValueError(f"--steps: {part!r} is not a number (percent)") from None
        if not math.isfinite(v) or v <= -100.0 or v == 0.0:
            raise ValueError(f"--steps: {part} %% must be finite, > -100 and not 0")
        out.append(v / 100.0)
    if not out:
        raise ValueError("--steps: give at least one step in %")
    return out


def plot_study(study, path: Path, title: str = "") -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for step in study.steps:
        ph = [c.phase_deg for c in study.cases if c.step == step]
        a.plot(ph, study.column("transient_pct", step), "o-", label=f"{100 * step:+g} %")
        b.plot(ph, study.column("settling_cycles", step), "o-", label=f"{100 * step:+g} %")
    a.axhspan(20, 150, color="0.9", zorder=0, label="paper 20-150 %")
    b.axhspan(1, 7, color="0.9", zorder=0, label="paper 1-7 cycles")
    a.set_xlabel("eccentric angle at the step (deg)")
    a.set_ylabel("transient amplitude (% of new steady state)")
    b.set_xlabel("eccentric angle at the step (deg)")
    b.set_ylabel(f"settling time to {100 * study.tolerance:g} % (cycles)")
    for ax in (a, b):
        ax.set_xticks(range(0, 360, 45))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title or f"ks step at {study.frequency:g} Hz, m0e0 {study.eccentric_moment:g} kg*m, "
                 f"ks {study.ks / 1e6:g} MN/m, cs {study.cs / 1e3:g} kN*s/m")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_csv(study, path: Path) -> None:
    Path(path).write_text("\n".join([study.CSV_HEADER] + study.csv_rows()) + "\n")


def run(args) -> int:
    from ..model.transient import PAPER_FIG12, transient_study
    from ..output import atomic_output, check_outputs

    steps = parse_steps(args.steps)
    check_outputs([(args.csv, "file", "--csv"), (args.plot, "file", "--plot")], overwrite=args.overwrite)
    if args.phases < 1:
        raise ValueError("--phases must be >= 1")
    if not (args.tolerance > 0 and math.isfinite(args.tolerance)):
        raise ValueError("--tolerance must be > 0 %")

    tty = sys.stderr.isatty()

    def progress(done, total):
        if tty:
            print(f"\rtransient: run {done}/{total}", end="" if done < total else "\n",
                  file=sys.stderr, flush=True)
        elif done == total or done % 8 == 0:
            print(f"transient: run {done}/{total}", file=sys.stderr, flush=True)

    study = transient_study(frequency=args.frequency, eccentric_moment=args.eccentric_moment,
                            ks=args.ks, cs=args.cs, ms_ratio=args.ms_ratio, steps=steps,
                            n_phases=args.phases, cycles_after=args.cycles,
                            tolerance=args.tolerance / 100.0, progress=progress)
    print(f"# 2DOF, {study.frequency:g} Hz, m0e0 {study.eccentric_moment:g} kg*m, ks "
          f"{study.ks / 1e6:g} MN/m, cs {study.cs / 1e3:g} kN*s/m")
    print(f"{'step %':>7} {'phase':>6} {'transient %':>12} {'settle cyc':>11} {'peak %':>8} "
          f"{'Fc min kN':>10}")
    for c in study.cases:
        print(f"{100 * c.step:>+7g} {c.phase_deg:>6g} {c.transient_pct:>12.1f} "
              f"{c.settling_cycles:>11.2f} {c.peak_pct:>8.1f} {c.fc_min / 1e3:>10.1f}")
    lo, hi = study.range("transient_pct")
    s_lo, s_hi = study.range("settling_cycles")
    p_lo, p_hi = PAPER_FIG12["transient_pct"]
    c_lo, c_hi = PAPER_FIG12["settling_cycles"]
    print(f"transient amplitude {lo:.0f}-{hi:.0f} % (paper {p_lo:g}-{p_hi:g} %); settling "
          f"{s_lo:.1f}-{s_hi:.1f} cycles (paper {c_lo:g}-{c_hi:g})")
    if not study.all_settled:
        print(f"note: some runs did not settle within {args.cycles:g} cycles (NaN); use --cycles",
              file=sys.stderr)
    if not study.contact_kept:
        print("note: the contact force goes negative in some runs: a real drum would lift off "
              "(the contact-only 2DOF model does not)", file=sys.stderr)
    if args.csv:
        with atomic_output(args.csv, overwrite=args.overwrite, label="--csv") as tmp:
            write_csv(study, tmp)
        print(f"wrote {args.csv}", file=sys.stderr)
    if args.plot:
        with atomic_output(args.plot, overwrite=args.overwrite, label="--plot") as tmp:
            plot_study(study, tmp)
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0
