"""``twin``: simulator, estimator and controller in one process on one executor.

The quickest way to run the closed loop. Parameters: as for the three nodes (node names
``simulator``, ``estimator``, ``controller``; a parameter file may hold one section per node;
``-p`` applies to all three, so every name must belong to at least one of them). With
``clock:=sim_time`` the estimator and controller get ``use_sim_time`` automatically.
``--record DIR`` records the run (``--overwrite``: replace an earlier bag there); ``--live``
serves what it records on a Foxglove WebSocket server (:mod:`roller_twin.live`; ``--pace``: the
simulator's ``sim_time.real_time_factor``, 1 = real time by default with ``--live``). The process
ends when the simulator's ``duration`` is over (0: runs until Ctrl-C).

Executor: one SingleThreadedExecutor by default (timers stay regular on simulated time);
``--executor events`` is available. The simulator's loop drives it: it drains every pending
callback (estimator on each vibration message, controller on each estimate) once per chunk.
"""
from __future__ import annotations

import argparse
import sys
import time

from rclpy.parameter import Parameter

from .common import TWIN_TOPICS, make_executor, node_parser, record_target, refuse_if_busy, run_main
from .controller import ControllerNode
from .estimator import EstimatorNode
from ..closed_loop.node_params import TWIN_NAMES
from ..topics import record_topics
from .simulator import SimulatorNode, recording

__all__ = ["Twin", "main", "ALL_NAMES"]

ALL_NAMES = TWIN_NAMES


class Twin:
    """The three nodes on one executor in ``context``; ``run()`` until the simulation ends.

    ``simulator``, ``estimator``, ``controller``: per-node default overrides (dicts); ``pace``:
    the simulator's ``sim_time.real_time_factor``, over any parameter (None: as given)."""

    def __init__(self, context=None, simulator: dict | None = None, estimator: dict | None = None,
                 controller: dict | None = None, executor: str = "single", with_controller: bool = True,
                 pace: float | None = None):
        self.context = context
        paced = None if pace is None else [Parameter("sim_time.real_time_factor", Parameter.Type.DOUBLE, float(pace))]
        self.simulator = SimulatorNode(context=context, defaults=simulator, known=ALL_NAMES,
                                       parameter_overrides=paced)
        overrides = [Parameter("use_sim_time", Parameter.Type.BOOL, True)] if self.simulator.sim_time else None
        self.estimator = EstimatorNode(context=context, defaults=estimator, known=ALL_NAMES,
                                       parameter_overrides=overrides)
        # the controller's time base: simulated time 0 (clock_start), as in roller_twin.loop
        origin = self.simulator.start_time_ns if self.simulator.sim_time else None
        self.controller = (ControllerNode(context=context, defaults=controller, known=ALL_NAMES,
                                          parameter_overrides=overrides, time_origin_ns=origin)
                           if with_controller else None)
        self.executor = make_executor(executor, context)
        for node in self.nodes:
            self.executor.add_node(node)

    @property
    def nodes(self):
        return [n for n in (self.simulator, self.estimator, self.controller) if n is not None]

    def progress(self) -> int:
        """Callbacks done so far by the three nodes (the simulator drains until it stops)."""
        n = self.simulator.work + self.estimator.index.messages
        if self.controller is not None:
            n += self.controller.published
        return n

    def run(self, finish_timeout: float = 10.0) -> None:
        """Simulate until the simulator's ``duration``; then let the estimator and controller
        finish the messages still queued (the estimator may trail the simulator, most of all in
        real time with one message per sample), for at most ``finish_timeout`` s of wall time."""
        self.simulator.run(self.executor, self.progress)
        self.finish(finish_timeout)

    def finish(self, timeout: float = 10.0) -> None:
        """Spin until the estimator has taken every sample the simulator published (or timeout)."""
        deadline = time.monotonic() + timeout
        published = self.simulator.samples
        while (self.context is None or self.context.ok()) and time.monotonic() < deadline:
            if self.estimator.index.samples >= published:
                break
            self.executor.spin_once(timeout_sec=0.01)
        # the estimates of the last samples reach the controller (and any recorder) too
        end = time.monotonic() + 0.2
        while (self.context is None or self.context.ok()) and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def refuse_if_busy(self, wait: float = 1.0) -> None:
        """DomainBusy (one line naming ROS_DOMAIN_ID) if another process publishes this twin's
        topics (same names: same domain and namespace); call before :meth:`run`."""
        own = [(n.get_name(), n.get_namespace()) for n in self.nodes]
        refuse_if_busy(self.simulator, TWIN_TOPICS, own, wait)

    def destroy(self) -> None:
        for node in self.nodes:
            node.destroy_node()


def build_parser(prog: str = "twin") -> argparse.ArgumentParser:
    from ..live.server import add_live_arguments
    p = node_parser(prog, "roller_twin closed loop in one process: simulator, estimator, controller "
                    "(parameters via --ros-args -p / --params-file)", record=True)
    add_live_arguments(p)
    return p


def main(argv=None) -> int:
    def body(args, context):
        from ..live import LiveView, attach_twin, options_from_args, twin_types
        options = options_from_args(args)   # None without --live
        target = record_target(args)
        twin = Twin(context=context, executor=args.executor, pace=options and options.pace)
        try:
            twin.refuse_if_busy()
            own = twin_types(fix=twin.simulator.sim.site is not None) if twin.estimator.get_namespace() == "/" else {}
            live = LiveView(options, "twin", sim_time=twin.simulator.sim_time, advertise=own) if options else None
        except BaseException:
            twin.destroy()
            raise
        # the estimator's clock is simulated time in sim_time mode (use_sim_time), wall otherwise
        topics = record_topics(twin.simulator.sim_time)
        try:
            with recording(twin.estimator, target, topics, overwrite=args.overwrite), \
                    attach_twin(live, twin, topics):
                twin.run()
        finally:
            twin.destroy()
            if live is not None:
                live.close()
        return 0

    return run_main("twin", argv, build_parser(), body)


if __name__ == "__main__":
    sys.exit(main())
