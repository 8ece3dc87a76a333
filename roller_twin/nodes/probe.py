"""A listening node for tests, benchmarks and notebooks: records the twin's topics as
roller_twin.streams records with their receipt times, and can publish commands or blocks.

``TopicProbe(context, topics=("vibration", "estimate", "command"))`` keeps, per topic key of
:data:`~roller_twin.topics.TOPICS`, a list of ``(receipt_wall_s, receipt_ros_ns, record)``
(``time.monotonic()``; the node clock). ``isolated_domain()`` picks a ROS domain id for a test.
"""
from __future__ import annotations

import os
import random
import threading
import time

from rclpy.node import Node

from ..topics import NODE_TOPICS
from .common import event_qos, sensor_qos, publisher, subscription
from .convert import (command_from_msg, command_to_msg, estimate_from_msg, truth_from_msg,
                      vibration_from_msg, vibration_to_msg)

__all__ = ["TopicProbe", "isolated_domain", "SpinThread"]


def isolated_domain() -> int:
    """A ROS domain id for one test (100..229, from the pid and a random draw), after making
    discovery loopback-only (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless set)."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return 100 + (os.getpid() * 7 + random.randrange(1 << 16)) % 130


def _types():
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from roller_twin_msgs.msg import ExcitationCommand, RollerVibration, SoilStiffness, TwinTruth
    return {"vibration": (RollerVibration, vibration_from_msg, True),
            "truth": (TwinTruth, truth_from_msg, True),
            "estimate": (SoilStiffness, estimate_from_msg, False),
            "command": (ExcitationCommand, command_from_msg, False),
            "diagnostics": (DiagnosticArray, lambda m: m, False),
            "clock": (Clock, lambda m: m.clock.sec * 1_000_000_000 + m.clock.nanosec, False)}


class TopicProbe(Node):
    """Records the given topics (keys of TOPICS); see module docstring."""

    def __init__(self, context=None, topics=("vibration", "estimate", "command"), name: str = "probe",
                 depth: int = 100000, **kwargs):
        super().__init__(name, context=context, **kwargs)
        types = _types()
        self.records: dict[str, list] = {k: [] for k in topics}
        self.lock = threading.Lock()
        self._subs = []
        for key in topics:
            msg_type, convert, sensor = types[key]
            qos = sensor_qos(depth) if sensor else event_qos(1000)
            if key == "clock":
                from rclpy.qos import QoSProfile, ReliabilityPolicy
                qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            self._subs.append(subscription(self, msg_type, NODE_TOPICS[key], self._callback(key, convert), qos))
        from roller_twin_msgs.msg import ExcitationCommand, RollerVibration
        self.command_pub = publisher(self, ExcitationCommand, NODE_TOPICS["command"], event_qos(10))
        self.vibration_pub = publisher(self, RollerVibration, NODE_TOPICS["vibration"], sensor_qos(depth))

    def _callback(self, key, convert):
        store = self.records[key]
        clock = self.get_clock()

        def callback(msg):
            item = (time.monotonic(), clock.now().nanoseconds, convert(msg))
            with self.lock:
                store.append(item)
        return callback

    def get(self, key: str) -> list:
        """The records of ``key`` so far (without receipt times)."""
        with self.lock:
            return [r for _, _, r in self.records[key]]

    def publish_command(self, cmd) -> None:
        self.command_pub.publish(command_to_msg(cmd))

    def publish_block(self, block) -> None:
        self.vibration_pub.publish(vibration_to_msg(block))

    def wait_for(self, predicate, timeout: float, spin=None) -> bool:
        """Poll ``predicate()`` (spinning ``spin()`` if given) until true or ``timeout`` s."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            if spin is not None:
                spin()
            else:
                time.sleep(0.01)
        return bool(predicate())


class SpinThread:
    """Spin an executor in a background thread (spin_once with a timeout) until ``stop()``."""

    def __init__(self, executor):
        self.executor = executor
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        ctx = self.executor.context
        while not self._stop.is_set() and ctx.ok():
            try:
                self.executor.spin_once(timeout_sec=0.02)
            except Exception:  # context shut down under us
                if not ctx.ok():
                    return
                raise

    def stop(self):
        self._stop.set()
        self.thread.join(timeout=5.0)
