"""The whole compaction job of a site scenario: every lane and pass closed loop, recorded, mapped,
and the passes needed until a target stiffness on 90 % of the lift — estimated and true.

1. The closed loop (simulator with the site, estimator, controller in simulated time:
   :func:`roller_twin.closed_loop.run.run_closed_loop`, the in-process loop or the ROS twin)
   drives the scenario's pass plan and records every topic, /roller/fix included, to ``OUT/bag``.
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

import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..topics import TOPICS
from ..output import staged_output
from .export import OUTPUT_SUFFIXES, map_outputs, shares_at_target, write_files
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


def _announce(sim: dict, name: str, strategy: str, engine: str, quiet: bool) -> None:
    """The job's first line: lanes, passes, simulated time."""
    from ..model.site import plan_of

    cfg, _, plan = plan_of(sim)
    _progress(f"site: {name}, {len(plan.lanes)} lanes x {cfg.passes_per_lane} passes ({cfg.pattern}), "
              f"{plan.duration:.0f} s simulated, strategy {strategy} ({'loop' if engine == 'loop' else 'ROS twin'})",
              quiet)


def _progress(text: str, quiet: bool) -> None:
    if not quiet:
        print(text, file=sys.stderr, flush=True)


def map_config_of(sim: dict, cell: float, target: float | None, max_cells: float) -> MapConfig:
    """The job's map options, checked before the closed loop runs (ValueError, one line): the
    cell against the drum width, the target, and the size of the map of the pass plan
    (:func:`.map.grid_size`, estimates at one per vibration cycle at most)."""
    from ..model.site import Lift, plan_of

    site, machine, plan = plan_of(sim)
    target = float(target) if target is not None else site.target_ks
    cfg = MapConfig(cell=cell, drum_width=machine.drum_length, target_ks=target,
                    origin=(site.latitude, site.longitude), max_cells=max_cells)
    east, north = Lift(site).to_enu(plan.x, plan.y)
    cycles = plan.duration * float(sim.get("actuator.frequency", 30.0) or 30.0)
    grid_size(east, north, int(min(cycles, 1e12)), cfg).check(cfg)
    return cfg


def job_sections(scenario: str, params_file: str | Path | None = None, strategy: str | None = None,
                 frequency: float | None = None, eccentric_moment: float | None = None) -> dict[str, dict]:
    """The raw per-node values of a site job: the scenario (which must have a site), the
    parameter file's sections (default ``config/demo.yaml``; not its scenario or duration), the
    options; the controller's nominal excitation is where the simulator starts; the duration is
    the pass plan's; simulated time."""
    from ..closed_loop.config import node_sections
    from ..closed_loop.scenario import config_dir, load_scenario
    from ..model.site import plan_duration

    sections = node_sections(Path(params_file) if params_file else config_dir() / "demo.yaml")
    sim = dict(load_scenario(scenario))
    if not sim.get("site.enabled", False):
        raise ValueError(f"scenario {scenario}: has no site (site.enabled: true)")
    sim.update({k: v for k, v in sections["simulator"].items() if k not in ("scenario", "duration")})
    sim["clock"] = "sim_time"
    controller = dict(sections["controller"])
    if strategy:
        controller["strategy"] = strategy
    for key, option in (("frequency", frequency), ("eccentric_moment", eccentric_moment)):
        value = option if option is not None else sim.get(f"actuator.{key}", controller.get(f"nominal.{key}"))
        if value is not None:
            controller[f"nominal.{key}"] = sim[f"actuator.{key}"] = float(value)
    sim["duration"] = sim.get("duration") or plan_duration(sim)
    return {"simulator": sim, "estimator": sections["estimator"], "controller": controller}


def run_site_job(scenario: str, out: str | Path, *, strategy: str | None = None,
                 target_ks: float | None = None, params_file: str | Path | None = None,
                 frequency: float | None = None, eccentric_moment: float | None = None,
                 cell: float = MapConfig.cell, overwrite: bool = False, quiet: bool = False,
                 engine: str = "auto", context=None, max_cells: float = MapConfig.max_cells,
                 inputs: tuple = (), live=None) -> JobResult:
    """Run, record, map and compare (module docstring). ``engine``: "loop" (in-process, no ROS:
    :mod:`roller_twin.closed_loop`), "ros" (the in-process ROS twin) or "auto" (the loop).
    ``context``: an initialised rclpy Context for "ros" (default: a new one on ROS_DOMAIN_ID).
    ``inputs``: more files the output must not overwrite (besides the scenario and parameter
    files). ``live``: a :class:`roller_twin.live.LiveView` serving the run."""
    from ..closed_loop.config import LoopConfig
    from ..closed_loop.run import ENGINES, run_closed_loop

    t_start = time.perf_counter()
    engine = "loop" if engine == "auto" else engine
    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}: must be auto, {' or '.join(ENGINES)}")
    sections = job_sections(scenario, params_file, strategy, frequency, eccentric_moment)
    cfg = map_config_of(sections["simulator"], cell, target_ks, max_cells)
    config = LoopConfig.from_sections(**sections)
    name, strategy = Path(scenario).stem, config.controller["strategy"]
    sources = [*inputs, *(p for p in (scenario, params_file) if p and Path(p).exists())]
    with staged_output(out, replace_only=OUTPUT_SUFFIXES, overwrite=overwrite, inputs=sources) as tmp:
        bag = tmp / "bag"
        _announce(sections["simulator"], name, strategy, engine, quiet)
        run = run_closed_loop(config, engine=engine, record=bag, live=live, context=context, progress_period=5.0,
                              progress=lambda done, total, wall: _progress(
                                  f"site: {done:6.1f}/{total:.0f} s simulated ({100 * done / total:3.0f} %)", quiet))
        run.site.finish()
        _progress(f"site: run done in {run.run_wall_s:.1f} s ({run.sim_s / run.run_wall_s:.1f}x real time); "
                  "mapping", quiet)
        result, est_map = _compare(bag, run, cfg, out, name, strategy, engine)
        c, site = run.site.cfg, run.site
        corners = np.array(site.lift.to_enu([0, c.length, c.length, 0], [0, 0, c.width, c.width])).T
        files = map_outputs(est_map, cfg.target_ks, inputs=[f"{name} (closed loop, strategy {strategy})"],
                            title=f"IC coverage: {name}, strategy {strategy}", outline=corners)
        result.total_wall_s = time.perf_counter() - t_start
        files["job.md"] = _job_md(result, site)
        write_files(tmp, files)
    return result


def _compare(bag: Path, run, cfg: MapConfig, out, name: str, strategy: str, engine: str):
    """(JobResult, the estimates' map) of a job's bag: the estimated map, the truth map, the
    model's own cells, and the passes to target of each."""
    site, target = run.site, cfg.target_ks
    job = read_job([bag])
    est_map = build_map(job.fixes, job.estimates, cfg)
    truth_map = build_map(job.fixes, _truth_estimates(bag, job.estimates), cfg)
    on = site.lift.contains(*site.lift.from_enu(est_map.east, est_map.north))
    on_t = site.lift.contains(*site.lift.from_enu(truth_map.east, truth_map.north))
    result = JobResult(
        out=Path(out), scenario=name, strategy=strategy, engine=engine, target_ks=target,
        simulated_s=run.sim_s, run_wall_s=run.run_wall_s, total_wall_s=0.0,
        estimated=lift_shares(est_map, on, target), truth=lift_shares(truth_map, on_t, target),
        model=_model_shares(site, target), passes_estimated=None, passes_truth=None,
        passes_model=None, cells=int(on.sum()), estimates=int(est_map.points.t.size),
        valid=int(est_map.points.valid.sum()), problems=job.problems + est_map.problems,
        cell_m=cfg.cell, mapped=shares_at_target(est_map, target), mapped_cells=est_map.n_cells)
    result.passes_estimated = passes_to_target(result.estimated)
    result.passes_truth = passes_to_target(result.truth)
    result.passes_model = passes_to_target(result.model)
    return result, est_map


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
