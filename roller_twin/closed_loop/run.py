"""One closed-loop run with either engine: the one place that owns a run of the twin — its
context, the loop or the ROS twin, the progress, the recording and the live view — for
``roller-twin demo``, ``roller-twin site`` and ``roller-twin study`` alike.

:func:`run_closed_loop` takes a validated :class:`~.config.LoopConfig` and runs it

- ``engine="loop"``: in-process without ROS (:class:`~.loop.ClosedLoop`; no rclpy import),
  recorded by a :class:`~.sinks.BagSink`, extra ``on_message`` sinks fed too;
- ``engine="ros"``: the ROS twin's three nodes on one executor (:class:`roller_twin.nodes.twin.Twin`,
  in ``context`` or a context of its own on ROS_DOMAIN_ID, shut down at the end), recorded by
  the bag recorder; it refuses (:class:`~roller_twin.nodes.common.DomainBusy`) a domain where
  another process already publishes the twin's topics.

Both run in simulated time (the ROS simulator's ``clock`` is set to ``sim_time``), record the
same topics (:func:`roller_twin.topics.record_topics`: every topic the twin publishes, and
/clock) into ``record`` (a bag directory, written as ``DIR.partial`` and renamed when closed,
an existing bag replaced only with ``overwrite``; discarded if the run fails), report
``progress(simulated_s, total_s, wall_s)`` every ``progress_period`` wall seconds (``wall_s``:
since the simulation loop started) and are served by ``live`` (a
:class:`roller_twin.live.LiveView`, paced at its ``pace``) when given.
"""
from __future__ import annotations

import threading
import time
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Iterable

from ..topics import record_topics

if TYPE_CHECKING:
    from .config import LoopConfig

__all__ = ["ENGINES", "RunResult", "run_closed_loop"]

ENGINES = ("loop", "ros")

Progress = Callable[[float, float, float], None]


@dataclass
class RunResult:
    """What one run did (both engines). ``loop_wall_s``: wall time of the simulation loop (what
    the simulator's real-time factor is computed on); ``run_wall_s``: of the whole run, start-up
    and closing the recording included."""

    engine: str
    sim_s: float
    loop_wall_s: float
    run_wall_s: float
    messages: int            # vibration messages published
    samples: int
    commands: int            # commands the simulator applied
    site: object = None      # the simulator's :class:`~roller_twin.model.site.Site` (site scenarios)
    loop: object = None      # the loop engine's :class:`~.loop.LoopResult`

    @property
    def realtime_factor(self) -> float:
        return self.sim_s / self.loop_wall_s if self.loop_wall_s > 0 else float("inf")


def run_closed_loop(config: LoopConfig, *, engine: str = "loop", record: str | Path | None = None,
                    overwrite: bool = False, progress: Progress | None = None, progress_period: float = 2.0,
                    live=None, on_message: Iterable[Callable] = (), context=None) -> RunResult:
    """Run ``config`` to its end with ``engine`` (module docstring); returns its :class:`RunResult`.

    ``on_message``: more sinks of the loop's messages (``engine="loop"`` only: the ROS twin's
    messages are on the ROS graph); ``context``: an initialised rclpy Context for ``"ros"`` (the
    loop engine uses no ROS and ignores it)."""
    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}: must be one of {', '.join(ENGINES)}")
    t0 = time.perf_counter()
    if engine == "loop":
        result = _run_loop(config, record, overwrite, progress, progress_period, live, list(on_message))
    else:
        if tuple(on_message):
            raise ValueError("on_message: the loop engine's (the ros engine's messages are on the ROS graph)")
        result = _run_ros(config, record, overwrite, progress, progress_period, live, context)
    result.run_wall_s = time.perf_counter() - t0
    return result


def _run_loop(config, record, overwrite, progress, progress_period, live, sinks) -> RunResult:
    """The loop in-process, recorded by a BagSink (closed when the run ends, discarded if it fails)."""
    from .loop import ClosedLoop
    from .sinks import BagSink

    bag = BagSink(record, topics=record_topics(node_names=False), overwrite=overwrite) if record else None
    with bag if bag is not None else nullcontext():
        loop = ClosedLoop(config, sinks + ([bag] if bag is not None else []))
        with _attach(live, "loop", loop):
            t0 = time.perf_counter()
            report = None if progress is None else (
                lambda done, total: progress(done, total, time.perf_counter() - t0))
            res = loop.run(progress=report, progress_period=progress_period)
    return RunResult("loop", res.sim_s, max(res.wall_s, 1e-9), 0.0, res.messages, res.samples,
                     res.commands_applied, site=loop.simulator.site, loop=res)


def _run_ros(config, record, overwrite, progress, progress_period, live, context) -> RunResult:
    """The ROS twin's nodes on one executor in ``context`` (None: one of our own), recorded by
    the bag recorder on the estimator's node (its clock is simulated time)."""
    import rclpy

    from ..nodes.simulator import recording
    from ..nodes.twin import Twin

    own_context = context is None
    if own_context:
        context = rclpy.Context()
        rclpy.init(context=context, args=[])
    try:
        twin = Twin(context=context, simulator={**config.simulator, "clock": "sim_time"},
                    estimator=config.estimator, controller=config.controller,
                    with_controller=config.controller is not None, pace=None if live is None else live.pace)
        try:
            twin.refuse_if_busy(wait=1.5)   # another demo/twin on this ROS domain: refuse, one line
            node = twin.simulator
            topics = record_topics()
            with _ticker(node, progress, progress_period), recording(twin.estimator, record, topics, overwrite), \
                    _attach(live, "twin", twin, topics):
                twin.run()
            wall = max((node.wall_end or time.monotonic()) - (node.wall_start or time.monotonic()), 1e-9)
            return RunResult("ros", node.sim.time, wall, 0.0, node.messages, node.samples, node.commands,
                             site=node.sim.site)
        finally:
            twin.destroy()
    finally:
        if own_context and context.ok():
            rclpy.shutdown(context=context)


def _attach(live, kind: str, *args):
    """``live.loop(loop)`` / ``live.twin(twin, topics)`` (:class:`roller_twin.live.LiveView`), or nothing."""
    if live is None:
        return nullcontext()
    return live.loop(*args) if kind == "loop" else live.twin(*args)


@contextmanager
def _ticker(node, progress: Progress | None, period: float):
    """``progress`` from a thread every ``period`` s while the ROS simulator ``node`` runs (real
    time as the simulator counts it: from the start of its loop)."""
    if progress is None:
        yield
        return
    stop = threading.Event()
    total = node.max_samples / node.fs if node.max_samples else 0.0

    def tick():
        while not stop.wait(period):
            start = node.wall_start
            progress(node.sim.time, total, time.monotonic() - start if start else 0.0)

    thread = threading.Thread(target=tick, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
