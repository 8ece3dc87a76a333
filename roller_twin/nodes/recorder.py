"""ROS 2 recorder: subscribe raw to topics and write a rosbag2 MCAP bag (like `ros2 bag record`).

:class:`BagRecorder` attaches to any node (the simulator's ``--record DIR`` uses it): each topic
is subscribed with ``raw=True``, so the CDR bytes the publisher sent are written unchanged,
stamped with the node clock's receive time (simulated time under ``use_sim_time``). Topic
types come from the graph (or are known for the twin's own topics); topics that appear later
are picked up by a periodic graph check. The subscription QoS follows the publishers (reliable
unless a publisher is best effort; transient-local if all are), and the publishers' offered
QoS is stored in the bag. Data is flushed to disk at least every ``flush_period`` s (a timer),
so a SIGKILL loses at most that much; ``close()`` finishes the bag. SIGTERM is turned into a
KeyboardInterrupt (as SIGINT is) when it has its default action, so the ``finally`` of the
process's main closes the bag on both. A bag left unfinished is rebuilt with
``roller-twin recover DIR``.
"""
from __future__ import annotations

import argparse
import importlib
import sys
import threading
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bag.typestore import typestore
from ..bag.writer import BagWriter, Qos
from .common import TOPICS, run_in_own_context, run_main

__all__ = ["BagRecorder", "main", "KNOWN_TYPES", "message_class", "install_sigterm_handler"]

KNOWN_TYPES = {
    TOPICS["vibration"]: "roller_twin_msgs/msg/RollerVibration",
    TOPICS["truth"]: "roller_twin_msgs/msg/TwinTruth",
    TOPICS["command"]: "roller_twin_msgs/msg/ExcitationCommand",
    TOPICS["estimate"]: "roller_twin_msgs/msg/SoilStiffness",
    TOPICS["diagnostics"]: "diagnostic_msgs/msg/DiagnosticArray",
    TOPICS["clock"]: "rosgraph_msgs/msg/Clock",
}
DEFAULT_TOPICS = tuple(KNOWN_TYPES)


def message_class(msgtype: str):
    """The rclpy message class of 'pkg/msg/Type' (ValueError if it cannot be imported)."""
    try:
        pkg, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ValueError, ImportError, AttributeError):
        raise ValueError(f"message type {msgtype} is not available in this Python environment") from None


def _policy_name(value) -> str:
    return getattr(value, "name", str(value)).lower()


class BagRecorder:
    """Record ``topics`` (None: every topic seen) into ``out_dir``, alongside ``node``.

    The subscriptions live on a node of the recorder's own (same context as ``node``) served by
    its own executor thread, which takes every queued message at each wake-up: recording does not
    depend on how often the host process spins, and nothing queued is lost at ``close()``.
    Receive stamps come from ``node``'s clock (simulated time if the host uses it).
    """

    def __init__(self, node: Node, out_dir: str, topics=DEFAULT_TOPICS, *, flush_period: float = 1.0,
                 discovery_period: float = 0.5, compression: str = "zstd", overwrite: bool = False,
                 depth: int = 10000):
        from rclpy.executors import SingleThreadedExecutor

        self.host = node
        self.topics = None if topics is None else list(dict.fromkeys(topics))
        self.depth = int(depth)
        self.writer = BagWriter(out_dir, compression=compression, flush_period=flush_period,
                                overwrite=overwrite, custom_data={"recorded_by": "roller_twin recorder"})
        self.path = self.writer.path
        self._subs: dict[str, object] = {}
        self._lock = threading.Lock()
        self._closed = False
        self._stop = threading.Event()
        self.skipped: dict[str, str] = {}
        install_sigterm_handler()
        self.node = Node(f"{node.get_name()}_bag_recorder", context=node.context)
        self._timer_flush = self.node.create_timer(flush_period, self._flush)
        self._timer_graph = self.node.create_timer(discovery_period, self._discover)
        self._discover()
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._run, name="bag_recorder", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ subscriptions
    def _discover(self) -> None:
        if self._closed:
            return
        graph = dict(self.node.get_topic_names_and_types())
        wanted = self.topics if self.topics is not None else list(graph)
        for topic in wanted:
            if topic in self._subs or topic in self.skipped:
                continue
            types = graph.get(topic) or ([KNOWN_TYPES[topic]] if topic in KNOWN_TYPES else [])
            if not types:
                continue  # not published yet; checked again later
            self._subscribe(topic, types[0])

    def _qos(self, topic: str):
        """(subscription QoS, offered QoS dicts for metadata) from the publishers of topic."""
        infos = self.node.get_publishers_info_by_topic(topic)
        reliable = all(_policy_name(i.qos_profile.reliability) == "reliable" for i in infos) if infos else True
        latched = bool(infos) and all(_policy_name(i.qos_profile.durability) == "transient_local"
                                      for i in infos)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.depth,
                         reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        offered = [{"history": "keep_last", "depth": int(i.qos_profile.depth or 0),
                    "reliability": _policy_name(i.qos_profile.reliability),
                    "durability": _policy_name(i.qos_profile.durability)} for i in infos]
        return qos, offered

    def _subscribe(self, topic: str, msgtype: str) -> None:
        try:
            cls = message_class(msgtype)
        except ValueError as exc:
            self.skipped[topic] = str(exc)
            self.node.get_logger().warning(f"not recording {topic}: {exc}")
            return
        if msgtype not in typestore().types:
            self.skipped[topic] = f"no message definition for {msgtype}"
            self.node.get_logger().warning(f"not recording {topic}: no message definition for {msgtype}")
            return
        qos, offered = self._qos(topic)
        with self._lock:
            self.writer.add_topic(topic, msgtype, qos=[_full_qos(q) for q in offered] or None)
        self._subs[topic] = self.node.create_subscription(
            cls, topic, lambda data, t=topic: self._on_message(t, data), qos, raw=True)

    def _stamp(self) -> int:
        try:
            stamp = self.host.get_clock().now().nanoseconds
        except Exception:  # noqa: BLE001 - host node destroyed: wall clock
            stamp = 0
        return stamp if stamp > 0 else time.time_ns()   # simulated time not started yet: wall

    def _on_message(self, topic: str, data: bytes) -> None:
        stamp = self._stamp()
        with self._lock:
            if not self._closed:
                self.writer.write(topic, stamp, data)

    def _drain(self) -> int:
        """Take every message queued in the subscriptions (no wait set per message)."""
        n = 0
        for topic, sub in list(self._subs.items()):
            while True:
                try:
                    with sub.handle:
                        info = sub.handle.take_message(sub.msg_type, True)
                except Exception:  # noqa: BLE001 - destroyed / context shut down
                    break
                if info is None:
                    break
                self._on_message(topic, info[0])
                n += 1
        return n

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self._executor.spin_once(timeout_sec=0.05)
                self._drain()
            except Exception:  # noqa: BLE001 - context shut down: close() drains what is left
                if self._stop.wait(0.05):
                    break
                if not self.node.context.ok():
                    break

    def _flush(self) -> None:
        with self._lock:
            if not self._closed:
                self.writer.maybe_flush()

    # ------------------------------------------------------------------ closing
    @property
    def message_count(self) -> int:
        return self.writer.message_count

    def wait_idle(self, quiet: float = 0.3, timeout: float = 5.0) -> int:
        """Wait (sleeping, so the recording thread runs) until no message has arrived for
        ``quiet`` s, at most ``timeout`` s; returns the messages written. For the end of a run,
        before :meth:`close`: what the publishers sent last is still on its way."""
        end = time.monotonic() + timeout
        last, t_last = self.message_count, time.monotonic()
        while time.monotonic() < end and not self._closed:
            time.sleep(0.02)
            count = self.message_count
            if count != last:
                last, t_last = count, time.monotonic()
            elif time.monotonic() - t_last >= quiet:
                break
        return last

    def close(self) -> None:
        """Record what is still queued, then finish the bag (metadata.yaml, MCAP summary).
        Idempotent."""
        if self._closed:
            return
        self._stop.set()
        self._thread.join(2.0)
        self._drain()
        with self._lock:
            self._closed = True
            self.writer.close()
        try:
            self._executor.shutdown(timeout_sec=0.5)
        except Exception:  # noqa: BLE001
            pass
        try:
            self.node.destroy_node()
        except Exception:  # noqa: BLE001 - context already shut down
            pass


def _full_qos(q: dict) -> dict:
    return Qos(reliability=q["reliability"], durability=q["durability"], depth=q["depth"]).as_dict()


def _sigterm_as_interrupt(*_):
    raise KeyboardInterrupt


def install_sigterm_handler() -> bool:
    """Make SIGTERM raise KeyboardInterrupt in the main thread (as Ctrl-C does), so the
    ``finally`` blocks of a node's main close the bag. Only if SIGTERM has its default action."""
    import signal
    if threading.current_thread() is not threading.main_thread():
        return False
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        return False
    signal.signal(signal.SIGTERM, _sigterm_as_interrupt)
    return True


def build_parser(prog: str = "recorder") -> argparse.ArgumentParser:
    from ..cli.record import add_arguments
    p = argparse.ArgumentParser(prog=prog, description="record roller_twin topics into a rosbag2 MCAP bag "
                                "(closed cleanly on Ctrl-C/SIGTERM; an unfinished bag is rebuilt with "
                                "`roller-twin recover DIR`)")
    add_arguments(p)
    return p


def _record(args, context) -> int:
    if args.flush_period <= 0:
        raise ValueError("--flush-period must be > 0")
    node = Node("recorder", context=context)
    topics = None if args.all else (args.topics or list(DEFAULT_TOPICS))
    recorder = BagRecorder(node, args.output, topics, flush_period=args.flush_period,
                           compression=args.compression, overwrite=args.overwrite)
    print(f"recorder: recording into {recorder.path} (Ctrl-C to stop)", file=sys.stderr, flush=True)
    end = time.monotonic() + args.duration if args.duration > 0 else None
    try:
        while context.ok() and (end is None or time.monotonic() < end):
            time.sleep(0.05)
    finally:
        recorder.close()
        print(f"recorder: wrote {recorder.message_count} messages to {recorder.path}", file=sys.stderr,
              flush=True)
        node.destroy_node()
    return 0


def record_from_args(args) -> int:
    """Run the recorder for parsed `roller-twin record` arguments (own rclpy context)."""
    return run_in_own_context(_record, args)


def main(argv=None) -> int:
    return run_main("recorder", argv, build_parser(), _record)


if __name__ == "__main__":
    sys.exit(main())
