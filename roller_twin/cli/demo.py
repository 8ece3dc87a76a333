"""`roller-twin demo`: a closed-loop pass of the twin, recorded, replayed and reported.

1. runs the closed-loop twin (simulator + estimator + controller on one executor, simulated
   time) on a scenario from config/scenarios (default: DD138 on a 100 m heterogeneous sand bed
   at 1 m/s, resonance tracking, 2 kHz sensors) and records every topic to a rosbag2 MCAP bag;
2. replays the bag offline through the same estimator (a second bag + CSV of the estimates);
3. writes a report (Markdown tables: ks MAPE per method against the truth, contact-loss share,
   frequency range used, lost samples; live-vs-replay identity) and a PNG of the pass.
Parameters: config/demo.yaml (one section per node), then the options below.

Outputs (:mod:`roller_twin.output`): the bag and the report directory are checked first (not
the parameter or scenario file, not replaced without ``--overwrite``); the bag is recorded into
``BAG.partial`` and renamed when closed, the report directory is written under a temporary name
and renamed when complete, so a failed or interrupted demo leaves the previous results as they
were. Before running, the demo looks on its ROS domain for another publisher of the twin's
topics (another demo or twin): with one there, both runs would read each other's messages, so it
refuses with one line naming ROS_DOMAIN_ID.
"""
from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ..closed_loop.run import ENGINES
from ..model.machine import ECCENTRIC_MOMENT_HIGH, ECCENTRIC_MOMENT_LOW

NAME = "demo"
HELP = "closed-loop pass over a heterogeneous bed in simulated time: run, record, replay, report"

def _config_dir() -> Path:
    from ..closed_loop.scenario import config_dir   # no rclpy import there
    return config_dir()


def add_arguments(p) -> None:
    p.add_argument("--scenario", default=None,
                   help="scenario name in config/scenarios or a scenario file (default: from --params-file, "
                        "dd138_sand_bed)")
    p.add_argument("--params-file", default=None,
                   help="twin parameter file with simulator/estimator/controller sections "
                        "(default: config/demo.yaml)")
    p.add_argument("--strategy", default=None, choices=("fixed", "resonance_tracking", "decoupling_guard"),
                   help="controller strategy (default: from the parameter file)")
    p.add_argument("--frequency", type=float, default=None,
                   help="Hz, initial excitation frequency = the controller's nominal (default: parameter file)")
    p.add_argument("--eccentric-moment", type=float, default=None,
                   help="kg*m, eccentric moment m0e0 = the controller's nominal (default: parameter file, "
                        f"{ECCENTRIC_MOMENT_LOW:g}; DD138 high setting {ECCENTRIC_MOMENT_HIGH:g})")
    p.add_argument("--duration", type=float, default=None,
                   help="simulated seconds (default: the scenario's, 100 s for the sand bed)")
    p.add_argument("--bag", default=None, help="where to record the run (default: bags/demo_<scenario>)")
    p.add_argument("--out", default=None, help="report directory (default: demo_out/<scenario>)")
    p.add_argument("--overwrite", action="store_true", help="replace the bag and the report directory if they "
                   "exist (from an earlier demo)")
    p.add_argument("--list", action="store_true", help="list the scenarios and exit")
    p.add_argument("--engine", choices=ENGINES, default="ros",
                   help="ros: the twin's nodes over rclpy (default); loop: the same closed loop in-process "
                        "without ROS (roller_twin.loop), several times faster")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    from ..live.server import add_live_arguments
    add_live_arguments(p)


def list_scenarios() -> list[str]:
    """Every shipped scenario (config/scenarios), site scenarios included."""
    return sorted(p.stem for p in (_config_dir() / "scenarios").glob("*.yaml"))


def is_site(scenario: str) -> bool:
    """A site scenario (``site.enabled``: a lift, lanes, a pass plan), for ``roller-twin site``."""
    from ..closed_loop.scenario import load_scenario
    return bool(load_scenario(scenario).get("site.enabled", False))


def demo_scenarios() -> list[str]:
    """The scenarios ``demo`` runs as one pass (every shipped one but the site scenarios)."""
    return [name for name in list_scenarios() if not is_site(name)]


def _progress(text: str, quiet: bool) -> None:
    if not quiet:
        print(text, file=sys.stderr, flush=True)


REPORT_FILES = (".md", ".png", ".csv", ".mcap", ".yaml")   # what a report directory holds


def demo_sections(scenario: str | None = None, params_file: str | Path | None = None, strategy: str | None = None,
                  duration: float | None = None, frequency: float | None = None,
                  eccentric_moment: float | None = None) -> dict[str, dict]:
    """The raw per-node values of a demo pass: the scenario first, then the parameter file
    (default config/demo.yaml), then the options; the controller's nominal excitation is where
    the simulator starts (no start-up ramp); simulated time. ``"scenario"``: the scenario's
    name or file (out of the simulator's values)."""
    from ..closed_loop.config import twin_sections

    if duration is not None and not duration > 0:
        raise ValueError(f"--duration must be > 0 s (got {duration})")
    options = {"simulator": {} if duration is None else {"duration": float(duration)},
               "controller": {} if not strategy else {"strategy": strategy}}
    for key, option in (("frequency", frequency), ("eccentric_moment", eccentric_moment)):
        if option is not None:
            options["controller"][f"nominal.{key}"] = float(option)
    sections = twin_sections(params_file, scenario, overrides=options)
    sim = sections["simulator"]
    scenario = sim.pop("scenario")
    sim["clock"] = "sim_time"
    if not sim.get("duration"):
        if sim.get("site.enabled"):
            raise ValueError(f"scenario {scenario} is a site (a lift, its lanes and a pass plan): run the job with "
                             f"`roller-twin site {scenario} -o DIR`, or give --duration for its first seconds here")
        raise ValueError(f"scenario {scenario}: no duration; give --duration")
    return {**sections, "scenario": scenario}


def run_demo(scenario: str | None = None, *, params_file: str | Path | None = None,
             strategy: str | None = None, duration: float | None = None, frequency: float | None = None,
             eccentric_moment: float | None = None, bag: str | Path | None = None,
             out: str | Path | None = None, quiet: bool = False, context=None,
             overwrite: bool = False, engine: str = "ros", live=None) -> dict:
    """Run, record, replay and report; returns paths and headline numbers.

    ``engine``: "ros" (the twin's three nodes on one rclpy executor) or "loop" (the same closed
    loop in-process without ROS, :mod:`roller_twin.closed_loop`: no rclpy import, no ROS domain
    used). ``context``: an initialised rclpy Context to run in (default: a new one, on
    ROS_DOMAIN_ID; "ros" only). ``overwrite``: replace the bag and report directory of an
    earlier run. ``live``: a :class:`roller_twin.live.LiveView` serving the run (paced at its ``pace``)."""
    from ..closed_loop.config import LoopConfig
    from ..closed_loop.run import run_closed_loop
    from ..output import BAG_FILES, check_outputs, staged_output

    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}: must be one of {', '.join(ENGINES)}")
    params_file = Path(params_file) if params_file else _config_dir() / "demo.yaml"
    sections = demo_sections(scenario, params_file, strategy, duration, frequency, eccentric_moment)
    scenario = sections.pop("scenario")
    name = Path(scenario).stem
    bag = Path(bag) if bag else Path.cwd() / "bags" / f"demo_{name}"
    out = Path(out) if out else Path.cwd() / "demo_out" / name
    inputs = [params_file] + ([Path(scenario)] if Path(scenario).suffix in (".yaml", ".yml") else [])
    check_outputs([(bag, "dir", "--bag", BAG_FILES), (out, "dir", "--out", REPORT_FILES)], inputs, overwrite)

    config = LoopConfig.from_sections(**sections)   # every bad value, before the run
    total = config.duration
    t0 = time.perf_counter()
    _progress(f"demo: scenario {name}, {total:g} s simulated, strategy {config.controller['strategy']}"
              f"{', in-process loop' if engine == 'loop' else ''}; recording to {bag}", quiet)

    def run_progress(done: float, total: float, wall: float) -> None:
        _progress(f"demo: run {done:6.1f}/{total:g} s simulated ({100 * done / total:3.0f} %, "
                  f"{done / wall if wall > 0 else 0:.1f}x real time)", quiet)

    run = run_closed_loop(config, engine=engine, record=bag, overwrite=overwrite, progress=run_progress,
                          progress_period=2.0, live=live, context=context)
    run_wall = time.perf_counter() - t0
    _progress(f"demo: run done: {run_figures(total, run.loop_wall_s, run_wall)}; replaying the bag", quiet)
    with staged_output(out, replace_only=REPORT_FILES, overwrite=overwrite, inputs=inputs + [bag],
                       label="--out") as tmp:
        summary = _replay_and_report(tmp, out, bag, _Pass(scenario, name, config, run_wall, run), quiet)
    if not quiet:
        print(summary["metrics"].table())
        print(f"\nlive vs replay: {summary['live_identical']} of {summary['live_compared']} estimates identical")
        print(f"\nreport:     {summary['report']}\nplots:      {out / 'run.png'}\nestimates:  {out / 'estimates.csv'}\n"
              f"run bag:    {bag}\nreplay bag: {summary['replay_bag']}\n"
              f"(open the bags in Foxglove with foxglove/roller_twin.json)")
    return summary


def phase_setpoint(controller: dict) -> float | None:
    """The phase-lag set point (deg) of a resonance-tracking controller's validated values
    (None for the other strategies)."""
    if controller["strategy"] != "resonance_tracking":
        return None
    return float(controller["resonance_tracking.phase_setpoint"])


def run_figures(simulated: float, loop_wall: float, run_wall: float) -> str:
    """'100 s simulated in 17.8 s (5.6x real time); start-up 2.7 s' — the real-time factor as
    the simulator node reports it (simulated seconds / wall seconds of its loop), the start-up
    (nodes, ROS graph, recorder, loading or compiling the kernels; the bag closed) apart."""
    rtf = simulated / loop_wall if loop_wall > 0 else float("inf")
    return (f"{simulated:g} s simulated in {loop_wall:.1f} s ({rtf:.1f}x real time); start-up and close "
            f"{max(run_wall - loop_wall, 0.0):.1f} s")


@dataclass
class _Pass:
    """What the report says of the closed-loop run."""

    scenario: str
    name: str
    config: object       # its roller_twin.closed_loop.config.LoopConfig
    run_wall: float
    run: object          # its roller_twin.closed_loop.run.RunResult


def _replay_and_report(tmp: Path, out: Path, bag: Path, the_pass: _Pass, quiet: bool) -> dict:
    """Replay the bag into ``tmp`` (the report directory's temporary) and write the report."""
    from ..bag.replay import replay
    from ..closed_loop.node_params import estimator_core
    from ..estimation.estimator import SoilStiffnessEstimator
    from ..report.run_report import write_report

    def replay_progress(frac, seconds, n):
        _progress(f"demo: replay {100 * frac:3.0f} % ({seconds:.1f} s of data, {n} estimates)", quiet)

    t1 = time.perf_counter()
    p, run = the_pass, the_pass.run
    sim, controller, total = p.config.simulator, p.config.controller, p.config.duration
    replay_bag = out / "replay"
    offline = SoilStiffnessEstimator.from_params(estimator_core(p.config.estimator))   # the live estimator's parameters
    result = replay(bag, tmp / "replay", csv_path=tmp / "estimates.csv", progress=replay_progress,
                    estimator=offline)
    replay_wall = time.perf_counter() - t1
    _progress(f"demo: replay {result.summary()}; writing the report", quiet)

    extra = [f"Scenario `{p.scenario}`; strategy `{controller['strategy']}`; excitation from "
             f"{controller['nominal.frequency']:g} Hz, {controller['nominal.eccentric_moment']:g} kg·m; "
             f"{total:g} s simulated at {sim['sample_rate']:g} Hz, {sim['samples_per_message']} samples per message.", "",
             f"- closed-loop run ({run.engine} engine): {run_figures(total, run.loop_wall_s, p.run_wall)}; "
             f"{run.messages} vibration messages, {run.commands} commands applied",
             f"- offline replay: {replay_wall:.2f} s wall ({result.realtime_factor:.0f}x real time), "
             f"{result.estimates} estimates ({result.valid} valid)"]
    _, metrics, facts = write_report(tmp, bag, tmp / "replay", title=f"roller_twin demo: {p.name}",
                                     extra_lines=extra, shown_dir=out, phase_setpoint_deg=phase_setpoint(controller))
    report = out / "report.md"
    published = next(m for m in metrics.methods if m.method == "ks")
    summary = {
        "bag": bag, "replay_bag": replay_bag, "report": report, "png": out / "run.png",
        "csv": out / "estimates.csv", "metrics_csv": out / "metrics.csv", "metrics": metrics,
        "live_identical": facts["live_identical"], "live_compared": facts["live_compared"],
        "ks_mape_pct": published.mape_pct, "run_wall_s": p.run_wall, "replay_wall_s": replay_wall,
        "loop_wall_s": run.loop_wall_s, "realtime_factor": total / run.loop_wall_s,
    }
    return summary


def run(args) -> int:
    from ..nodes.common import DomainBusy
    if args.list:
        print("\n".join(demo_scenarios()))
        sites = [name for name in list_scenarios() if name not in demo_scenarios()]
        if sites:
            print(f"(site scenarios, for `roller-twin site NAME -o DIR`: {', '.join(sites)})", file=sys.stderr)
        return 0
    from ..live import LiveView, options_from_args, twin_types
    os.environ.setdefault("MPLBACKEND", "Agg")
    if not args.quiet:
        from ..kernels import announce_compilation
        announce_compilation("demo")   # the first run after installing compiles (1-2 min)
    options = options_from_args(args)
    live = LiveView(options, "demo", advertise=twin_types()) if options else None   # port in use: one line
    try:
        run_demo(args.scenario, params_file=args.params_file, strategy=args.strategy, duration=args.duration,
                 frequency=args.frequency, eccentric_moment=args.eccentric_moment, bag=args.bag, out=args.out,
                 quiet=args.quiet, overwrite=args.overwrite, engine=args.engine, live=live)
    except DomainBusy as exc:   # the ROS domain is in use
        print(f"roller-twin demo: error: {exc}", file=sys.stderr)
        return 1
    finally:
        if live is not None:
            live.close()
        if not args.quiet:
            from ..kernels import stop_announcing
            stop_announcing()
    return 0
