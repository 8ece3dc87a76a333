"""The whole compaction job of a site scenario: every lane and pass closed loop, recorded, mapped,
and the passes needed until a target stiffness on 90 % of the lift — estimated and true.

1. The closed loop (simulator with the site, estimator, controller: :class:`~..nodes.twin.Twin`
   in simulated time) drives the scenario's pass plan and records every topic, /roller/fix
   included, to ``OUT/bag``.
2. The bag is mapped (:mod:`.map`, origin = the lift's start corner): ``OUT/`` gets the files of
   ``roller-twin map``.
3. *Truth next to it*: the same map with each estimate's ks replaced by the ks the drum really
   met over the estimate's samples (/twin/truth), so both go through the same cells and passes.
4. For pass k = 1, 2, ...: the share of the lift (cells whose centre lies on it) whose ks at its
   k-th pass (its last if it had fewer) is at or above the target, estimated and true, and the
   share of the model's cells whose state after k passes is (what pass k + 1 meets). Passes to
   target: the first pass at which the share reaches ``coverage`` (90 %). ``OUT/job.md`` holds the
   table and the run's facts.
"""
from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..topics import TOPICS
from .export import map_outputs, shares_at_target, staged_output, write_files
from .inputs import read_job
from .map import CellMap, MapConfig, build_map, grid_size

__all__ = ["JobResult", "run_site_job", "lift_shares", "passes_to_target"]

COVERAGE = 0.9


@dataclass
class JobResult:
    out: Path
    scenario: str
    strategy: str
    engine: str
    target_ks: float
    simulated_s: float
    run_wall_s: float
    total_wall_s: float
    estimated: list[float]          # share of the lift at/above target at pass k (k = 1..)
    truth: list[float]
    model: list[float]              # share of model cells at/above target after k passes
    passes_estimated: int | None    # first pass with share >= coverage (None: not reached)
    passes_truth: int | None
    passes_model: int | None
    cells: int                      # map cells on the lift (centre on it)
    estimates: int
    valid: int
    problems: list[str] = field(default_factory=list)
    cell_m: float = MapConfig.cell
    mapped: list[float] = field(default_factory=list)   # the estimated shares of every mapped cell
    mapped_cells: int = 0

    def table(self) -> str:
        lines = [f"| pass | share of the lift ≥ {self.target_ks / 1e6:.4g} MN/m: estimated | truth met by "
                 "the drum | model state after the pass |", "|---:|---:|---:|---:|"]
        for k in range(max(len(self.estimated), len(self.truth), len(self.model))):
            cols = [f"{100 * v[k]:.1f} %" if k < len(v) else "" for v in (self.estimated, self.truth, self.model)]
            lines.append(f"| {k + 1} | " + " | ".join(cols) + " |")
        return "\n".join(lines)

    def areas(self) -> str:
        """Which area the shares are over (here and in coverage.md)."""
        last = f"{100 * self.mapped[-1]:.1f} %" if self.mapped else "-"
        return (f"Shares of the lift: its {self.cells} map cells whose centre lies on the lift "
                f"({self.cells * self.cell_m ** 2:.1f} m²). coverage.md gives the shares of the whole "
                f"mapped area instead ({self.mapped_cells} cells, {self.mapped_cells * self.cell_m ** 2:.1f} m², "
                f"run-outs and lane changes included): {last} at or above the target after pass "
                f"{len(self.mapped)}.")

    def verdict(self) -> str:
        def n(v):
            return f"pass {v}" if v is not None else "not reached"
        return (f"target {self.target_ks / 1e6:.4g} MN/m on {100 * COVERAGE:.0f} % of the lift: estimated "
                f"{n(self.passes_estimated)}, truth {n(self.passes_truth)} (the model's state reaches it "
                f"after {self.passes_model if self.passes_model is not None else '-'} passes; pass k meets "
                "the state after pass k - 1)")


def lift_shares(m: CellMap, on_lift: np.ndarray, target: float) -> list[float]:
    """Share of the lift's cells at or above ``target`` after pass k (:func:`.export.shares_at_target`)."""
    return shares_at_target(m, target, on_lift)


def passes_to_target(shares: list[float], coverage: float = COVERAGE) -> int | None:
    return next((k + 1 for k, s in enumerate(shares) if s >= coverage), None)


def _truth_estimates(bag: Path, estimates):
    """Copies of ``estimates`` with ks = mean of the true ks over each estimate's samples."""
    from ..bag.reader import BagReader
    from ..bag.records import read_topics

    with BagReader(bag) as r:
        got = read_topics(r, [TOPICS["truth"]])
    if got.bad:
        raise ValueError(f"{bag}: {got.bad} /twin/truth message(s) could not be decoded")
    truth = got.records[TOPICS["truth"]]
    firsts, arrays = [t.first_index for t in truth], [t.ks for t in truth]
    if not firsts:
        raise ValueError(f"{bag}: no /twin/truth to compare with")
    order = np.argsort(firsts)
    ks = np.concatenate([arrays[i] for i in order])
    start = int(firsts[order[0]])
    cum = np.concatenate([[0.0], np.cumsum(ks)])
    out = []
    for e in estimates:
        a = int(e.first_sample_index) - start
        b = a + int(e.sample_count)
        if e.sample_count <= 0 or a < 0 or b > ks.size:
            continue
        out.append(replace(e, ks=float((cum[b] - cum[a]) / (b - a)), valid=True))
    return out


def _model_shares(site, target: float) -> list[float]:
    st = site.state
    cells = np.flatnonzero(site.on_lift())
    if cells.size == 0:
        return []
    top = int(st.passes[cells].max())
    out = []
    for k in range(1, top + 1):
        vals = [st.history[c][min(k, len(st.history[c])) - 1] if st.history.get(c) else st.ks0[c]
                for c in cells]
        out.append(float(np.mean(np.array(vals) >= target)))
    return out


def _loop_available() -> bool:
    import importlib.util
    return importlib.util.find_spec("roller_twin.closed_loop.loop") is not None


def _announce(site, total, name, strategy, engine, quiet):
    _progress(f"site: {name}, {len(site.plan.lanes)} lanes x {site.cfg.passes_per_lane} passes "
              f"({site.cfg.pattern}), {total:.0f} s simulated, strategy {strategy} ({engine})", quiet)


def _run_ros(sim, estimator, controller, bag, name, strategy, quiet, context, live=None):
    """The closed loop through the in-process ROS twin (simulated time), recorded to ``bag``
    (and served by ``live``, a :class:`roller_twin.live.LiveView`)."""
    import rclpy

    from ..live.view import attach_twin
    from ..nodes.simulator import recording
    from ..topics import record_topics
    from ..nodes.twin import Twin

    own = context is None
    if own:
        context = rclpy.Context()
        rclpy.init(context=context, args=[])
    try:
        twin = Twin(context=context, simulator=sim, estimator=estimator, controller=controller,
                    pace=None if live is None else live.pace)
        site = twin.simulator.sim.site
        total = site.duration
        _announce(site, total, name, strategy, "ROS twin", quiet)
        stop = threading.Event()
        t0 = time.perf_counter()

        def ticker():
            while not stop.wait(5.0):
                done = twin.simulator.sim.time
                _progress(f"site: {done:6.1f}/{total:.0f} s simulated ({100 * done / total:3.0f} %)", quiet)

        threading.Thread(target=ticker, daemon=True).start()
        try:
            with recording(twin.estimator, bag, record_topics()), attach_twin(live, twin, record_topics()):
                twin.run()
        finally:
            stop.set()
            run_wall = time.perf_counter() - t0
            twin.destroy()
    finally:
        if own and context.ok():
            rclpy.shutdown(context=context)
    return site, total, run_wall


def _run_loop(sim, estimator, controller, bag, name, strategy, quiet, context=None, live=None):
    """The closed loop in-process without ROS (:mod:`roller_twin.loop`), recorded to ``bag``
    with the same topics as the twin records, /roller/fix published once per chunk (and served
    by ``live``)."""
    from ..live.view import attach_loop
    from ..closed_loop.config import LoopConfig
    from ..closed_loop.loop import ClosedLoop
    from ..closed_loop.sinks import BagSink
    from ..model.site import plan_duration
    from ..topics import record_topics

    sim = dict(sim)
    if not sim.get("duration"):
        sim["duration"] = plan_duration(sim)
    cfg = LoopConfig.from_sections(sim, estimator, controller)
    fix_topic = TOPICS["fix"]

    def fixes(loop, now_ns):
        return [(fix_topic, f) for f in loop.simulator.site.fixes_until(loop.simulator.time, loop.t0_ns)]

    t0 = time.perf_counter()
    with BagSink(bag, topics=record_topics(node_names=False)) as sink:
        loop = ClosedLoop(cfg, sink, publishers=[fixes])
        site = loop.simulator.site
        total = site.duration
        _announce(site, total, name, strategy, "loop", quiet)
        with attach_loop(live, loop):
            loop.run(progress=lambda done, dur: _progress(
                f"site: {done:6.1f}/{dur:.0f} s simulated ({100 * done / dur:3.0f} %)", quiet), progress_period=5.0)
    return site, total, time.perf_counter() - t0


def _progress(text: str, quiet: bool) -> None:
    if not quiet:
        print(text, file=sys.stderr, flush=True)


def map_config_of(sim: dict, cell: float, target: float | None, max_cells: float) -> MapConfig:
    """The job's map options, checked before the closed loop runs (ValueError, one line): the
    cell against the drum width, the target, and the size of the map of the pass plan
    (:func:`.map.grid_size`, estimates at one per vibration cycle at most)."""
    from ..model.machine import MachineParams
    from ..model.site import SITE_PREFIX, Lift, SiteConfig, build_plan

    site = SiteConfig.from_params({k: v for k, v in sim.items() if k.startswith(SITE_PREFIX)})
    machine = MachineParams.from_params({k: v for k, v in sim.items() if k.startswith("machine.")},
                                        prefix="machine.")
    target = float(target) if target is not None else site.target_ks
    cfg = MapConfig(cell=cell, drum_width=machine.drum_length, target_ks=target,
                    origin=(site.latitude, site.longitude), max_cells=max_cells)
    plan = build_plan(site, machine.drum_length, abs(float(sim.get("travel_speed", 0.0))))
    east, north = Lift(site).to_enu(plan.x, plan.y)
    cycles = plan.duration * float(sim.get("actuator.frequency", 30.0) or 30.0)
    grid_size(east, north, int(min(cycles, 1e12)), cfg).check(cfg)
    return cfg


def run_site_job(scenario: str, out: str | Path, *, strategy: str | None = None,
                 target_ks: float | None = None, params_file: str | Path | None = None,
                 frequency: float | None = None, eccentric_moment: float | None = None,
                 cell: float = MapConfig.cell, overwrite: bool = False, quiet: bool = False,
                 engine: str = "auto", context=None, max_cells: float = MapConfig.max_cells,
                 inputs: tuple = (), live=None) -> JobResult:
    """Run, record, map and compare (module docstring). ``engine``: "loop" (in-process, no ROS:
    :mod:`roller_twin.loop`), "ros" (the in-process ROS twin) or "auto" (the loop where this
    build has it). ``context``: an initialised rclpy Context for "ros" (default: a new one on
    ROS_DOMAIN_ID). ``inputs``: more files the output must not overwrite (besides the scenario
    and parameter files). ``live``: a :class:`roller_twin.live.LiveView` serving the run."""
    from ..cli.demo import _config_dir
    from ..closed_loop.config import node_sections as _node_sections
    from ..closed_loop.scenario import load_scenario

    t_start = time.perf_counter()
    sections = _node_sections(Path(params_file) if params_file else _config_dir() / "demo.yaml")
    sim_file = {k: v for k, v in sections["simulator"].items() if k not in ("scenario", "duration")}
    sim = dict(load_scenario(scenario))
    if not sim.get("site.enabled", False):
        raise ValueError(f"scenario {scenario}: has no site (site.enabled: true)")
    sim.update(sim_file)
    sim["clock"] = "sim_time"
    controller = dict(sections["controller"])
    if strategy:
        controller["strategy"] = strategy
    for key, option in (("frequency", frequency), ("eccentric_moment", eccentric_moment)):
        value = option if option is not None else sim.get(f"actuator.{key}", controller.get(f"nominal.{key}"))
        if value is not None:
            controller[f"nominal.{key}"] = sim[f"actuator.{key}"] = float(value)
    strategy = controller.get("strategy", "fixed")
    name = Path(scenario).stem
    if engine == "auto":
        engine = "loop" if _loop_available() else "ros"
    if engine not in ("loop", "ros"):
        raise ValueError(f"engine {engine!r}: must be auto, loop or ros")
    if engine == "loop" and not _loop_available():
        raise ValueError("engine loop: roller_twin.loop is not available in this build (use --engine ros)")
    cfg = map_config_of(sim, cell, target_ks, max_cells)
    sources = [*inputs, *(p for p in (scenario, params_file) if p and Path(p).exists())]
    with staged_output(out, overwrite=overwrite, inputs=sources) as tmp:
        bag = tmp / "bag"
        runner = _run_loop if engine == "loop" else _run_ros
        site, total, run_wall = runner(sim, sections["estimator"], controller, bag, name, strategy,
                                       quiet, context, live)
        site.finish()
        _progress(f"site: run done in {run_wall:.1f} s ({total / run_wall:.1f}x real time); mapping", quiet)
        target = cfg.target_ks
        job = read_job([bag])
        est_map = build_map(job.fixes, job.estimates, cfg)
        truth_map = build_map(job.fixes, _truth_estimates(bag, job.estimates), cfg)
        x, y = site.lift.from_enu(est_map.east, est_map.north)
        on = site.lift.contains(x, y)
        xt, yt = site.lift.from_enu(truth_map.east, truth_map.north)
        on_t = site.lift.contains(xt, yt)
        result = JobResult(
            out=Path(out), scenario=name, strategy=strategy, engine=engine, target_ks=target,
            simulated_s=total,
            run_wall_s=run_wall, total_wall_s=0.0,
            estimated=lift_shares(est_map, on, target), truth=lift_shares(truth_map, on_t, target),
            model=_model_shares(site, target), passes_estimated=None, passes_truth=None,
            passes_model=None, cells=int(on.sum()), estimates=int(est_map.points.t.size),
            valid=int(est_map.points.valid.sum()), problems=job.problems + est_map.problems,
            cell_m=cfg.cell, mapped=shares_at_target(est_map, target), mapped_cells=est_map.n_cells)
        result.passes_estimated = passes_to_target(result.estimated)
        result.passes_truth = passes_to_target(result.truth)
        result.passes_model = passes_to_target(result.model)
        c = site.cfg
        corners = np.array(site.lift.to_enu([0, c.length, c.length, 0], [0, 0, c.width, c.width])).T
        files = map_outputs(est_map, target, inputs=[f"{name} (closed loop, strategy {strategy})"],
                            title=f"IC coverage: {name}, strategy {strategy}", outline=corners)
        result.total_wall_s = time.perf_counter() - t_start
        files["job.md"] = _job_md(result, site)
        write_files(tmp, files)
    return result


def _job_md(r: JobResult, site) -> str:
    c = site.cfg
    return "\n".join([
        f"# Compaction job: {r.scenario}", "",
        f"Lift {c.length:g} m x {c.width:g} m at lat {c.latitude:.6f}, lon {c.longitude:.6f}, azimuth "
        f"{c.azimuth:g} deg; {len(site.plan.lanes)} lanes ({c.overlap:g} m overlap), {c.passes_per_lane} "
        f"passes per lane ({c.pattern}); controller strategy `{r.strategy}`.",
        f"Closed loop ({'in-process loop' if r.engine == 'loop' else 'in-process ROS twin'}, simulated "
        f"time): {r.simulated_s:.0f} s simulated in {r.run_wall_s:.1f} s wall "
        f"({r.simulated_s / max(r.run_wall_s, 1e-9):.1f}x real time); whole job {r.total_wall_s:.1f} s.",
        f"Map: {r.cells} cells of the lift, {r.estimates} estimates ({r.valid} valid).", "",
        r.table(), "", r.areas(), "", r.verdict(), "",
        "Estimated: the map's ks (median of the pass's valid estimates per cell); truth: the same map of "
        "the ks the drum met (/twin/truth over each estimate's samples, i.e. averaged over the drum "
        "width like the estimate); model: share of the model's own cells "
        f"({c.cell:g} m) whose state after the pass is at or above the target (what the next pass "
        "meets, cell by cell: the drum averages across its width, the map cannot resolve this).", ""]
        + ([f"Input problems: {'; '.join(r.problems)}", ""] if r.problems else []))
