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
import threading
import time
from pathlib import Path

NAME = "demo"
HELP = "closed-loop pass over a heterogeneous bed in simulated time: run, record, replay, report"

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
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def list_scenarios() -> list[str]:
    return sorted(p.stem for p in (_config_dir() / "scenarios").glob("*.yaml"))


def _progress(text: str, quiet: bool) -> None:
    if not quiet:
        print(text, file=sys.stderr, flush=True)


def _node_sections(params_file: Path) -> dict[str, dict]:
    from ..params import read_param_file
    nodes = read_param_file(params_file)
    unknown = [n for n in nodes if n.split("/")[-1] not in ("simulator", "estimator", "controller", "**")]
    if unknown:
        raise ValueError(f"{params_file}: sections must be simulator, estimator, controller (not {unknown[0]!r})")
    out = {"simulator": {}, "estimator": {}, "controller": {}}
    for key, values in nodes.items():
        name = key.split("/")[-1]
        if name == "**":
            for d in out.values():
                d.update(values)
        else:
            out[name].update(values)
    return out


TWIN_TOPICS = ("/roller/vibration", "/twin/truth", "/roller/soil_stiffness", "/roller/excitation_command",
               "/clock")
REPORT_FILES = (".md", ".png", ".csv", ".mcap", ".yaml")   # what a report directory holds


def other_publishers(context, topics=TWIN_TOPICS, wait: float = 1.5) -> dict[str, list[str]]:
    """Publishers of ``topics`` already on this ROS domain (topic -> node names), looked for
    during up to ``wait`` s of discovery (returns as soon as one is seen)."""
    from rclpy.node import Node
    node = Node("roller_twin_demo_graph_check", context=context)
    try:
        end = time.monotonic() + wait
        while True:
            found = {}
            for t in topics:
                infos = node.get_publishers_info_by_topic(t)
                if infos:
                    found[t] = sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos})
            if found or time.monotonic() >= end:
                return found
            time.sleep(0.05)
    finally:
        node.destroy_node()


class DomainBusy(RuntimeError):
    """Another publisher of the twin's topics is on this ROS domain."""


def _refuse_if_busy(context) -> None:
    busy = other_publishers(context)
    if busy:
        topic, nodes = next(iter(busy.items()))
        domain = os.environ.get("ROS_DOMAIN_ID", "0") or "0"
        raise DomainBusy(f"ROS_DOMAIN_ID={domain} is in use: {', '.join(nodes)} already publish(es) {topic} "
                           "(another demo or twin?); both runs would mix their messages. Stop it or run with "
                           "another ROS_DOMAIN_ID, e.g. ROS_DOMAIN_ID=43")


def run_demo(scenario: str | None = None, *, params_file: str | Path | None = None,
             strategy: str | None = None, duration: float | None = None, frequency: float | None = None,
             eccentric_moment: float | None = None, bag: str | Path | None = None,
             out: str | Path | None = None, quiet: bool = False, context=None,
             overwrite: bool = False) -> dict:
    """Run, record, replay and report; returns paths and headline numbers.

    ``context``: an initialised rclpy Context to run in (default: a new one, on ROS_DOMAIN_ID).
    ``overwrite``: replace the bag and report directory of an earlier run."""
    import rclpy

    from ..bag.replay import replay
    from ..nodes.recorder import BagRecorder
    from ..nodes.scenario import load_scenario
    from ..nodes.simulator import RECORD_TOPICS
    from ..nodes.twin import Twin
    from ..output import BAG_FILES, check_outputs, prepare_output
    from ..report.run_report import write_report

    params_file = Path(params_file) if params_file else _config_dir() / "demo.yaml"
    sections = _node_sections(params_file)
    sim_file = sections["simulator"]
    scenario = scenario or sim_file.pop("scenario", None) or "dd138_sand_bed"
    sim_file.pop("scenario", None)
    name = Path(scenario).stem
    sim = dict(load_scenario(scenario))       # scenario first, then the parameter file, then options
    sim.update(sim_file)
    sim["clock"] = "sim_time"
    if duration is not None:
        if not duration > 0:
            raise ValueError(f"--duration must be > 0 s (got {duration})")
        sim["duration"] = float(duration)
    if not sim.get("duration"):
        raise ValueError(f"scenario {scenario}: no duration; give --duration")
    controller = dict(sections["controller"])
    if strategy:
        controller["strategy"] = strategy
    # one excitation: the controller's nominal is where the simulator starts (no start-up ramp);
    # option > parameter file (controller nominal.*) > scenario (actuator.*)
    for key, option in (("frequency", frequency), ("eccentric_moment", eccentric_moment)):
        value = option if option is not None else controller.get(f"nominal.{key}", sim.get(f"actuator.{key}"))
        if value is not None:
            controller[f"nominal.{key}"] = sim[f"actuator.{key}"] = float(value)
    root = Path.cwd()
    bag = Path(bag) if bag else root / "bags" / f"demo_{name}"
    out = Path(out) if out else root / "demo_out" / name
    inputs = [params_file] + ([Path(scenario)] if Path(scenario).suffix in (".yaml", ".yml") else [])
    check_outputs([(bag, "dir", "--bag", BAG_FILES), (out, "dir", "--out", REPORT_FILES)], inputs, overwrite)

    own_context = context is None
    if own_context:
        context = rclpy.Context()
        rclpy.init(context=context, args=[])
    try:
        _refuse_if_busy(context)
    except BaseException:
        if own_context and context.ok():
            rclpy.shutdown(context=context)
        raise
    t0 = time.perf_counter()
    total = float(sim["duration"])
    _progress(f"demo: scenario {name}, {total:g} s simulated, strategy "
              f"{controller.get('strategy', 'fixed')}; recording to {bag}", quiet)
    try:
        twin = Twin(context=context, simulator=sim, estimator=sections["estimator"], controller=controller)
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
                         "commands": twin.simulator.commands}
            twin.destroy()
    finally:
        if own_context and context.ok():
            rclpy.shutdown(context=context)
    run_wall = time.perf_counter() - t0
    _progress(f"demo: run done in {run_wall:.1f} s ({total / run_wall:.1f}x real time); replaying the bag", quiet)

    def replay_progress(frac, seconds, n):
        _progress(f"demo: replay {100 * frac:3.0f} % ({seconds:.1f} s of data, {n} estimates)", quiet)

    t1 = time.perf_counter()
    pending = prepare_output(out, inputs=inputs + [bag], overwrite=overwrite, kind="dir", label="--out",
                             replace_only=REPORT_FILES)
    try:
        Path(pending.tmp).mkdir()
        summary = _replay_and_report(pending.tmp, out, bag, replay, write_report, replay_progress, quiet,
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
             f"- closed-loop run: {run_wall:.1f} s wall ({total / run_wall:.1f}x real time), "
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


def run(args) -> int:
    if args.list:
        print("\n".join(list_scenarios()))
        return 0
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        run_demo(args.scenario, params_file=args.params_file, strategy=args.strategy, duration=args.duration,
                 frequency=args.frequency, eccentric_moment=args.eccentric_moment, bag=args.bag, out=args.out,
                 quiet=args.quiet, overwrite=args.overwrite)
    except DomainBusy as exc:
        print(f"roller-twin demo: error: {exc}", file=sys.stderr)
        return 1
    return 0
