"""``roller-twin replay-many INPUT... -o OUT``: a fleet of bags through the estimator, one Dask
task per bag running ``replay``'s code (:func:`roller_twin.bag.replay.replay`, no rclpy import).

- ``OUT/<bag name>/``: what ``roller-twin replay BAG -o`` writes for that bag (the estimates as a
  rosbag2 MCAP bag; with ``copy_input`` the input topics too);
- ``OUT/estimates.parquet``: every estimate of every bag, a ``bag`` column first, then
  ``stamp_ns`` and the SoilStiffness fields (SI units, as the message);
- ``OUT/bags.parquet``: one row per bag (``bag``, ``input``, ``status`` ok / damaged / failed,
  ``messages``, ``samples``, ``estimates``, ``valid``, ``problems``, ``wall_s``).

A damaged bag (``replay`` processed what was readable and listed problems) or an unreadable one
(``replay`` refused it) is reported in its row; the other bags are processed (when no bag could
be replayed, the command fails and writes nothing). Every input is its own row and output
directory, named by :func:`bag_names`: the directory name (or the .mcap file's stem), with as
many parent directories as it takes to tell it from the other inputs (``d1/x d3/x``: ``d1_x``,
``d3_x``). A bag given twice (or as its directory and its .mcap file) is replayed once. An
output that cannot be written (disk full, read-only, quota) fails the whole command: nothing is
written, the error names the path.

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
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from ..streams import StiffnessEstimate
from ..topics import TOPICS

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

    topic: str = TOPICS["vibration"]
    output_topic: str = TOPICS["estimate"]
    params: str | None = None
    copy_input: bool = False
    merge: bool = True
    adapter: object = None   # roller_twin.bag.adapters.AdapterConfig or None
    time_range: object = None   # roller_twin.bag.timerange.TimeRange (--start/--end, per bag) or None


def _same_bag(p: Path, q: Path) -> bool:
    """p and q are one bag: the same path, or q a bag directory and p one of its .mcap files."""
    rp, rq = p.resolve(), q.resolve()
    return rp == rq or (rq.is_dir() and rp.suffix == ".mcap" and rp.parent == rq)


def _duplicate_note(dropped: Path, kept: Path) -> str:
    if str(dropped) == str(kept):
        return f"{kept} is given twice: replayed once"
    if dropped.resolve() != kept.resolve():
        return f"{dropped} is a file of the bag {kept}, given too: replayed once, as {kept}"
    return f"{dropped} and {kept} are the same bag: replayed once, as {kept}"


def expand_inputs(patterns: Sequence[str], notes: list[str] | None = None) -> list[Path]:
    """Bag directories / .mcap files, globs expanded (sorted); a glob matching nothing is an
    error (ValueError), a plain path that does not exist stays (its bag's row will say so).
    A bag given more than once (the same path twice, or a bag directory and its .mcap file)
    is replayed once, as given first (a directory before its file): ``notes`` gets one line
    for each input dropped."""
    out: list[Path] = []
    for pat in patterns:
        if any(c in pat for c in "*?["):   # a glob pattern
            hits = sorted(glob.glob(pat))
            if not hits:
                raise ValueError(f"no bag matches {pat}")
            out += [Path(h) for h in hits]
        else:
            out.append(Path(pat))
    unique: list[Path] = []
    for p in out:
        j = next((j for j, q in enumerate(unique) if _same_bag(p, q) or _same_bag(q, p)), None)
        if j is None:
            unique.append(p)
            continue
        if _same_bag(unique[j], p) and not _same_bag(p, unique[j]):   # p: the directory of a file given first
            unique[j], p = p, unique[j]
        if notes is not None:
            notes.append(_duplicate_note(p, unique[j]))
    if not unique:
        raise ValueError("no input bags")
    return unique


#: the scratch directory of the estimate parts inside the staged output (removed before it is
#: renamed into place); like the tables' names, never a bag's output name
PARTS_DIR = ".estimate-parts"
_RESERVED = ("estimates.parquet", "bags.parquet", PARTS_DIR)


def _name_parts(p: Path) -> list[str]:
    """The path's components for naming (absolute, normalised; a .mcap file by its stem)."""
    parts = [x for x in Path(os.path.abspath(p)).parts if x not in ("/", "")]
    if parts and p.suffix == ".mcap":
        parts[-1] = p.stem
    return parts or ["bag"]


def bag_names(paths: Sequence[Path]) -> list[str]:
    """Output names, unique and stable: the shortest ending of each path (its directory name,
    or the .mcap's stem, then as many parent directories as it takes, joined with ``_``) that no
    other input's path ends with, never the name of a table or of the scratch directory. The
    names depend on the set of inputs, not on their order: ``d1/x d2/x-2 d3/x`` give
    ``d1_x``, ``x-2``, ``d3_x``. (Two names that still coincide, as ``a/b_c`` and ``a_b/c``,
    get ``-2``, ``-3`` in input order.)"""
    parts = [_name_parts(p) for p in paths]
    names = []
    for i, mine in enumerate(parts):
        for k in range(1, len(mine) + 1):
            tail = mine[-k:]
            if "_".join(tail) not in _RESERVED and all(other[-k:] != tail for j, other in enumerate(parts) if j != i):
                break
        names.append("_".join(tail))
    seen: dict[str, int] = dict.fromkeys(_RESERVED, 1)
    for i, n in enumerate(names):
        seen[n] = seen.get(n, 0) + 1
        if seen[n] > 1:
            names[i] = f"{n}-{seen[n]}"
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
    bad bag (its row says why). An output that cannot be written (disk full, ...) is not the
    bag's problem: it is returned as an OutputError naming the path, and the command stops."""
    from ..bag.replay import replay
    from ..estimation.param_file import make_estimator
    from ..output import write_failure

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
        if capture.estimates:
            _write_part(task["part"], task["bag"], capture.estimates)
    except (ValueError, OSError) as exc:   # replay refused the input: one line, as `replay` prints it
        unwritable = write_failure(exc, task.get("shown", task["output"]), task.get("stage", ""), task.get("out", ""))
        if unwritable is not None:
            return unwritable
        row["problems"] = " ".join(str(exc).split()) or type(exc).__name__
        row["wall_s"] = time.perf_counter() - t0
        return row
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


def _tasks(names: Sequence[str], paths: Sequence[Path], stage: Path, out, options: ReplayOptions) -> list[dict]:
    """One task per bag; absolute paths (a worker on another host has its own working
    directory), and where its output goes in ``out`` (to name it if it cannot be written)."""
    where = stage.absolute()
    return [{"bag": n, "input": str(p), "path": str(p.absolute()), "output": str(where / n),
             "part": str(where / PARTS_DIR / f"{i}.parquet"), "options": options,
             "shown": str(Path(out) / n), "stage": str(where), "out": str(out)}
            for i, (n, p) in enumerate(zip(names, paths))]


def _lost(task: dict, exc: BaseException) -> dict:
    return {"bag": task["bag"], "input": task["input"], "status": "failed", "messages": 0, "samples": 0,
            "estimates": 0, "valid": 0, "wall_s": math.nan, "problems": f"task lost: {type(exc).__name__}: {exc}"}


def _check_some_read(rows: Sequence[dict]) -> None:
    """Every bag failed: the command failed (ValueError, one line; nothing is written)."""
    if any(r["status"] != "failed" for r in rows):
        return
    if len(rows) == 1:
        raise ValueError(f"{rows[0]['input']}: {rows[0]['problems']}")
    text = "; ".join(f"{r['input']}: {r['problems']}" for r in rows[:3])
    raise ValueError(f"none of the {len(rows)} bags could be replayed ({text}{'; ...' if len(rows) > 3 else ''})")


def replay_many(inputs: Sequence[str], out: str | Path, options: ReplayOptions = ReplayOptions(), *,
                workers: int | None = None, scheduler: str | None = None, processes: bool = True,
                overwrite: bool = False, show_progress: bool | None = None,
                progress: Callable[[int, dict], None] | None = None, warn: Callable[[str], None] = lambda s: None,
                security=None, connect_timeout: float = 5.0) -> ReplayManyResult:
    """Replay every input bag on Dask and write OUT (see the module docstring); ``warn`` gets
    one line for each input dropped as a duplicate, and the Dask options are those of
    :func:`roller_twin.batch.cluster.dask_client`. Every bag failed: ValueError, nothing written."""
    from ..bag.replay import protected_inputs
    from ..estimation.param_file import check_estimator_params
    from .cluster import ProgressLine, check_scheduler, dask_client, run_tasks
    from ..output import BATCH_FILES, check_output_dir, staged_output
    from .tables import merge_parquet, write_table

    check_scheduler(scheduler, security)
    notes: list[str] = []
    paths = expand_inputs(inputs, notes)
    for note in notes:
        warn(note)
    names = bag_names(paths)
    sources = [q for p in paths if p.exists() for q in protected_inputs(p)] + list(paths) \
        + ([options.params] if options.params else [])
    check_output_dir(out, overwrite=overwrite, replace_only=BATCH_FILES, inputs=sources, names=_RESERVED[:2], command="replay-many")
    check_estimator_params(options.params, warn)   # a bad parameter file fails here, before anything runs
    t0 = time.perf_counter()
    with staged_output(out, replace_only=BATCH_FILES, overwrite=overwrite, inputs=sources) as stage:
        (stage / PARTS_DIR).mkdir()
        tasks = _tasks(names, paths, stage, out, options)
        bar = ProgressLine("replay-many", len(tasks), "bags", show=show_progress, forward=progress)
        with dask_client(workers, scheduler, processes=processes, timeout=connect_timeout, security=security,
                         warn=warn) as client:
            rows = run_tasks(client, replay_one, tasks, keys=[f"roller-twin-replay-{i}" for i in range(len(tasks))],
                             on_error=_lost, progress=bar.row_done)
        bar.close()
        _check_some_read(rows)
        # the parts of the bags whose task returned (not of a bag lost for good: its row says so)
        merge_parquet([None if r["status"] == "failed" else t["part"] for t, r in zip(tasks, rows)], ESTIMATE_COLUMNS,
                      stage / "estimates.parquet")
        shutil.rmtree(stage / PARTS_DIR)
        write_table(rows, BAG_COLUMNS, stage / "bags.parquet")
    return ReplayManyResult(rows, Path(out), time.perf_counter() - t0)
