"""Report of a recorded twin run: read the bags, compare estimates with truth, write tables + PNG.

Inputs: the recorded run (rosbag2 MCAP with /twin/truth, /roller/vibration,
/roller/excitation_command and the live /roller/soil_stiffness) and the offline replay of that
run (its /roller/soil_stiffness). No rclpy import.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Sequence

import numpy as np

from ..bag.reader import BagReader
from ..bag.records import read_topics
from ..topics import TOPICS
from ..streams import ExcitationCommand, StiffnessEstimate, TruthBlock, VibrationBlock
from .metrics import RunMetrics, run_metrics, truth_series
from .plots import plot_run

__all__ = ["RunRecord", "read_run", "read_estimates", "compare_estimates", "write_report"]



@dataclass
class RunRecord:
    """The records of one bag, by topic (streams records, in recorded order)."""

    vibration: list[VibrationBlock] = field(default_factory=list)
    truth: list[TruthBlock] = field(default_factory=list)
    commands: list[ExcitationCommand] = field(default_factory=list)
    estimates: list[StiffnessEstimate] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


def read_run(path: str | Path) -> RunRecord:
    """Decode the twin topics of a bag (what is unreadable is listed in ``problems``)."""
    rec = RunRecord()
    sinks = {TOPICS["vibration"]: rec.vibration, TOPICS["truth"]: rec.truth, TOPICS["command"]: rec.commands,
             TOPICS["estimate"]: rec.estimates}
    with BagReader(path) as reader:
        got = read_topics(reader, [t for t in sinks if t in reader.topics])
        rec.problems = list(reader.problems)
    for topic, records in got.records.items():
        sinks[topic].extend(records)
    if got.bad:
        rec.problems.append(f"{got.bad} messages could not be decoded")
    return rec


def read_estimates(path: str | Path) -> list[StiffnessEstimate]:
    """The SoilStiffness records of a bag (e.g. a replay's output)."""
    return read_run(path).estimates


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def compare_estimates(live: Sequence[StiffnessEstimate], replayed: Sequence[StiffnessEstimate]
                      ) -> tuple[int, int, list[str]]:
    """(identical, compared, differences): field-by-field, bit for bit (NaN equals NaN).

    The replay may end with one more estimate than the live node published: at the end of the
    bag it flushes the last interval, which a live stream has not finished."""
    diffs = []
    same = 0
    for i, (a, b) in enumerate(zip(live, replayed)):
        bad = [f.name for f in fields(StiffnessEstimate) if not _same(getattr(a, f.name), getattr(b, f.name))]
        if bad:
            if len(diffs) < 5:
                diffs.append(f"estimate {i}: {', '.join(bad[:4])}")
        else:
            same += 1
    if len(replayed) == len(live) + 1:
        pass  # the replay's end-of-stream flush analyses the last, partial interval; live never ends
    elif len(live) != len(replayed):
        diffs.append(f"{len(live)} live estimates, {len(replayed)} replayed")
    return same, min(len(live), len(replayed)), diffs


def _write_metrics_csv(path: Path, metrics: RunMetrics) -> None:
    with open(path, "w", newline="") as f:   # inside the report's temporary directory
        w = csv.writer(f)
        w.writerow(["method", "estimates", "mape_pct", "worst_pct", "bias_pct", "p95_pct"])
        for m in metrics.methods:
            w.writerow([m.method, m.count, f"{m.mape_pct:.4f}", f"{m.worst_pct:.4f}", f"{m.bias_pct:.4f}",
                        f"{m.p95_pct:.4f}"])


def write_report(out_dir: str | Path, run_bag: str | Path, replay_bag: str | Path, *, title: str = "",
                 extra_lines: Sequence[str] = (), shown_dir: str | Path | None = None,
                 phase_setpoint_deg: float | None = None) -> tuple[Path, RunMetrics, dict]:
    """Write ``report.md``, ``metrics.csv`` and ``run.png`` into ``out_dir`` (a directory the
    caller writes through :mod:`roller_twin.output`, e.g. the demo's temporary report directory;
    ``shown_dir``: the name the report gives it, default ``out_dir``; ``phase_setpoint_deg``:
    the controller's phase-lag set point, drawn on the plot's phase panel — resonance tracking).

    Returns (report path, metrics, facts) where facts holds the live-vs-replay comparison."""
    out = Path(out_dir)
    shown = Path(shown_dir) if shown_dir is not None else out
    out.mkdir(parents=True, exist_ok=True)
    run = read_run(run_bag)
    replayed = read_estimates(replay_bag)
    truth = truth_series(run.truth)
    metrics = run_metrics(replayed, truth, run.vibration, run.commands)
    same, compared, diffs = compare_estimates(run.estimates, replayed)
    png = plot_run(out / "run.png", replayed, truth, run.commands, title=title,
                   phase_setpoint_deg=phase_setpoint_deg)
    _write_metrics_csv(out / "metrics.csv", metrics)
    ks_true = truth.ks[np.isfinite(truth.ks)]
    lines = [f"# {title or 'roller_twin run'}", ""]
    lines += list(extra_lines)
    lines += ["", "## Soil stiffness: estimates (offline replay) against the twin's truth", "",
              "Relative error of each valid estimate against the true ks averaged over the samples it "
              "analysed; `ks` is the published estimate.", ""]
    lines.append(metrics.table())
    if len(ks_true):
        lines += ["", f"True ks along the bed: {ks_true.min() / 1e6:.1f} – {ks_true.max() / 1e6:.1f} MN/m "
                      f"(mean {ks_true.mean() / 1e6:.1f} MN/m)."]
    lines += ["", "## Live against replay", "",
              f"Estimates of the live estimator node (recorded) and of the offline replay: {same} of {compared} "
              f"identical field by field." + ("" if not diffs else " Differences: " + "; ".join(diffs)), ""]
    if run.problems:
        lines += ["Problems reading the run bag: " + "; ".join(run.problems), ""]
    def where(p) -> Path:
        p = Path(p)
        return shown / p.relative_to(out) if p.is_relative_to(out) else p

    lines += ["## Files", "", f"- run bag: `{run_bag}`", f"- replay bag: `{where(replay_bag)}`",
              f"- plots: `{where(png)}`", f"- metrics: `{shown / 'metrics.csv'}`", ""]
    report = out / "report.md"
    report.write_text("\n".join(lines))
    facts = {"live_identical": same, "live_compared": compared, "live_differences": diffs,
             "problems": run.problems}
    return report, metrics, facts
