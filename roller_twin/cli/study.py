"""`roller-twin study SPEC.yaml -o OUT`: closed-loop runs over a parameter grid on Dask.

Each run is one Dask task running the in-process closed loop (roller_twin.loop); see
roller_twin.batch.study for the spec. Writes OUT/runs.parquet, OUT/runs.csv (one row per
run), OUT/summary.md and OUT/summary.png; with --keep-bags every run's bag in OUT/runs/<run>/.
Exit status: 0 every run ok; 1 the spec, the set-up, the size (--max-runs) or the cluster is bad,
or the scheduler was lost or the output could not be written (nothing written); 4 some runs failed
(their rows say why); 130 interrupted (nothing written).
"""
from __future__ import annotations

import argparse
import sys

from ..batch.study import MAX_RUNS
from ..errors import EXIT_RUNS_FAILED

NAME = "study"
HELP = "closed-loop runs over a parameter grid / Monte Carlo samples, in parallel on Dask (no ROS)"


def add_dask_arguments(p: argparse.ArgumentParser) -> None:
    """--workers / --scheduler / --connect-timeout / --tls-* ... (shared with replay-many)."""
    from ..batch.cluster import default_workers
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the embedded Dask LocalCluster (default and at most: one per core, "
                        f"here {default_workers()}; more only add overhead and are capped, with a warning)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on an existing Dask cluster instead (tcp://HOST:8786, or tls://HOST:8786 with --tls-*)")
    p.add_argument("--connect-timeout", type=float, default=5.0, metavar="S",
                   help="seconds to wait for --scheduler to answer (default: 5)")
    p.add_argument("--tls-ca-file", metavar="PEM", default=None,
                   help="for a tls:// scheduler: the cluster's CA certificate (or Dask's distributed.comm.tls.ca-file)")
    p.add_argument("--tls-cert", metavar="PEM", default=None,
                   help="for a tls:// scheduler: this client's certificate (with its key, or give --tls-key)")
    p.add_argument("--tls-key", metavar="PEM", default=None, help="for a tls:// scheduler: this client's private key")
    p.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    p.add_argument("--progress", action="store_true", help="show progress even when not on a terminal")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress, no summary")


def dask_options(args, prog: str) -> dict:
    """The Dask keyword arguments of run_study / replay_many from the options above (the TLS
    files checked; a warning printer for a capped --workers)."""
    from ..batch.cluster import tls_security

    def warn(msg: str) -> None:
        print(f"roller-twin {prog}: warning: {msg}", file=sys.stderr)

    if not args.connect_timeout > 0:
        raise ValueError(f"--connect-timeout {args.connect_timeout:g}: must be > 0 s")
    return {"workers": args.workers, "scheduler": args.scheduler, "connect_timeout": args.connect_timeout,
            "security": tls_security(args.tls_ca_file, args.tls_cert, args.tls_key), "warn": warn}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC.yaml", help="study spec (scenario, params, duration, grid, samples)")
    p.add_argument("-o", "--output", metavar="OUT", required=True, help="output directory")
    p.add_argument("--keep-bags", action="store_true", help="record every run's bag under OUT/runs/<run>/")
    p.add_argument("--max-runs", type=int, default=MAX_RUNS, metavar="N",
                   help=f"refuse a study of more runs, saying what they would take (default: {MAX_RUNS})")
    add_dask_arguments(p)


def run(args) -> int:
    import os

    from ..batch.study import run_study

    os.environ.setdefault("MPLBACKEND", "Agg")
    show = False if args.quiet else (True if args.progress else None)
    result = run_study(args.spec, args.output, keep_bags=args.keep_bags, overwrite=args.overwrite, show_progress=show,
                       max_runs=args.max_runs, **dask_options(args, NAME))
    for row in result.rows:
        if row["status"] != "ok":
            print(f"roller-twin study: run {row['run']} failed: {row['reason']}", file=sys.stderr)
    bare = result.without_metrics
    if bare:
        print(f"roller-twin study: warning: {len(bare)} run{'s' if len(bare) > 1 else ''} without ks metrics "
              f"(run {', '.join(map(str, bare[:5]))}{', ...' if len(bare) > 5 else ''}): see the reason column",
              file=sys.stderr)
    if not args.quiet:
        ok = len(result.rows) - result.failed
        print(f"{len(result.rows)} runs ({ok} ok, {result.failed} failed) in {result.wall_s:.1f} s")
        for name in ("runs.parquet", "runs.csv", "summary.md", "summary.png"):
            print(f"wrote {result.out / name}")
        if args.keep_bags:
            print(f"wrote {result.out / 'runs'}/<run>/ (bags)")
    return EXIT_RUNS_FAILED if result.failed else 0
