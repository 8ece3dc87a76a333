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
from dataclasses import dataclass, fields
from typing import Callable, Iterable, Sequence

from ..control import ControllerConfig, ExcitationController
from ..estimation.estimator import SoilStiffnessEstimator
from ..params import ParamError
from ..streams import ExcitationCommand, StiffnessEstimate
from ..topics import TOPICS
from .config import LoopConfig
from .node_params import controller_core, estimator_core
from .scenario import build_simulator, chunk_samples, clock_ns, message_slices, run_duration, sim_start_ns
from .sinks import BagSink, ClockTick

__all__ = ["ClosedLoop", "LoopResult", "run_loop"]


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

