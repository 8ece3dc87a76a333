"""``roller-twin study SPEC.yaml -o OUT``: closed-loop runs over a parameter grid (and Monte
Carlo samples), each run one Dask task running the in-process loop (:func:`roller_twin.closed_loop.run.run_closed_loop`, no rclpy import).

SPEC (contract)::

    scenario: dd138_sand_bed            # name in config/scenarios or a file
    params: config/demo.yaml            # optional base parameter file (node sections)
    duration: 20.0                      # optional, s per run (overrides the scenario)
    grid:                               # every combination; keys are <node>.<parameter>
      controller.strategy: [fixed, resonance_tracking]
      simulator.soil.profile.random.seed: [1, 2]
    samples:                            # optional Monte Carlo on top of each grid point
      n: 4
      seed: 0
      uniform:
        simulator.soil.profile.random.cov: [0.1, 0.3]

Runs are numbered grid point by grid point (the grid's keys vary in the order given, the last
fastest), ``samples.n`` runs per point; the uniform draws come from one generator seeded with
``samples.seed`` in run order, so a spec always gives the same runs. Each run is assembled as
``roller-twin demo`` assembles its pass (:func:`roller_twin.closed_loop.config.twin_sections`: scenario, the
parameter file, then the run's values; the controller's nominal excitation is where the
simulator starts). The spec is checked before anything runs: unknown keys, bad values (the
parameter files' messages), an empty grid. A run that fails (a combination the parameter
cross-checks reject, a numerical failure) is a row with ``status`` failed and its ``reason``.

Work split: the client only checks the spec and the base set-up and ships each run as a small
task (its values and overrides); the worker assembles and validates the run's parameters, runs
the loop, computes the metrics (and writes its bag with ``--keep-bags``) and returns one row.
The client's share is the tables and the summary, so it stays small however many runs.
"""
from __future__ import annotations

import itertools
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from ..params import ParamError, validate, yaml_load

__all__ = ["StudySpec", "load_spec", "check_setup", "check_size", "spec_inputs", "study_tasks", "run_sections",
           "run_one", "run_study", "METRIC_COLUMNS", "StudyResult", "SpecError", "STUDY_FILES", "MAX_RUNS"]

SPEC_KEYS = ("scenario", "params", "duration", "grid", "samples")
SAMPLE_KEYS = ("n", "seed", "uniform")

#: runs.parquet / runs.csv after ``run`` and the varied parameters (CONTRACT)
METRIC_COLUMNS = [("status", "str"), ("reason", "str"), ("ks_mape_pct", "float"), ("ks_worst_pct", "float"),
                  ("ks_bias_pct", "float"), ("valid_fraction", "float"), ("contact_loss_cycles_pct", "float"),
                  ("frequency_min_hz", "float"), ("frequency_max_hz", "float"),
                  ("eccentric_moment_min", "float"), ("eccentric_moment_max", "float"),
                  ("lost_samples", "int"), ("sim_s", "float"), ("wall_s", "float")]

_KIND = {float: "float", int: "int", bool: "bool", str: "str"}

#: what a study writes at the top of OUT (besides ``runs/`` with ``--keep-bags``)
STUDY_FILES = ("runs.parquet", "runs.csv", "summary.md", "summary.png")

#: the default limit on the runs of one study (``--max-runs``), and what a run costs, to say what
#: a study over it would take: the client's memory per run (its task, its row, and Dask's futures
#: and the embedded scheduler's task state: ~14 KB measured with 20000 runs), CPU seconds per
#: simulated second (the loop runs ~100x real time per core, README "Batch"), and bag bytes per
#: simulated second with ``--keep-bags`` (measured on the sand-bed pass)
MAX_RUNS = 10_000
_RUN_BYTES = 15_000
_REALTIME_PER_CORE = 100.0
_BAG_BYTES_PER_S = 145_000   # 2.9 MB for a 20 s run


class SpecError(ParamError):
    """A bad study spec: every problem, on one line."""

    def __init__(self, problems, source: str = ""):
        super().__init__(problems, source)
        self.args = (f"invalid study spec{f' {source}' if source else ''}: " + "; ".join(self.problems),)


def _yaml_problem(exc: Exception) -> str:
    """A YAML parser error on one line: where, and what."""
    mark, problem = getattr(exc, "problem_mark", None), getattr(exc, "problem", None)
    if mark is None or not problem:
        return "not valid YAML: " + " ".join(str(exc).split())
    context = getattr(exc, "context", None)
    return (f"not valid YAML at line {mark.line + 1}, column {mark.column + 1}: {problem}"
            + (f" ({context})" if context else ""))


@dataclass
class StudySpec:
    """A validated study spec (values coerced to their parameters' types)."""

    path: Path
    scenario: str | None = None
    params: Path | None = None
    duration: float | None = None
    grid: dict[str, list] = field(default_factory=dict)
    n: int = 1
    seed: int = 0
    uniform: dict[str, tuple[float, float]] = field(default_factory=dict)
    kinds: dict[str, str] = field(default_factory=dict)

    @property
    def varied(self) -> list[str]:
        return list(self.grid) + list(self.uniform)

    @property
    def columns(self) -> list[tuple[str, str]]:
        return [("run", "int")] + [(k, self.kinds[k]) for k in self.varied] + METRIC_COLUMNS

    @property
    def points(self) -> int:
        """Grid points (the product of the grid's list lengths), counted without making them."""
        return math.prod(len(v) for v in self.grid.values())

    @property
    def count(self) -> int:
        """Runs: grid points x samples."""
        return self.points * self.n

    def runs(self) -> list[dict[str, Any]]:
        """The values of every run, in run order."""
        import numpy as np
        rng = np.random.default_rng(self.seed)
        out = []
        for point in itertools.product(*self.grid.values()):
            for _ in range(self.n):
                values = dict(zip(self.grid, point))
                for key, (lo, hi) in self.uniform.items():
                    values[key] = float(rng.uniform(lo, hi))
                out.append(values)
        return out


def _resolve(raw: str, spec_dir: Path) -> Path:
    """A path in the spec: as given (relative to the working directory), else beside the spec."""
    p = Path(raw)
    if p.is_absolute() or p.exists():
        return p
    beside = spec_dir / p
    return beside if beside.exists() else p


def _param(key: Any, problems: list[str]):
    """(node, parameter spec) of a dotted ``<node>.<parameter>`` key, or None (problem noted)."""
    from ..closed_loop.node_params import NODE_PARAMS
    if not isinstance(key, str) or "." not in key:
        problems.append(f"{key!r}: keys are <node>.<parameter> (nodes: {', '.join(NODE_PARAMS)})")
        return None
    node, name = key.split(".", 1)
    if node not in NODE_PARAMS:
        problems.append(f"unknown parameter {key!r}: no node {node!r} (nodes: {', '.join(NODE_PARAMS)})")
        return None
    specs = {p.name: p for p in NODE_PARAMS[node]}
    if name not in specs:
        close = [n for n in specs if n.split(".")[-1] == name.split(".")[-1]]
        hint = f" (did you mean {node}.{close[0]}?)" if close else ""
        problems.append(f"unknown parameter {key!r}{hint}")
        return None
    return node, specs[name]


def _check(key: str, spec, value, problems: list[str]):
    """The value coerced by its parameter spec, or None with the spec's message noted."""
    try:
        return validate((spec,), {spec.name: value})[spec.name]
    except ParamError as exc:
        node = key.split(".", 1)[0]
        problems += [f"{node}.{p}" for p in exc.problems]
        return None


def load_spec(path: str | Path) -> StudySpec:
    """Read and check a study spec; ParamError lists every problem."""
    path = Path(path)
    try:
        tree = yaml_load(path.read_text())
    except OSError as exc:
        raise SpecError([f"cannot read the study spec: {exc.strerror}"], str(path)) from None
    except Exception as exc:   # yaml errors
        raise SpecError([_yaml_problem(exc)], str(path)) from None
    if not isinstance(tree, dict):
        raise SpecError(["the spec must be a mapping (scenario, params, duration, grid, samples)"], str(path))
    problems: list[str] = [f"unknown key {k!r} (keys: {', '.join(SPEC_KEYS)})" for k in tree if k not in SPEC_KEYS]
    spec = StudySpec(path=path)
    if tree.get("scenario") is not None:
        if not isinstance(tree["scenario"], str) or not tree["scenario"]:
            problems.append(f"scenario = {tree['scenario']!r}: must be a scenario name or file")
        else:
            s = tree["scenario"]
            spec.scenario = str(_resolve(s, path.parent)) if Path(s).suffix else s
    if tree.get("params") is not None:
        if not isinstance(tree["params"], str):
            problems.append(f"params = {tree['params']!r}: must be a parameter file")
        else:
            spec.params = _resolve(tree["params"], path.parent)
    if tree.get("duration") is not None:
        d = tree["duration"]
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not math.isfinite(d) or d <= 0:
            problems.append(f"duration = {d!r}: must be a number of seconds > 0")
        else:
            spec.duration = float(d)
    grid = tree.get("grid")
    if not isinstance(grid, dict) or not grid:
        problems.append("grid is empty: give at least one <node>.<parameter>: [values, ...]")
        grid = {}
    for key, values in grid.items():
        found = _param(key, problems)
        if found is None:
            continue
        if not isinstance(values, list) or not values:
            problems.append(f"grid {key}: must be a non-empty list of values (got {values!r})")
            continue
        coerced = [_check(key, found[1], v, problems) for v in values]
        if key == "simulator.scenario":
            coerced = [_scenario(c, path.parent, problems) if c is not None else None for c in coerced]
        if all(c is not None for c in coerced):
            spec.grid[key] = coerced
            spec.kinds[key] = _KIND.get(found[1].type, "str")
    samples = tree.get("samples")
    if samples is not None:
        _samples(spec, samples, problems)
    if problems:
        raise SpecError(problems, str(path))
    return spec


def _scenario(name: str, spec_dir: Path, problems: list[str]) -> str | None:
    """A scenario of the grid: a name or file that loads (else its problems are noted)."""
    from ..closed_loop.scenario import load_scenario
    value = str(_resolve(name, spec_dir)) if Path(name).suffix else name
    try:
        load_scenario(value)
    except (ParamError, OSError) as exc:
        problems.append(f"simulator.scenario = {name!r}: {' '.join(str(exc).split())}")
        return None
    return value


def _samples(spec: StudySpec, samples, problems: list[str]) -> None:
    if not isinstance(samples, dict):
        problems.append("samples: must be a mapping (n, seed, uniform)")
        return
    problems += [f"samples: unknown key {k!r} (keys: {', '.join(SAMPLE_KEYS)})" for k in samples if k not in SAMPLE_KEYS]
    n, seed = samples.get("n", 1), samples.get("seed", 0)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        problems.append(f"samples.n = {n!r}: must be a whole number >= 1")
    else:
        spec.n = n
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        problems.append(f"samples.seed = {seed!r}: must be a whole number >= 0")
    else:
        spec.seed = seed
    uniform = samples.get("uniform")
    if not isinstance(uniform, dict) or not uniform:
        problems.append("samples.uniform: give at least one <node>.<parameter>: [low, high]")
        return
    for key, bounds in uniform.items():
        found = _param(key, problems)
        if found is None:
            continue
        if key in spec.grid:
            problems.append(f"samples.uniform {key}: also in the grid (vary it in one place)")
            continue
        if found[1].type is not float:
            problems.append(f"samples.uniform {key}: not a real-valued parameter (vary it in the grid)")
            continue
        if not isinstance(bounds, list) or len(bounds) != 2:
            problems.append(f"samples.uniform {key}: must be [low, high] (got {bounds!r})")
            continue
        lo, hi = (_check(key, found[1], b, problems) for b in bounds)
        if lo is None or hi is None:
            continue
        if lo > hi:
            problems.append(f"samples.uniform {key}: low {lo:g} > high {hi:g}")
            continue
        spec.uniform[key] = (lo, hi)
        spec.kinds[key] = "float"


def _overrides(spec: StudySpec, values: dict, scenario_path=lambda s: s) -> dict[str, dict]:
    over: dict[str, dict] = {"simulator": {}, "estimator": {}, "controller": {}}
    if spec.duration is not None:
        over["simulator"]["duration"] = spec.duration
    for key, v in values.items():
        node, name = key.split(".", 1)
        over[node][name] = scenario_path(v) if key == "simulator.scenario" else v
    return over


def _column_value(kind: str, v):
    return json.dumps(v) if isinstance(v, (list, tuple)) else v


def check_setup(spec: StudySpec):
    """The base set-up of every run (the parameter file, the scenario, the duration) as the
    runs will assemble it: its problems raise SpecError (or OSError) before anything runs.
    Returns its LoopConfig."""
    from ..closed_loop.config import LoopConfig, twin_sections

    try:
        return LoopConfig.from_sections(**twin_sections(spec.params, spec.scenario, overrides=_overrides(spec, {})))
    except ParamError as exc:
        raise SpecError(exc.problems, str(spec.path)) from None


def _bytes(n: float) -> str:
    """``15 TB``: a byte count with three digits and its unit."""
    for unit in ("B", "KB", "MB", "GB", "TB", "PB", "EB"):
        if n < 1000:
            break
        n /= 1000
    return f"{n:,.3g} {unit}"


def check_size(spec: StudySpec, duration: float, max_runs: int = MAX_RUNS, keep_bags: bool = False) -> None:
    """Refuse (ValueError, one line) a study of more than ``max_runs`` runs before anything is
    made for its runs, saying how many and what they would take (memory in this process, CPU
    time at the loop's speed, and the bags' disk space with ``keep_bags``); ``duration``: s per
    run (the base set-up's; the largest of a ``simulator.duration`` grid)."""
    runs = spec.count
    if runs <= max_runs:
        return
    duration = max([duration] + [float(d) for d in spec.grid.get("simulator.duration", [])])
    cost = ""
    if duration > 0:   # (a site's pass plan has no duration given beforehand)
        sim_s = runs * duration
        hours = sim_s / _REALTIME_PER_CORE / 3600
        cost = f", {hours:,.0f} CPU-hours" if hours >= 10 else f", {hours:.2g} CPU-hours"
        cost += f" ({duration:g} s each at ~{_REALTIME_PER_CORE:g}x real time per core)"
        if keep_bags:
            cost += f", {_bytes(sim_s * _BAG_BYTES_PER_S)} of bags"
    points = f"{spec.points:,} grid point{'s' if spec.points > 1 else ''}"
    raise ValueError(f"{spec.path}: {runs:,} runs ({points} x {spec.n:,} samples) are more than --max-runs "
                     f"{max_runs:,}: they would take about {_bytes(runs * _RUN_BYTES)} of memory here{cost}; "
                     f"give --max-runs {runs} to run them")


def spec_inputs(spec: StudySpec) -> list[Path]:
    """Every file the spec names, which an output may not be, contain or lie in: the spec, its
    parameter file (default ``config/demo.yaml``) and every scenario file (``scenario:``, the
    grid's ``simulator.scenario`` values, the parameter file's ``simulator.scenario``; the
    scenario is the only file-valued parameter). Scenario *names* are files of the package."""
    from ..closed_loop.scenario import config_dir
    from ..params import node_section

    params = spec.params or config_dir() / "demo.yaml"
    named = [spec.scenario, *spec.grid.get("simulator.scenario", [])]
    try:
        named.append(node_section(params, "simulator").get("scenario"))
    except (ParamError, OSError):   # check_setup names the problem
        pass
    return [spec.path, Path(params)] + [Path(str(s)) for s in named if s and Path(str(s)).suffix]


def study_tasks(spec: StudySpec, bag_dir: Path | None = None) -> list[dict]:
    """Every run as a small self-contained task: ``{"run", "values", "setup", "bag"}``, with
    ``setup`` = (parameter file, scenario, per-node overrides) that the worker assembles (files
    read there, in parallel, by absolute path: workers see the same file system, as for the
    output). Nothing is read here: check the base set-up first with :func:`check_setup`."""
    params = str(spec.params.absolute()) if spec.params is not None else None
    return [{"run": i, "values": {k: _column_value(spec.kinds[k], v) for k, v in values.items()},
             "setup": (params, _absolute(spec.scenario), _overrides(spec, values, _absolute)),
             "bag": str(bag_dir.absolute() / str(i)) if bag_dir is not None else None}
            for i, values in enumerate(spec.runs())]


def _absolute(scenario: str | None) -> str | None:
    """A scenario file as an absolute path (a worker on another host has its own working
    directory); a scenario name as it is."""
    return str(Path(scenario).absolute()) if scenario and Path(scenario).suffix else scenario


def run_sections(task: dict) -> dict[str, dict]:
    """The raw per-node values of a task's run (:func:`roller_twin.closed_loop.config.twin_sections` of its
    set-up), as ``roller-twin demo`` assembles its pass."""
    from ..closed_loop.config import twin_sections

    params, scenario, overrides = task["setup"]
    return twin_sections(params, scenario, overrides=overrides)


def _failed(task: dict, reason: str, wall: float = math.nan) -> dict:
    row = {"run": task["run"], **task["values"], "status": "failed", "reason": reason, "wall_s": wall}
    row.setdefault("lost_samples", None)
    return row


def _metrics_row(task: dict, m, result, t0: float) -> dict:
    ks = m.methods[0]
    return {"run": task["run"], **task["values"], "status": "ok", "reason": ks.reason and f"no ks metrics: {ks.reason}",
            "ks_mape_pct": ks.mape_pct, "ks_worst_pct": ks.worst_pct, "ks_bias_pct": ks.bias_pct,
            "valid_fraction": m.valid_estimates / m.estimates if m.estimates else math.nan,
            "contact_loss_cycles_pct": 100.0 * m.contact_loss_share_cycles,
            "frequency_min_hz": m.frequency_range_hz[0], "frequency_max_hz": m.frequency_range_hz[1],
            "eccentric_moment_min": m.eccentric_moment_range[0], "eccentric_moment_max": m.eccentric_moment_range[1],
            "lost_samples": m.lost_samples, "sim_s": result.sim_s, "wall_s": time.perf_counter() - t0}


def run_one(task: dict):
    """One run (a Dask task): the closed loop, then its metrics against the truth. Never raises
    for a bad run: the row says ``failed`` and why (a run without valid estimates is ``ok``
    with NaN ks metrics and the reason). A bag that cannot be written (``--keep-bags``, disk
    full) is returned as an OutputError: the command stops (nothing written)."""
    from ..closed_loop.config import LoopConfig
    from ..closed_loop.run import run_closed_loop
    from ..closed_loop.sinks import Collector
    from ..report.metrics import run_metrics, truth_series
    from ..output import write_failure

    t0 = time.perf_counter()
    try:   # a run's own files (e.g. a scenario file of the grid): its problem is its row's reason
        sections = run_sections(task)
    except (ParamError, OSError, ValueError) as exc:
        return _failed(task, " ".join(str(exc).split()), time.perf_counter() - t0)
    try:
        config = LoopConfig.from_sections(**sections)
        rec = Collector()
        # the bag (--keep-bags) is discarded if the run fails; a rerun (worker lost) starts it afresh
        result = run_closed_loop(config, engine="loop", record=task.get("bag"), overwrite=True, on_message=[rec])
        m = run_metrics(rec.estimates, truth_series(rec.truth), rec.vibration, rec.commands)
    except Exception as exc:   # noqa: BLE001 - numerical failure, bad combination: the row says why
        unwritable = write_failure(exc, task["shown"], task["stage"], task["out"]) if task.get("bag") else None
        if unwritable is not None:
            return unwritable
        return _failed(task, f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:500], time.perf_counter() - t0)
    return _metrics_row(task, m, result, t0)


@dataclass
class StudyResult:
    rows: list[dict]
    out: Path
    wall_s: float

    @property
    def failed(self) -> int:
        return sum(1 for r in self.rows if r["status"] != "ok")

    @property
    def without_metrics(self) -> list[int]:
        """The runs that ran but have no ks metrics (their reason says why)."""
        return [r["run"] for r in self.rows if r["status"] == "ok" and r["reason"]]


def run_study(spec_path: str | Path, out: str | Path, *, workers: int | None = None, scheduler: str | None = None,
              processes: bool = True, keep_bags: bool = False, overwrite: bool = False,
              show_progress: bool | None = None, progress: Callable[[int, dict], None] | None = None,
              security=None, connect_timeout: float = 5.0, max_runs: int = MAX_RUNS,
              warn: Callable[[str], None] = lambda s: None) -> StudyResult:
    """Check the spec, its size and the output, run every run on Dask, write OUT (runs.parquet,
    runs.csv, summary.md, summary.png, runs/<run>/ with ``keep_bags``). ``progress(done, row)``
    after each run; the Dask options as :func:`roller_twin.batch.cluster.dask_client`."""
    from .cluster import ProgressLine, check_scheduler, dask_client, run_tasks
    from ..output import BATCH_FILES, check_output_dir, staged_output
    from .summary import write_summary
    from .tables import write_table

    check_scheduler(scheduler, security)
    spec = load_spec(spec_path)
    inputs = spec_inputs(spec)
    check_output_dir(out, overwrite=overwrite, replace_only=BATCH_FILES, inputs=inputs, names=STUDY_FILES, dirs=("runs",), command="study")
    config = check_setup(spec)   # every problem of the set-up before anything runs
    check_size(spec, config.simulator["duration"], max_runs, keep_bags)
    t0 = time.perf_counter()
    with staged_output(out, replace_only=BATCH_FILES, overwrite=overwrite, inputs=inputs) as stage:
        tasks = study_tasks(spec, stage / "runs" if keep_bags else None)
        if keep_bags:
            (stage / "runs").mkdir()
            for t in tasks:   # where its bag goes, to name it if it cannot be written
                t.update(shown=str(Path(out) / "runs" / str(t["run"])), stage=str(stage.absolute()), out=str(out))
        bar = ProgressLine("study", len(tasks), "runs", show=show_progress, forward=progress)
        with dask_client(workers, scheduler, processes=processes, timeout=connect_timeout, security=security,
                         warn=warn) as client:
            rows = run_tasks(client, run_one, tasks, keys=[f"roller-twin-run-{t['run']}" for t in tasks],
                             on_error=lambda task, exc: _failed(task, f"task lost: {type(exc).__name__}: {exc}"),
                             progress=bar.row_done)
        bar.close()
        rows.sort(key=lambda r: r["run"])
        write_table(rows, spec.columns, stage / "runs.parquet", stage / "runs.csv")
        write_summary(stage, spec, rows)
    return StudyResult(rows, Path(out), time.perf_counter() - t0)
