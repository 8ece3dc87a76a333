"""ROS 2 node ``estimator``: /roller/vibration -> /roller/soil_stiffness (+ /diagnostics).

A thin shell over :class:`roller_twin.estimation.estimator.SoilStiffnessEstimator`: each
RollerVibration message is converted (bit for bit) and processed; every completed cycle's
estimate is published at once. Parameters: the estimator's ``ESTIMATOR_PARAMS``, the machine
constants as ``machine.*`` and ``diagnostics_period`` / ``input_depth``; read-only (restart to
change). /diagnostics: input message and sample rates, gaps and lost samples (first_index
jumps), input latency (receipt - time of the block's last sample), estimate latency (publish -
end of the analysed cycle) p50/p99/max, processing time per message, estimator counters.

Executor: EventsExecutor by default — the node does nothing but react to a 2 kHz stream, where
it costs about a third of the SingleThreadedExecutor's CPU (its spin calls get timeouts).
"""
from __future__ import annotations

import argparse
import sys
import time

from rclpy.node import Node

from ..estimation.estimator import SoilStiffnessEstimator
from ..topics import NODE_TOPICS
from .common import declare_params, event_qos, node_parser, publisher, sensor_qos, spin_main, subscription
from .convert import estimate_to_msg, vibration_from_msg
from ..closed_loop.node_params import ESTIMATOR_NODE_PARAMS, estimator_core
from .stats import ERROR, OK, WARN, IndexTracker, Window, diagnostic_array

__all__ = ["EstimatorNode", "ESTIMATOR_NODE_PARAMS", "main"]


class EstimatorNode(Node):
    """Soil stiffness estimator node (see module docstring)."""

    def __init__(self, context=None, defaults: dict | None = None, name: str = "estimator",
                 known: tuple = (), **kwargs):
        super().__init__(name, context=context, **kwargs)
        self.values = declare_params(self, ESTIMATOR_NODE_PARAMS, defaults, read_only=True, known=known)
        self.estimator = SoilStiffnessEstimator.from_params(estimator_core(self.values))
        from diagnostic_msgs.msg import DiagnosticArray
        from roller_twin_msgs.msg import RollerVibration, SoilStiffness
        self.pub = publisher(self, SoilStiffness, NODE_TOPICS["estimate"], event_qos(100))
        self.diag_pub = publisher(self, DiagnosticArray, NODE_TOPICS["diagnostics"], event_qos(10))
        self.sub = subscription(self, RollerVibration, NODE_TOPICS["vibration"], self._on_vibration,
                                            sensor_qos(self.values["input_depth"], self.values["sensor_reliability"]))
        self.diag_timer = self.create_timer(self.values["diagnostics_period"], self._on_diagnostics)
        self.index = IndexTracker()
        self.input_latency = Window()
        self.estimate_latency = Window()
        self.processing = Window()
        self.published = 0
        self._window_start = (time.monotonic(), 0, 0)  # (t, messages, samples)
        self._last_input_wall = None
        #: optional hook for tests/benchmarks: called with each published StiffnessEstimate
        self.on_estimate = None

    def _on_vibration(self, msg) -> None:
        t0 = time.perf_counter()
        now_ns = self.get_clock().now().nanoseconds
        block = vibration_from_msg(msg)
        n = len(block)
        self.index.add(block.first_index, n)
        self._last_input_wall = time.monotonic()
        if n and block.sample_rate > 0 and now_ns:
            self.input_latency.add((now_ns - block.stamp_ns) * 1e-9 - (n - 1) / block.sample_rate)
        estimates = self.estimator.process(block)
        for est in estimates:
            self.pub.publish(estimate_to_msg(est))
            self.published += 1
            if now_ns:
                self.estimate_latency.add(self.get_clock().now().nanoseconds * 1e-9 - est.stamp_ns * 1e-9)
            if self.on_estimate is not None:
                self.on_estimate(est)
        self.processing.add(time.perf_counter() - t0)

    def diagnostics(self) -> tuple[int, str, dict]:
        """(level, message, values) of the current state."""
        t, m0, s0 = self._window_start
        now = time.monotonic()
        dt = max(now - t, 1e-9)
        values = {"input_message_rate": (self.index.messages - m0) / dt,
                  "input_sample_rate": (self.index.samples - s0) / dt,
                  "messages_in": self.index.messages, "samples_in": self.index.samples,
                  "gaps": self.index.gaps, "lost_samples": self.index.lost,
                  "index_restarts": self.index.restarts, "estimates_published": self.published}
        values.update(self.input_latency.summary("input_latency", 1e3, "_ms"))
        values.update(self.estimate_latency.summary("estimate_latency", 1e3, "_ms"))
        values.update(self.estimate_latency.summary_all("estimate_latency", 1e3, "_ms"))
        values.update(self.processing.summary("processing", 1e3, "_ms"))
        values.update({f"estimator_{k}": v for k, v in self.estimator.stats.items()})
        self._window_start = (now, self.index.messages, self.index.samples)
        if self._last_input_wall is None or now - self._last_input_wall > 2 * self.values["diagnostics_period"]:
            return ERROR, "no vibration input", values
        if self.index.gaps:
            return WARN, f"{self.index.lost} samples lost in {self.index.gaps} gaps", values
        return OK, "ok", values

    def _on_diagnostics(self) -> None:
        level, message, values = self.diagnostics()
        self.diag_pub.publish(diagnostic_array(self.get_clock().now().to_msg(),
                                               f"{self.get_name()}: soil stiffness", level, message, values))


def build_parser(prog: str = "estimator") -> argparse.ArgumentParser:
    return node_parser(prog, "roller_twin soil stiffness estimator node (parameters via --ros-args -p NAME:=VALUE / "
                       "--params-file FILE)", executor="events")


def main(argv=None) -> int:
    return spin_main("estimator", argv, build_parser(), EstimatorNode)


if __name__ == "__main__":
    sys.exit(main())
