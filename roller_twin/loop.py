"""The closed loop in one Python process, without ROS: simulator -> estimator -> controller ->
actuator in simulated time (no rclpy import; deterministic for given parameters and seeds).

The same pure cores as the nodes (:class:`~roller_twin.model.simulator.RollerSimulator` built by
:func:`~roller_twin.nodes.scenario.build_simulator`, :class:`SoilStiffnessEstimator`,
:class:`ExcitationController`), the same parameter files, scenarios and validation, and the
message-level semantics of the one-process ``twin`` in ``clock: sim_time``:

1. at the start, /clock = 1 ns (the controller's time starts; nothing is due yet);
2. per chunk (:func:`~roller_twin.nodes.scenario.chunk_samples`, a whole number of
   ``samples_per_message`` blocks, about ``chunk_duration``): the simulator advances the chunk
   with the excitation commanded so far (through the actuator's rate limits), publishes /clock =
   the time of the next sample, then the chunk's RollerVibration (and TwinTruth) blocks, each
   followed by a site scenario's GNSS fixes (/roller/fix) due by its last sample;
3. then everything that is due runs, as the twin's drain of its executor does: the estimator
   takes every block and publishes each completed cycle's estimate at once (stamped at the end
   of its interval); the controller, on the new clock, first its ``command_rate`` timer when a
   period has come (rcl timer semantics: every 1/command_rate s from t = 0, missed periods
   skipped), then one update per estimate, publishing a command each time; the simulator applies
   every command in order (a command it rejects is counted, as the node does), effective from
   the next chunk.

Not reproduced: /diagnostics (wall-clock statistics of the nodes) and the simulator's
``sim_time.*`` pacing (it only makes the ROS twin wait for estimates, which here are always in
time). The estimator is never flushed at the end (as a live node). ``clock`` is ignored: the
loop always runs in simulated time, from 0 at the calendar time ``clock_start`` (every stamp,
/clock and fix is then a real date). The controller computes on time since then (seconds
relative to ``clock_start``, as the ROS controller node does), so the run's estimates and
commands do not depend on the epoch (float seconds of 1.7e9 would lose the last bits); its
timer keeps rcl's phase from time 0 and makes no update before one period after
``clock_start`` (the time jump to ``clock_start`` would otherwise make it fire at once).

Use::

    cfg = LoopConfig.from_files("config/demo.yaml", duration=20.0)
    rec = Collector()
    result = run_loop(cfg, on_message=rec)        # rec.estimates, rec.truth, rec.commands ...
    run_loop(cfg, on_message=BagSink("/tmp/run")) # a rosbag2 MCAP bag as the twin records it
                                                  # (run_loop closes it: /tmp/run when it returns)

``on_message(topic, record, receive_ns)`` sees every message in publication order (records of
:mod:`roller_twin.streams`, :class:`ClockTick` for /clock); ``publishers`` add per-scenario
topics: each is called once per chunk as ``publisher(loop, now_ns)`` after the simulator's
blocks and returns ``[(topic, record), ...]`` (streams records, or :class:`Serialized` CDR).
"""
from __future__ import annotations

import math
import operator
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from .control import ControllerConfig, ExcitationController
from .estimation.estimator import SoilStiffnessEstimator
from .nodes.node_params import CONTROLLER_NODE_PARAMS, ESTIMATOR_NODE_PARAMS, controller_core, estimator_core
from .nodes.scenario import (SIMULATOR_PARAMS, build_simulator, chunk_samples, clock_ns, config_dir, load_scenario,
                             message_slices, run_duration, sim_start_ns)
from .params import ParamError, read_param_file, validate
from .streams import ExcitationCommand, StiffnessEstimate, TruthBlock, VibrationBlock
from .topics import TOPICS

__all__ = ["LoopConfig", "ClosedLoop", "LoopResult", "run_loop", "Collector", "BagSink", "ClockTick",
           "Serialized", "node_sections", "twin_sections", "NODES"]

NODES = ("simulator", "estimator", "controller")


@dataclass(frozen=True)
class ClockTick:
    """One rosgraph_msgs/Clock message: the simulated time ``stamp_ns``."""

    stamp_ns: int


@dataclass(frozen=True)
class Serialized:
    """A message already in CDR (for extra publishers of types the streams records lack)."""

    msgtype: str
    data: bytes
    stamp_ns: int = 0


# --------------------------------------------------------------------------- configuration
def node_sections(params_file: str | Path) -> dict[str, dict]:
    """The simulator / estimator / controller sections of a twin parameter file (``/**``
    applies to all three); any other section is an error."""
    nodes = read_param_file(params_file)
    unknown = [n for n in nodes if n.split("/")[-1] not in NODES + ("**",)]
    if unknown:
        raise ParamError([f"sections must be simulator, estimator, controller (not {unknown[0]!r})"],
                         str(params_file))
    out: dict[str, dict] = {name: {} for name in NODES}
    for key, values in nodes.items():
        name = key.split("/")[-1]
        for target in (NODES if name == "**" else (name,)):
            out[target].update(values)
    return out


def twin_sections(params_file: str | Path | None = None, scenario: str | None = None, *,
                  overrides: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, dict]:
    """Raw per-node values of a twin run as ``roller-twin demo`` assembles them.

    Simulator: the scenario (``scenario``, else the file's ``simulator.scenario``, else
    ``dd138_sand_bed``), then the file's simulator section, then ``overrides['simulator']``;
    estimator and controller: the file's section, then the overrides. ``params_file`` None:
    ``config/demo.yaml``. One excitation: the controller's nominal frequency / eccentric moment
    is where the simulator's actuator starts (an override of either wins, the controller's
    first; overriding both keeps both), so there is no start-up ramp."""
    params_file = Path(params_file) if params_file else config_dir() / "demo.yaml"
    sections = node_sections(params_file)
    overrides = {k: dict(v) for k, v in (overrides or {}).items()}
    bad = [k for k in overrides if k not in NODES]
    if bad:
        raise ParamError([f"unknown node {bad[0]!r} (nodes: {', '.join(NODES)})"])
    file_sim = dict(sections["simulator"])
    scen = scenario or overrides.get("simulator", {}).get("scenario") or file_sim.get("scenario") or "dd138_sand_bed"
    file_sim.pop("scenario", None)
    sim = dict(load_scenario(scen))
    sim.update(file_sim)
    sim_over = {k: v for k, v in overrides.get("simulator", {}).items() if k != "scenario"}
    sim.update(sim_over)
    sim["scenario"] = str(scen)
    est = {**sections["estimator"], **overrides.get("estimator", {})}
    ctl_over = overrides.get("controller", {})
    ctl = {**sections["controller"], **ctl_over}
    for key in ("frequency", "eccentric_moment"):
        nominal, start = f"nominal.{key}", f"actuator.{key}"
        if nominal in ctl_over and start in sim_over:
            continue
        value = ctl_over.get(nominal, sim_over.get(start, ctl.get(nominal, sim.get(start))))
        if value is not None:
            ctl[nominal] = sim[start] = value
    return {"simulator": sim, "estimator": est, "controller": ctl}


@dataclass
class LoopConfig:
    """Validated parameter values of the three nodes (``controller`` None: open loop, the
    excitation stays where the simulator starts)."""

    simulator: dict
    estimator: dict
    controller: dict | None
    scenario: str = ""          # the simulator's scenario (its values are in ``simulator``)

    @classmethod
    def from_sections(cls, simulator: Mapping | None = None, estimator: Mapping | None = None,
                      controller: Mapping | None = None, *, with_controller: bool = True) -> "LoopConfig":
        """As the nodes read their parameters: the simulator's ``scenario`` values first, then
        the given ones; every value validated (one ParamError per node naming each problem)."""
        sim = dict(simulator or {})
        scen = sim.pop("scenario", "") or ""
        base = dict(load_scenario(scen)) if scen else {}
        base.update(sim)
        problems: list[str] = []
        values = {}
        for name, specs, given in (("simulator", SIMULATOR_PARAMS, base),
                                   ("estimator", ESTIMATOR_NODE_PARAMS, estimator),
                                   ("controller", CONTROLLER_NODE_PARAMS, controller if with_controller else None)):
            if name == "controller" and not with_controller:
                values[name] = None
                continue
            try:
                values[name] = validate(specs, dict(given or {}), source=f"node {name}")
            except ParamError as exc:
                problems += [f"{name}: {p}" for p in exc.problems]
        if problems:
            raise ParamError(problems)
        if values["controller"] is not None:
            ControllerConfig.from_params(controller_core(values["controller"]))   # cross-checks
        if not values["simulator"]["duration"] > 0 and not values["simulator"].get("site.enabled", False):
            raise ParamError(["simulator: duration = 0: the loop needs a duration > 0 s (or a site's pass plan)"])
        return cls(values["simulator"], values["estimator"], values["controller"], str(scen))

    @classmethod
    def from_files(cls, params_file: str | Path | None = None, scenario: str | None = None, *,
                   duration: float | None = None, overrides: Mapping[str, Mapping[str, Any]] | None = None
                   ) -> "LoopConfig":
        """:func:`twin_sections` (as ``roller-twin demo``), optionally with another duration."""
        overrides = {k: dict(v) for k, v in (overrides or {}).items()}
        if duration is not None:
            overrides.setdefault("simulator", {})["duration"] = float(duration)
        s = twin_sections(params_file, scenario, overrides=overrides)
        return cls.from_sections(s["simulator"], s["estimator"], s["controller"])

    @property
    def duration(self) -> float:
        """Simulated seconds per run (the ``duration``; 0 with a site: its pass plan decides)."""
        return float(self.simulator["duration"])

    def parameters_yaml(self) -> str:
        """Every node's parameters of the run as a ROS 2 parameter file (the simulator's with its
        ``scenario``): what a bag of the run records (:mod:`roller_twin.bag.metadata`)."""
        from .bag.metadata import parameters_yaml
        return parameters_yaml({"simulator": {"scenario": self.scenario, **self.simulator},
                                "estimator": self.estimator, "controller": self.controller})


# --------------------------------------------------------------------------- the loop
def _as_message(est: StiffnessEstimate, origin_ns: int = 0) -> StiffnessEstimate:
    """The estimate as the controller gets it from a SoilStiffness message (the fields' message
    types: Python int / bool / str / float), so that it computes with the same values; stamped
    relative to ``origin_ns`` (the controller's time base)."""
    values = [t(v) for t, v in zip(_FIELD_TYPES, _message_fields(est))]
    return StiffnessEstimate(int(est.stamp_ns) - origin_ns, *values, frame_id=est.frame_id)


def _field_types() -> tuple:
    ref = StiffnessEstimate(stamp_ns=0)
    types = []
    for name in StiffnessEstimate.field_names():
        v = getattr(ref, name)
        types.append(bool if isinstance(v, bool) else int if isinstance(v, int) else str if isinstance(v, str)
                     else float)
    return tuple(types)


#: the message fields' Python types, in declaration order (between stamp_ns and frame_id)
_FIELD_TYPES = _field_types()
_message_fields = operator.attrgetter(*StiffnessEstimate.field_names())
assert [f.name for f in fields(StiffnessEstimate)] == ["stamp_ns", *StiffnessEstimate.field_names(), "frame_id"]


@dataclass
class LoopResult:
    """What a run did. ``wall_s``: wall time of the loop; ``sim_s`` simulated seconds."""

    sim_s: float = 0.0
    wall_s: float = 0.0
    messages: int = 0
    samples: int = 0
    estimates: int = 0
    commands: int = 0
    commands_applied: int = 0
    commands_rejected: int = 0

    @property
    def realtime_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else math.inf


class ClosedLoop:
    """The loop of one run; :meth:`run` to the end or :meth:`step` chunk by chunk."""

    def __init__(self, config: LoopConfig, on_message: Callable | Sequence[Callable] | None = None,
                 publishers: Iterable[Callable] = ()):
        v = config.simulator
        self.config = config
        self.t0_ns = sim_start_ns(v)          # the calendar time of simulated time 0 (clock_start)
        self.simulator = build_simulator(v, start_time_ns=self.t0_ns)
        self.estimator = SoilStiffnessEstimator.from_params(estimator_core(config.estimator))
        self.controller = (ExcitationController(ControllerConfig.from_params(controller_core(config.controller)))
                           if config.controller is not None else None)
        self.fs = float(v["sample_rate"])
        self.spm = int(v["samples_per_message"])
        self.chunk = chunk_samples(v)
        self.publish_truth = bool(v["publish_truth"])
        self.max_samples = int(round(run_duration(v, self.simulator) * self.fs))
        if self.max_samples <= 0:
            raise ParamError(["simulator: duration = 0: the loop needs a duration > 0 s (or a site's pass plan)"])
        # the controller's timer: created at simulated time 0, period as rclpy computes it
        self.timer_period_ns = (int(float(1.0 / config.controller["command_rate"]) * 1e9)
                                if config.controller is not None else 0)
        self.timer_next_ns = self.timer_period_ns
        if on_message is None:
            sinks: list = []
        elif callable(on_message):
            sinks = [on_message]
        else:
            sinks = list(on_message)
        self.sinks = sinks
        self.publishers = list(publishers)
        self.now_ns = 0
        self.result = LoopResult()
        self._started = False

    @property
    def done(self) -> bool:
        return self.simulator.sample_index >= self.max_samples

    def _emit(self, topic: str, record) -> None:
        for sink in self.sinks:
            sink(topic, record, self.now_ns)

    def _tick(self, ns: int) -> None:
        self.now_ns = max(int(ns), 1)   # ROS reads time 0 as "not started": the first tick is 1 ns
        if self.sinks:
            self._emit(TOPICS["clock"], ClockTick(self.now_ns))

    def start(self) -> None:
        if not self._started:
            self._started = True
            for sink in self.sinks:     # sinks that record the run's configuration (BagSink)
                configure = getattr(sink, "configure", None)
                if callable(configure):
                    configure(self.config)
            self._tick(self.t0_ns)

    def step(self) -> bool:
        """Advance one chunk and run what is due; False once the duration is reached."""
        self.start()
        if self.done:
            return False
        sim = self.simulator
        n = min(self.chunk, self.max_samples - sim.sample_index)
        vib, truth = sim.advance(n)
        blocks = message_slices(vib, truth if self.publish_truth else None, self.spm)
        self._tick(clock_ns(self.t0_ns, sim.sample_index, self.fs))
        res = self.result
        site = sim.site
        for v, t, _ in blocks:
            res.messages += 1
            res.samples += len(v)
            if self.sinks:
                self._emit(TOPICS["vibration"], v)
                if t is not None:
                    self._emit(TOPICS["truth"], t)
            if site is not None:   # the fixes due by this block's last sample (as the node)
                for fix in site.fixes_until((v.first_index + len(v)) / self.fs, self.t0_ns):
                    if self.sinks:
                        self._emit(TOPICS["fix"], fix)
        for pub in self.publishers:
            for topic, record in pub(self, self.now_ns) or ():
                self._emit(topic, record)
        estimates = []
        for v, _, _ in blocks:
            for est in self.estimator.process(v):
                estimates.append(est)
                res.estimates += 1
                if self.sinks:
                    self._emit(TOPICS["estimate"], est)
        if self.controller is not None:
            self._control(estimates)
        res.sim_s = sim.time
        return not self.done

    def _control(self, estimates: list) -> None:
        rel_ns = self.now_ns - self.t0_ns       # the controller's time base: since clock_start
        now = rel_ns * 1e-9
        commands = []
        if self.now_ns >= self.timer_next_ns:   # rcl: next += period, skipping missed periods
            if rel_ns >= self.timer_period_ns:  # not at the jump to clock_start (module docstring)
                commands.append(self.controller.update(now))
            nxt = self.timer_next_ns + self.timer_period_ns
            if nxt < self.now_ns:
                ahead = self.now_ns - nxt
                nxt += (1 + (ahead - 1) // self.timer_period_ns) * self.timer_period_ns
            self.timer_next_ns = nxt
        for est in estimates:
            commands.append(self.controller.update(now, _as_message(est, self.t0_ns)))
        res = self.result
        for cmd in commands:
            res.commands += 1
            if self.sinks:
                self._emit(TOPICS["command"], ExcitationCommand(cmd.stamp_ns + self.t0_ns, cmd.frequency,
                                                                cmd.eccentric_moment))
        for cmd in commands:   # the simulator takes them after the controller has published
            try:
                self.simulator.set_excitation(float(cmd.frequency), float(cmd.eccentric_moment))
            except ValueError:
                res.commands_rejected += 1
            else:
                res.commands_applied += 1

    def run(self, progress: Callable[[float, float], None] | None = None, progress_period: float = 0.5,
            stop: Callable[[], bool] | None = None) -> LoopResult:
        """Run to the end (or until ``stop()``); ``progress(sim_s, duration_s)`` every
        ``progress_period`` s of wall time."""
        t0 = time.perf_counter()
        last = t0
        duration = self.max_samples / self.fs
        try:
            while self.step():
                if progress is not None and time.perf_counter() - last >= progress_period:
                    last = time.perf_counter()
                    progress(self.simulator.time, duration)
                if stop is not None and stop():
                    break
        finally:
            self.result.wall_s += time.perf_counter() - t0
            self.result.sim_s = self.simulator.time
        return self.result


def run_loop(config: LoopConfig, on_message: Callable | Sequence[Callable] | None = None, *,
             publishers: Iterable[Callable] = (), progress: Callable[[float, float], None] | None = None,
             progress_period: float = 0.5, stop: Callable[[], bool] | None = None) -> LoopResult:
    """Run one closed-loop pass (see the module docstring); returns its :class:`LoopResult`.

    Every :class:`BagSink` among ``on_message`` is finished here: closed (its bag renamed from
    ``DIR.partial`` to ``DIR``) when the run ends, also after ``stop()``; discarded when the run
    raises (Ctrl-C included). Closing twice is harmless, so ``with BagSink(...) as bag:`` around
    the call works as well. (:class:`ClosedLoop`, stepped chunk by chunk, leaves its sinks open.)"""
    sinks = [on_message] if callable(on_message) else list(on_message or ())
    bags = [s for s in sinks if isinstance(s, BagSink)]
    try:
        result = ClosedLoop(config, sinks, publishers).run(progress=progress, progress_period=progress_period,
                                                           stop=stop)
    except BaseException:
        for bag in bags:
            bag.discard()
        raise
    for bag in bags:
        bag.close()
    return result


# --------------------------------------------------------------------------- sinks
@dataclass
class Collector:
    """``on_message`` that keeps the records by topic (in memory)."""

    vibration: list[VibrationBlock] = field(default_factory=list)
    truth: list[TruthBlock] = field(default_factory=list)
    estimates: list[StiffnessEstimate] = field(default_factory=list)
    commands: list[ExcitationCommand] = field(default_factory=list)
    other: list[tuple[str, Any, int]] = field(default_factory=list)
    keep: tuple[str, ...] = ("vibration", "truth", "estimate", "command")

    #: the kinds of record kept (``keep``) and the list each goes to
    _LISTS = {"vibration": "vibration", "truth": "truth", "estimate": "estimates", "command": "commands"}

    def __call__(self, topic: str, record, receive_ns: int) -> None:
        kind = next((k for k in self._LISTS if TOPICS[k] == topic), None)
        if kind is not None:
            if kind in self.keep:
                getattr(self, self._LISTS[kind]).append(record)
        elif topic != TOPICS["clock"]:
            self.other.append((topic, record, receive_ns))


class BagSink:
    """``on_message`` recording to a rosbag2 MCAP bag as the twin's recorder does: each message
    stamped with the simulated time at which it was published (the receive time of a recorder
    on simulated time). ``topics``: what to record (default: everything, extra publishers'
    topics included). Written through :mod:`roller_twin.output` into ``DIR.partial``, renamed to
    ``DIR`` by :meth:`close` (``with``: an exception discards it; :func:`run_loop` closes the
    sinks it was given); an existing bag is replaced only with ``overwrite``."""

    def __init__(self, path: str | Path, topics: Iterable[str] | None = None, overwrite: bool = False,
                 inputs: Iterable = (), label: str = ""):
        from .bag.writer import BagWriter
        from .output import BAG_FILES, PARTIAL_SUFFIX, OutputError, prepare_output
        self.path = Path(path)
        self.topics = None if topics is None else set(topics)
        partial = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        if partial.exists() and not overwrite:
            raise OutputError(f"{partial} exists: an unfinished recording into {self.path} (remove it, or "
                              "give overwrite)")
        if partial.exists():
            import shutil
            shutil.rmtree(partial)
        self._out = prepare_output(self.path, inputs=inputs, overwrite=overwrite, kind="dir",
                                   replace_only=BAG_FILES, label=label, tmp=partial)
        self.writer = BagWriter(partial, custom_data={"recorded_by": "roller_twin loop"},
                                file_name=f"{self.path.name}_0.mcap")
        self.writer.metadata.made_by = "roller_twin loop"
        self._finished = False

    def configure(self, config: LoopConfig) -> None:
        """Called by the loop when it starts: the run's parameters go into the bag's
        ``roller_twin`` metadata record (:class:`~roller_twin.bag.writer.BagWriter`)."""
        self.writer.metadata.parameters = config.parameters_yaml()

    def __call__(self, topic: str, record, receive_ns: int) -> None:
        if self.topics is not None and topic not in self.topics:
            return
        if self._finished:
            from .output import OutputError
            raise OutputError(f"{self.path}: this BagSink is closed already (one BagSink per run)")
        from .bag.convert import serialize
        from .bag.typestore import CLOCK, typestore
        if isinstance(record, ClockTick):
            msgtype = CLOCK
            cls = typestore().types[CLOCK]
            time_cls = typestore().types["builtin_interfaces/msg/Time"]
            sec, nsec = divmod(record.stamp_ns, 1_000_000_000)
            data = bytes(typestore().serialize_cdr(cls(clock=time_cls(sec=sec, nanosec=nsec)), CLOCK))
        elif isinstance(record, Serialized):
            msgtype, data = record.msgtype, record.data
        else:
            msgtype, data = serialize(record)
        if topic not in self.writer.topics:
            self.writer.add_topic(topic, msgtype)
        self.writer.write(topic, receive_ns, data)

    def close(self) -> Path:
        """Finish the bag and move it into place; returns its path (again if already closed)."""
        if not self._finished:
            self._finished = True
            try:
                self.writer.close()
            except BaseException:
                self._out.discard()
                raise
            self._out.commit()   # a failed rename removes DIR.partial itself
        return self.path

    def discard(self) -> None:
        """Drop the unfinished bag (``DIR.partial``); nothing after :meth:`close`."""
        if not self._finished:
            self._finished = True
            self.writer.close()
            self._out.discard()

    def __enter__(self) -> "BagSink":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
        else:
            self.discard()
