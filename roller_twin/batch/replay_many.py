"""``roller-twin replay-many INPUT... -o OUT``: a fleet of bags through the estimator, one Dask
task per bag running ``replay``'s code (:func:`roller_twin.bag.replay.replay`, no rclpy import).

- ``OUT/<bag name>/``: what ``roller-twin replay BAG -o`` writes for that bag (the estimates as a
  rosbag2 MCAP bag; with ``copy_input`` the input topics too);
- ``OUT/estimates.parquet``: every estimate of every bag, a ``bag`` column first, then
  ``stamp_ns`` and the SoilStiffness fields (SI units, as the message);
- ``OUT/bags.parquet``: one row per bag (``bag``, ``input``, ``status`` ok / damaged / failed,
  ``messages``, ``samples``, ``estimates``, ``valid``, ``problems``, ``wall_s``).

A damaged bag (``replay`` processed what was readable and listed problems) or an unreadable one
(``replay`` refused it) is reported in its row; the other bags are processed. Bag names are the
directory name (or the .mcap file's stem); a name that repeats gets ``-2``, ``-3`` ....
"""
from __future__ import annotations

import glob
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from ..streams import StiffnessEstimate

__all__ = ["expand_inputs", "bag_names", "replay_one", "replay_many", "BAG_COLUMNS", "ESTIMATE_COLUMNS",
           "ReplayManyResult", "ReplayOptions"]

BAG_COLUMNS = [("bag", "str"), ("input", "str"), ("status", "str"), ("messages", "int"), ("samples", "int"),
               ("estimates", "int"), ("valid", "int"), ("problems", "str"), ("wall_s", "float")]


def _estimate_columns() -> list[tuple[str, str]]:
    ref = StiffnessEstimate(stamp_ns=0)
    cols = [("bag", "str"), ("stamp_ns", "int")]
    for name in StiffnessEstimate.field_names():
        v = getattr(ref, name)
        cols.append((name, "bool" if isinstance(v, bool) else "int" if isinstance(v, int)
                     else "str" if isinstance(v, str) else "float"))
    return cols + [("frame_id", "str")]


ESTIMATE_COLUMNS = _estimate_columns()


@dataclass(frozen=True)
class ReplayOptions:
    """``roller-twin replay``'s options for every bag (the estimator from ``params``)."""

    topic: str = "/roller/vibration"
    output_topic: str = "/roller/soil_stiffness"
    params: str | None = None
    copy_input: bool = False
    merge: bool = True
    adapter: object = None   # roller_twin.bag.adapters.AdapterConfig or None


def expand_inputs(patterns: Sequence[str]) -> list[Path]:
    """Bag directories / .mcap files, globs expanded (sorted); a glob matching nothing is an
    error (ValueError), a plain path that does not exist stays (its bag's row will say so)."""
    out: list[Path] = []
    for pat in patterns:
        if any(c in pat for c in "*?["):   # a glob pattern
            hits = sorted(glob.glob(pat))
            if not hits:
                raise ValueError(f"no bag matches {pat}")
            out += [Path(h) for h in hits]
        else:
            out.append(Path(pat))
    seen = set()
    unique = []
    for p in out:
        key = p.resolve()
        if key not in seen:
            seen.add(key)
            unique.append(p)
    if not unique:
        raise ValueError("no input bags")
    return unique


def bag_names(paths: Sequence[Path]) -> list[str]:
    """Output names: the bag directory's name or the .mcap's stem, made unique."""
    names, used = [], {}
    for p in paths:
        base = p.stem if p.suffix == ".mcap" else p.name
        base = base or "bag"
        n = used.get(base, 0) + 1
        used[base] = n
        names.append(base if n == 1 else f"{base}-{n}")
    return names


class _Capture:
    """The estimator ``replay`` runs, keeping every estimate it hands over (what replay writes to
    the output bag), so the fleet table needs no second read of that bag."""

    def __init__(self, estimator):
        self.estimator = estimator
        self.estimates: list[StiffnessEstimate] = []

    def process(self, block, sink=None):
        if sink is None:
            out = self.estimator.process(block)
            self.estimates.extend(out)
            return out

        def both(batch):
            self.estimates.extend(batch)
            sink(batch)
        return self.estimator.process(block, sink=both)

    def flush(self):
        out = self.estimator.flush()
        self.estimates.extend(out)
        return out

    @property
    def stats(self) -> dict:
        return getattr(self.estimator, "stats", {})


def replay_one(task: dict) -> dict:
    """One bag (a Dask task): ``replay`` into ``task['output']``, keeping its estimates.
    Returns ``{"row": bags.parquet row, "estimates": {column: values}}``; never raises for a bad
    bag (its row says why)."""
    from ..bag.replay import replay
    from ..cli.replay import make_estimator

    opts: ReplayOptions = task["options"]
    t0 = time.perf_counter()
    row = {"bag": task["bag"], "input": task["input"], "status": "failed", "messages": 0, "samples": 0,
           "estimates": 0, "valid": 0, "problems": "", "wall_s": math.nan}
    columns = {c: [] for c, _ in ESTIMATE_COLUMNS}
    try:
        capture = _Capture(make_estimator(opts.params))
        result = replay(task["input"], task["output"], estimator=capture, topic=opts.topic,
                        output_topic=opts.output_topic, copy_input=opts.copy_input, adapter=opts.adapter,
                        merge=opts.merge, overwrite=True)   # overwrite: only a lost attempt's partial bag
        estimates = capture.estimates
    except (ValueError, OSError) as exc:   # replay refused the input: one line, as `replay` prints it
        row["problems"] = " ".join(str(exc).split()) or type(exc).__name__
        row["wall_s"] = time.perf_counter() - t0
        return {"row": row, "estimates": columns}
    row.update(status="damaged" if result.problems else "ok", messages=result.messages, samples=result.samples,
               estimates=result.estimates, valid=result.valid, problems="; ".join(result.problems),
               wall_s=time.perf_counter() - t0)
    for e in estimates:
        columns["bag"].append(task["bag"])
        columns["stamp_ns"].append(int(e.stamp_ns))
        for name in StiffnessEstimate.field_names():
            columns[name].append(getattr(e, name))
        columns["frame_id"].append(e.frame_id)
    return {"row": row, "estimates": columns}


@dataclass
class ReplayManyResult:
    rows: list[dict]
    out: Path
    wall_s: float

    @property
    def bad(self) -> list[dict]:
        return [r for r in self.rows if r["status"] != "ok"]


def replay_many(inputs: Sequence[str], out: str | Path, options: ReplayOptions = ReplayOptions(), *,
                workers: int | None = None, scheduler: str | None = None, processes: bool = True,
                overwrite: bool = False, show_progress: bool | None = None,
                progress: Callable[[int, dict], None] | None = None, warn: Callable[[str], None] = lambda s: None
                ) -> ReplayManyResult:
    """Replay every input bag on Dask and write OUT (see the module docstring)."""
    from ..cli.replay import make_estimator
    from .cluster import ProgressLine, dask_client, run_tasks
    from .output import check_output, staged_output
    from .tables import write_table

    paths = expand_inputs(inputs)
    names = bag_names(paths)
    from ..bag.replay import protected_inputs
    sources = [q for p in paths if p.exists() for q in protected_inputs(p)] + list(paths) \
        + ([options.params] if options.params else [])
    check_output(out, overwrite=overwrite, inputs=sources)
    make_estimator(options.params, warn)   # a bad parameter file fails here, before anything runs
    t0 = time.perf_counter()
    with staged_output(out, overwrite=overwrite, inputs=sources) as stage:
        tasks = [{"bag": n, "input": str(p), "output": str(stage / n), "options": options}
                 for n, p in zip(names, paths)]
        bar = ProgressLine("replay-many", len(tasks), "bags", show=show_progress)
        bad = 0

        def on_done(done: int, res: dict) -> None:
            nonlocal bad
            bad += res["row"]["status"] != "ok"
            bar.update(done, bad)
            if progress is not None:
                progress(done, res["row"])

        def lost(task, exc):
            return {"row": {"bag": task["bag"], "input": task["input"], "status": "failed", "messages": 0,
                            "samples": 0, "estimates": 0, "valid": 0, "wall_s": math.nan,
                            "problems": f"task lost: {type(exc).__name__}: {exc}"},
                    "estimates": {c: [] for c, _ in ESTIMATE_COLUMNS}}

        with dask_client(workers, scheduler, processes=processes) as client:
            results = run_tasks(client, replay_one, tasks, keys=[f"roller-twin-replay-{i}" for i in range(len(tasks))],
                                on_error=lost, progress=on_done)
        bar.close()
        rows = [r["row"] for r in results]
        est = {c: [v for r in results for v in r["estimates"][c]] for c, _ in ESTIMATE_COLUMNS}
        n = len(est["bag"])
        write_table([{c: est[c][i] for c, _ in ESTIMATE_COLUMNS} for i in range(n)], ESTIMATE_COLUMNS,
                    stage / "estimates.parquet")
        write_table(rows, BAG_COLUMNS, stage / "bags.parquet")
    return ReplayManyResult(rows, Path(out), time.perf_counter() - t0)
