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

import functools
import os
import sys
import threading
import time
from pathlib import Path

NAME = "demo"
HELP = "closed-loop pass over a heterogeneous bed in simulated time: run, record, replay, report"
ENGINES = ("ros", "loop")

def _config_dir() -> Path:
    from ..nodes.scenario import config_dir   # no rclpy import there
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
                        "0.98; DD138 high setting 2.32)")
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


def list_scenarios() -> list[str]:
    return sorted(p.stem for p in (_config_dir() / "scenarios").glob("*.yaml"))


def _progress(text: str, quiet: bool) -> None:
    if not quiet:
        print(text, file=sys.stderr, flush=True)


REPORT_FILES = (".md", ".png", ".csv", ".mcap", ".yaml")   # what a report directory holds


def run_demo(scenario: str | None = None, *, params_file: str | Path | None = None,
             strategy: str | None = None, duration: float | None = None, frequency: float | None = None,
             eccentric_moment: float | None = None, bag: str | Path | None = None,
             out: str | Path | None = None, quiet: bool = False, context=None,
             overwrite: bool = False, engine: str = "ros") -> dict:
    """Run, record, replay and report; returns paths and headline numbers.

    ``engine``: "ros" (the twin's three nodes on one rclpy executor) or "loop" (the same closed
    loop in-process without ROS, :mod:`roller_twin.loop`: no rclpy import, no ROS domain used).
    ``context``: an initialised rclpy Context to run in (default: a new one, on ROS_DOMAIN_ID;
    "ros" only). ``overwrite``: replace the bag and report directory of an earlier run."""
    from ..bag.replay import replay
    from ..loop import twin_sections
    from ..output import BAG_FILES, check_outputs, prepare_output
    from ..report.run_report import write_report

    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}: must be one of {', '.join(ENGINES)}")

    # scenario first, then the parameter file (default config/demo.yaml), then the options; the
    # controller's nominal excitation is where the simulator starts (no start-up ramp)
    params_file = Path(params_file) if params_file else _config_dir() / "demo.yaml"
    if duration is not None and not duration > 0:
        raise ValueError(f"--duration must be > 0 s (got {duration})")
    options = {"simulator": {} if duration is None else {"duration": float(duration)},
               "controller": {} if not strategy else {"strategy": strategy}}
    for key, option in (("frequency", frequency), ("eccentric_moment", eccentric_moment)):
        if option is not None:
            options["controller"][f"nominal.{key}"] = float(option)
    sections = twin_sections(params_file, scenario, overrides=options)
    sim, controller = sections["simulator"], sections["controller"]
    offline = _offline_estimator(sections["estimator"])   # the replay's: the live estimator's parameters
    scenario = sim.pop("scenario")
    name = Path(scenario).stem
    sim["clock"] = "sim_time"
    if not sim.get("duration"):
        raise ValueError(f"scenario {scenario}: no duration; give --duration")
    root = Path.cwd()
    bag = Path(bag) if bag else root / "bags" / f"demo_{name}"
    out = Path(out) if out else root / "demo_out" / name
    inputs = [params_file] + ([Path(scenario)] if Path(scenario).suffix in (".yaml", ".yml") else [])
    check_outputs([(bag, "dir", "--bag", BAG_FILES), (out, "dir", "--out", REPORT_FILES)], inputs, overwrite)

    t0 = time.perf_counter()
    total = float(sim["duration"])
    if engine == "loop":
        _progress(f"demo: scenario {name}, {total:g} s simulated, strategy "
                  f"{controller.get('strategy', 'fixed')}, in-process loop; recording to {bag}", quiet)
        sim_stats = _run_loop(sim, sections["estimator"], controller, bag, overwrite, t0, quiet)
    else:
        sim_stats = _run_ros(sim, sections["estimator"], controller, bag, overwrite, t0, quiet, context, name)
    run_wall = time.perf_counter() - t0
    _progress(f"demo: run done in {run_wall:.1f} s ({total / run_wall:.1f}x real time); replaying the bag", quiet)

    def replay_progress(frac, seconds, n):
        _progress(f"demo: replay {100 * frac:3.0f} % ({seconds:.1f} s of data, {n} estimates)", quiet)

    t1 = time.perf_counter()
    pending = prepare_output(out, inputs=inputs + [bag], overwrite=overwrite, kind="dir", label="--out",
                             replace_only=REPORT_FILES)
    try:
        Path(pending.tmp).mkdir()
        summary = _replay_and_report(pending.tmp, out, bag, functools.partial(replay, estimator=offline),
                                     write_report, replay_progress, quiet,
                                     t1, scenario, name, controller, total, sim, run_wall, sim_stats)
        pending.commit()
    except BaseException:
        pending.discard()
        raise
    if not quiet:
        facts = summary
        print(summary["metrics"].table())
        print(f"\nlive vs replay: {facts['live_identical']} of {facts['live_compared']} estimates identical")
        print(f"\nreport:     {summary['report']}\nplots:      {out / 'run.png'}\nestimates:  {out / 'estimates.csv'}\n"
              f"run bag:    {bag}\nreplay bag: {summary['replay_bag']}\n"
              f"(open the bags in Foxglove with foxglove/roller_twin.json)")
    return summary


def _offline_estimator(values: dict):
    """A fresh estimator with the parameters of the twin's estimator node (validated as the
    node validates them), for the offline replay."""
    from ..estimation.estimator import SoilStiffnessEstimator
    from ..nodes.node_params import ESTIMATOR_NODE_PARAMS, estimator_core
    from ..params import validate
    return SoilStiffnessEstimator.from_params(estimator_core(validate(ESTIMATOR_NODE_PARAMS, dict(values),
                                                                      source="node estimator")))


def _replay_and_report(tmp: Path, out: Path, bag: Path, replay, write_report, replay_progress, quiet, t1,
                       scenario, name, controller, total, sim, run_wall, sim_stats) -> dict:
    """Replay the bag into ``tmp`` (the report directory's temporary) and write the report."""
    replay_bag = out / "replay"
    result = replay(bag, tmp / "replay", csv_path=tmp / "estimates.csv", progress=replay_progress)
    replay_wall = time.perf_counter() - t1
    _progress(f"demo: replay {result.summary()}; writing the report", quiet)

    extra = [f"Scenario `{scenario}`; strategy `{controller.get('strategy', 'fixed')}`; excitation from "
             f"{controller.get('nominal.frequency', 30.0):g} Hz, {controller.get('nominal.eccentric_moment', 0.98):g} kg·m; "
             f"{total:g} s simulated at {sim.get('sample_rate', 2000.0):g} Hz, "
             f"{sim.get('samples_per_message', 1)} samples per message.", "",
             f"- closed-loop run ({sim_stats['engine']} engine): {run_wall:.1f} s wall ({total / run_wall:.1f}x real time), "
             f"{sim_stats['messages']} vibration messages, {sim_stats['commands']} commands applied",
             f"- offline replay: {replay_wall:.2f} s wall ({result.realtime_factor:.0f}x real time), "
             f"{result.estimates} estimates ({result.valid} valid)"]
    _, metrics, facts = write_report(tmp, bag, tmp / "replay", title=f"roller_twin demo: {name}",
                                     extra_lines=extra, shown_dir=out)
    report = out / "report.md"
    published = next(m for m in metrics.methods if m.method == "ks")
    summary = {
        "bag": bag, "replay_bag": replay_bag, "report": report, "png": out / "run.png",
        "csv": out / "estimates.csv", "metrics_csv": out / "metrics.csv", "metrics": metrics,
        "live_identical": facts["live_identical"], "live_compared": facts["live_compared"],
        "ks_mape_pct": published.mape_pct, "run_wall_s": run_wall, "replay_wall_s": replay_wall,
    }
    return summary


def _run_ros(sim: dict, estimator: dict, controller: dict, bag: Path, overwrite: bool, t0: float, quiet: bool,
             context, name: str) -> dict:
    """The twin's three nodes on one executor in ``context`` (None: a context of our own on
    ROS_DOMAIN_ID, shut down at the end), recorded to ``bag``. Refuses (DomainBusy) a domain
    where another process publishes the twin's topics."""
    import rclpy

    from ..nodes.recorder import BagRecorder
    from ..nodes.simulator import RECORD_TOPICS
    from ..nodes.twin import Twin

    total = float(sim["duration"])
    own_context = context is None
    if own_context:
        context = rclpy.Context()
        rclpy.init(context=context, args=[])
    _progress(f"demo: scenario {name}, {total:g} s simulated, strategy "
              f"{controller.get('strategy', 'fixed')}; recording to {bag}", quiet)
    try:
        twin = Twin(context=context, simulator=sim, estimator=estimator, controller=controller)
        try:
            twin.refuse_if_busy(wait=1.5)   # another demo/twin on this ROS domain: refuse, one line
        except BaseException:
            twin.destroy()
            raise
        stop = threading.Event()

        def report_progress():
            while not stop.wait(2.0):
                done = twin.simulator.sim.time
                wall = time.perf_counter() - t0
                _progress(f"demo: run {done:6.1f}/{total:g} s simulated ({100 * done / total:3.0f} %, "
                          f"{done / wall if wall > 0 else 0:.1f}x real time)", quiet)

        ticker = threading.Thread(target=report_progress, daemon=True)
        ticker.start()
        try:
            # the estimator's clock is simulated time: every stamp in the bag is (see recorder)
            recorder = BagRecorder(twin.estimator, str(bag), RECORD_TOPICS + ("/clock",), overwrite=overwrite)
            try:
                twin.run()
            finally:
                recorder.wait_idle()
                recorder.close()
        finally:
            stop.set()
            sim_stats = {"messages": twin.simulator.messages, "samples": twin.simulator.samples,
                         "commands": twin.simulator.commands, "engine": "ros"}
            twin.destroy()
    finally:
        if own_context and context.ok():
            rclpy.shutdown(context=context)
    return sim_stats


def _run_loop(sim: dict, estimator: dict, controller: dict, bag: Path, overwrite: bool, t0: float,
              quiet: bool) -> dict:
    """The same closed loop in-process without ROS (roller_twin.loop), recorded to ``bag``."""
    from ..loop import BagSink, LoopConfig, run_loop

    config = LoopConfig.from_sections(sim, estimator, controller)
    total = config.duration

    def report_progress(done: float, _total: float) -> None:
        wall = time.perf_counter() - t0
        _progress(f"demo: run {done:6.1f}/{total:g} s simulated ({100 * done / total:3.0f} %, "
                  f"{done / wall if wall > 0 else 0:.1f}x real time)", quiet)

    with BagSink(bag, overwrite=overwrite) as sink:
        result = run_loop(config, on_message=sink, progress=report_progress, progress_period=2.0)
    return {"messages": result.messages, "samples": result.samples, "commands": result.commands_applied,
            "engine": "loop"}


def run(args) -> int:
    from ..nodes.common import DomainBusy
    if args.list:
        print("\n".join(list_scenarios()))
        return 0
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        run_demo(args.scenario, params_file=args.params_file, strategy=args.strategy, duration=args.duration,
                 frequency=args.frequency, eccentric_moment=args.eccentric_moment, bag=args.bag, out=args.out,
                 quiet=args.quiet, overwrite=args.overwrite, engine=args.engine)
    except DomainBusy as exc:   # the ROS domain is in use
        print(f"roller-twin demo: error: {exc}", file=sys.stderr)
        return 1
    return 0
