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
directory name (or the .mcap file's stem); a name that repeats (or is one of the tables' names)
gets ``-2``, ``-3`` ....

Work split: each task writes everything of its bag itself: ``OUT/<bag name>/`` (replay) and
its part of the estimates table (a Parquet file in a scratch directory of the staged output,
written atomically, so a rerun after a lost worker replaces it whole), and returns only its
``bags.parquet`` row. The client merges the parts in bag order with pyarrow (one part in
memory at a time) and removes the scratch directory: no estimate goes through the scheduler or
is converted value by value in the client, and the tables are the same for any number of
workers.
"""
from __future__ import annotations

import glob
import math
import operator
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from ..streams import StiffnessEstimate

__all__ = ["expand_inputs", "bag_names", "replay_one", "replay_many", "estimate_columns", "BAG_COLUMNS",
           "ESTIMATE_COLUMNS", "PARTS_DIR", "ReplayManyResult", "ReplayOptions"]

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
    time_range: object = None   # roller_twin.bag.timerange.TimeRange (--start/--end, per bag) or None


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


#: the scratch directory of the estimate parts inside the staged output (removed before it is
#: renamed into place); like the tables' names, never a bag's output name
PARTS_DIR = ".estimate-parts"
_RESERVED = ("estimates.parquet", "bags.parquet", PARTS_DIR)


def bag_names(paths: Sequence[Path]) -> list[str]:
    """Output names: the bag directory's name or the .mcap's stem, made unique (and never the
    name of a table or of the scratch directory)."""
    names, used = [], dict.fromkeys(_RESERVED, 1)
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

    def process(self, block):
        out = self.estimator.process(block)
        self.estimates.extend(out)
        return out

    def flush(self):
        out = self.estimator.flush()
        self.estimates.extend(out)
        return out

    @property
    def stats(self) -> dict:
        return getattr(self.estimator, "stats", {})


_FIELDS = StiffnessEstimate.field_names()
_VALUES = operator.attrgetter("stamp_ns", *_FIELDS, "frame_id")


def estimate_columns(bag: str, estimates: Sequence[StiffnessEstimate]) -> dict[str, list]:
    """The estimates.parquet columns of one bag's estimates (ESTIMATE_COLUMNS order)."""
    names = ["stamp_ns", *_FIELDS, "frame_id"]
    values = list(zip(*map(_VALUES, estimates))) if estimates else [()] * len(names)
    return {"bag": [bag] * len(estimates), **{n: list(v) for n, v in zip(names, values)}}


def _write_part(part: str, bag: str, estimates: Sequence[StiffnessEstimate]) -> None:
    """This bag's rows of estimates.parquet, written whole or not at all (a rerun replaces it)."""
    from ..output import atomic_output
    from .tables import write_parquet

    with atomic_output(Path(part), overwrite=True, label="estimates part") as tmp:
        write_parquet(estimate_columns(bag, estimates), ESTIMATE_COLUMNS, tmp)


def replay_one(task: dict) -> dict:
    """One bag (a Dask task): ``replay`` of ``task['path']`` (else ``task['input']``, which the
    row shows) into ``task['output']``, its estimates into the Parquet part ``task['part']``.
    Returns the bags.parquet row (small: all that goes back to the client); never raises for a
    bad bag (its row says why)."""
    from ..bag.replay import replay
    from ..cli.replay import make_estimator

    opts: ReplayOptions = task["options"]
    t0 = time.perf_counter()
    row = {"bag": task["bag"], "input": task["input"], "status": "failed", "messages": 0, "samples": 0,
           "estimates": 0, "valid": 0, "problems": "", "wall_s": math.nan}
    try:
        capture = _Capture(make_estimator(opts.params))
        result = replay(task.get("path", task["input"]), task["output"], estimator=capture, topic=opts.topic,
                        output_topic=opts.output_topic, copy_input=opts.copy_input, adapter=opts.adapter,
                        merge=opts.merge, overwrite=True,   # overwrite: only a lost attempt's partial bag
                        time_range=opts.time_range, made_by="roller-twin replay-many")
    except (ValueError, OSError) as exc:   # replay refused the input: one line, as `replay` prints it
        row["problems"] = " ".join(str(exc).split()) or type(exc).__name__
        row["wall_s"] = time.perf_counter() - t0
        return row
    if capture.estimates:
        _write_part(task["part"], task["bag"], capture.estimates)
    row.update(status="damaged" if result.problems else "ok", messages=result.messages, samples=result.samples,
               estimates=result.estimates, valid=result.valid, problems="; ".join(result.problems),
               wall_s=time.perf_counter() - t0)
    return row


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
    from ..bag.replay import protected_inputs
    from ..cli.replay import check_estimator_params
    from .cluster import ProgressLine, dask_client, run_tasks
    from .output import check_output, staged_output
    from .tables import merge_parquet, write_table

    paths = expand_inputs(inputs)
    names = bag_names(paths)
    sources = [q for p in paths if p.exists() for q in protected_inputs(p)] + list(paths) \
        + ([options.params] if options.params else [])
    check_output(out, overwrite=overwrite, inputs=sources)
    check_estimator_params(options.params, warn)   # a bad parameter file fails here, before anything runs
    t0 = time.perf_counter()
    with staged_output(out, overwrite=overwrite, inputs=sources) as stage:
        parts = stage / PARTS_DIR
        parts.mkdir()
        # absolute paths in the tasks: a worker on another host has its own working directory
        where = stage.absolute()
        tasks = [{"bag": n, "input": str(p), "path": str(p.absolute()), "output": str(where / n),
                  "part": str(where / PARTS_DIR / f"{i}.parquet"), "options": options}
                 for i, (n, p) in enumerate(zip(names, paths))]
        bar = ProgressLine("replay-many", len(tasks), "bags", show=show_progress, forward=progress)

        def lost(task, exc):
            return {"bag": task["bag"], "input": task["input"], "status": "failed", "messages": 0,
                    "samples": 0, "estimates": 0, "valid": 0, "wall_s": math.nan,
                    "problems": f"task lost: {type(exc).__name__}: {exc}"}

        with dask_client(workers, scheduler, processes=processes) as client:
            rows = run_tasks(client, replay_one, tasks, keys=[f"roller-twin-replay-{i}" for i in range(len(tasks))],
                             on_error=lost, progress=bar.row_done)
        bar.close()
        # the parts of the bags whose task returned (not of a bag lost for good: its row says so)
        merge_parquet([None if r["status"] == "failed" else t["part"] for t, r in zip(tasks, rows)], ESTIMATE_COLUMNS,
                      stage / "estimates.parquet")
        shutil.rmtree(parts)
        write_table(rows, BAG_COLUMNS, stage / "bags.parquet")
    return ReplayManyResult(rows, Path(out), time.perf_counter() - t0)
