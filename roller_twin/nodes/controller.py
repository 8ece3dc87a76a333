"""ROS 2 node ``controller``: /roller/soil_stiffness -> /roller/excitation_command.

A thin shell over :class:`roller_twin.control.ExcitationController`: every estimate is fed to
it and the resulting command published at once; a timer (``command_rate``) feeds the passage of
time (staleness, slews) and republishes. The node clock is used (``use_sim_time`` follows
/clock); while simulated time has not started (t = 0) nothing is published. The controller
computes on seconds since a time origin (``time_origin_ns``: the simulator's ``clock_start`` in
the one-process twin; else the first time the node reads, rounded down to a whole second), never
on float seconds since 1970 (which lose the last bits at 1.7e9 s): its results do not depend on
the calendar epoch. Its timer makes no update before one period after the origin (after the
jump of simulated time to ``clock_start`` an rcl timer fires at once). Parameters are
``roller_twin.control.CONTROLLER_PARAMS`` (+ ``diagnostics_period``) and may be changed at run
time (``ros2 param set``): the new set is validated as a whole and applied bumplessly.
/diagnostics carries mode (normal/hold/fallback), reason, command and counters.

Executor: SingleThreadedExecutor by default — a 30 Hz estimate stream costs little CPU and
its timers stay regular on simulated time (measured: the EventsExecutor skips sim-time timer
periods).
"""
from __future__ import annotations

import argparse
import sys

from rclpy.node import Node

from ..control import ControllerConfig, ExcitationController
from ..streams import ExcitationCommand
from ..topics import NODE_TOPICS
from .common import declare_params, event_qos, node_parser, params_callback, publisher, spin_main, subscription
from .convert import command_to_msg, estimate_from_msg
from ..closed_loop.node_params import CONTROLLER_NODE_PARAMS, controller_core
from .stats import ERROR, OK, WARN, Window, diagnostic_array

__all__ = ["ControllerNode", "CONTROLLER_NODE_PARAMS", "main"]

_LEVEL = {"normal": OK, "hold": WARN, "fallback": ERROR}


class ControllerNode(Node):
    """Excitation controller node (see module docstring)."""

    def __init__(self, context=None, defaults: dict | None = None, name: str = "controller",
                 known: tuple = (), time_origin_ns: int | None = None, **kwargs):
        super().__init__(name, context=context, **kwargs)
        self.origin_ns = time_origin_ns     # None: the first time read, to a whole second
        self.values = declare_params(self, CONTROLLER_NODE_PARAMS, defaults, known=known)
        self.controller = ExcitationController(ControllerConfig.from_params(controller_core(self.values)))
        self.add_on_set_parameters_callback(params_callback(CONTROLLER_NODE_PARAMS, lambda: self.values,
                                                            self._apply))
        from roller_twin_msgs.msg import ExcitationCommand, SoilStiffness
        from diagnostic_msgs.msg import DiagnosticArray
        self.pub = publisher(self, ExcitationCommand, NODE_TOPICS["command"], event_qos(10))
        self.diag_pub = publisher(self, DiagnosticArray, NODE_TOPICS["diagnostics"], event_qos(10))
        self.sub = subscription(self, SoilStiffness, NODE_TOPICS["estimate"], self._on_estimate,
                                            event_qos(100))
        self.timer = self.create_timer(1.0 / self.values["command_rate"], self._on_timer)
        self.diag_timer = self.create_timer(self.values["diagnostics_period"], self._on_diagnostics)
        self.published = 0
        self.estimate_latency = Window()  # s, receipt - estimate stamp (end of analysed cycle)

    def _apply(self, values: dict) -> None:
        cfg = ControllerConfig.from_params(controller_core(values))  # raises ParamError (a ValueError) -> rejected
        self.controller.reconfigure(cfg)
        if values["command_rate"] != self.values["command_rate"]:
            self.timer.timer_period_ns = int(1e9 / values["command_rate"])
        self.values = dict(values)

    def _now_ns(self) -> int | None:
        """ns since the time origin (None: simulated time not started)."""
        ns = self.get_clock().now().nanoseconds
        if ns == 0:
            return None  # simulated time not started
        if self.origin_ns is None:
            self.origin_ns = ns - ns % 1_000_000_000
        return ns - self.origin_ns

    def _publish(self, cmd) -> None:
        cmd = ExcitationCommand(cmd.stamp_ns + self.origin_ns, cmd.frequency, cmd.eccentric_moment)
        self.pub.publish(command_to_msg(cmd))
        self.published += 1

    def _on_estimate(self, msg) -> None:
        rel = self._now_ns()
        if rel is None:
            return
        est = estimate_from_msg(msg)
        est.stamp_ns -= self.origin_ns
        now = rel * 1e-9
        self.estimate_latency.add(now - est.stamp_ns * 1e-9)
        self._publish(self.controller.update(now, est))

    def _on_timer(self) -> None:
        rel = self._now_ns()
        if rel is None or rel < self.timer.timer_period_ns:
            return
        self._publish(self.controller.update(rel * 1e-9))

    def _on_diagnostics(self) -> None:
        d = self.controller.diagnostics()
        d["commands_published"] = self.published
        d.update(self.estimate_latency.summary("estimate_latency", 1e3, "_ms"))
        d.update(self.estimate_latency.summary_all("estimate_latency", 1e3, "_ms"))
        mode = d["mode"]
        message = mode if not d["reason"] else f"{mode}: {d['reason']}"
        self.diag_pub.publish(diagnostic_array(self.get_clock().now().to_msg(), f"{self.get_name()}: excitation",
                                               _LEVEL.get(mode, WARN), message, d))


def build_parser(prog: str = "controller") -> argparse.ArgumentParser:
    return node_parser(prog, "roller_twin excitation controller node (parameters via --ros-args -p NAME:=VALUE / "
                       "--params-file FILE)", executor="single")


def main(argv=None) -> int:
    return spin_main("controller", argv, build_parser(), ControllerNode)


if __name__ == "__main__":
    sys.exit(main())
