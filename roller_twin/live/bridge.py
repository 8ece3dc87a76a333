"""The bridge core: raw ROS 2 subscriptions forwarded to a :class:`~.server.LiveServer`.

:class:`LiveBridge` (what ``foxglove_bridge`` does, in Python for the venv) puts a node of its
own on an rclpy context and subscribes with ``raw=True`` to the topics of the graph — all, or
the given ones — picking up new ones as they appear (a graph check every
``discovery_period`` s). Each topic is advertised with its message type and a ``ros2msg``
definition (``definition(msgtype)``: by default the installed interface packages',
:func:`.definitions.ros2msg_definition`; the twin's live view passes the bags' own,
:func:`roller_twin.bag.typestore.message_definition`) and each message's CDR bytes are
logged unchanged with its receive time: ``clock``'s time when the message is taken (the
twin's live view passes its node's clock: simulated time, as its recorder stamps the bag).

A topic whose type cannot be imported here, or has no definition, is skipped with one warning
line. The subscription QoS follows the publishers (best effort if any publisher is, else
reliable; transient local if all are) with a history of ``depth`` messages: when the bridge
falls behind, the oldest queued messages are dropped (never the publishers slowed). On the
client side the server's backlog bounds what waits (:mod:`.server`).

Threading: :meth:`spin` serves in the calling thread until the context shuts down;
:meth:`start` does it in a thread of its own (``close()`` stops it). Each wake-up takes every
queued message of every subscription (no wait per message), as the bag recorder does.
"""
from __future__ import annotations

import struct
import sys
import threading
import time
from typing import Callable, Iterable

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..nodes.common import drain_subscriptions, message_class
from ..topics import MSGTYPES
from .definitions import ros2msg_definition
from .server import LiveServer

__all__ = ["LiveBridge", "DEPTH", "clock_ns"]

DEPTH = 500            # messages queued per subscription before the oldest is dropped
CLOCK_TYPE = MSGTYPES["clock"]


def clock_ns(data: bytes) -> int | None:
    """The time (ns) a serialized rosgraph_msgs/Clock carries (None if too short)."""
    if len(data) < 12:
        return None
    endian = "<" if data[1] & 1 else ">"
    sec, nsec = struct.unpack_from(endian + "iI", data, 4)
    return sec * 1_000_000_000 + nsec


def _policy(value) -> str:
    return getattr(value, "name", str(value)).lower()


def _warn(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


class LiveBridge:
    """Forward ``topics`` (None: every topic of the graph) of ``context`` to ``server``."""

    def __init__(self, server: LiveServer, context, topics: Iterable[str] | None = None, *,
                 definition: Callable[[str], str] = ros2msg_definition, clock=None,
                 known_types: dict[str, str] | None = None, observers: Iterable[Callable] = (),
                 discovery_period: float = 0.5, depth: int = DEPTH, name: str = "roller_twin_live",
                 namespace: str | None = None, warn: Callable[[str], None] = _warn):
        self.server = server
        self.node = Node(name, context=context, namespace=namespace)
        self.topics = None if topics is None else [self.node.resolve_topic_name(t) for t in topics]
        self.definition = definition
        self.clock = clock or self.node.get_clock()
        self.known_types = dict(known_types or {})
        self.observers = list(observers)
        self.depth = int(depth)
        self.warn = warn
        self.subs: dict[str, tuple] = {}          # topic -> (subscription, channel, is a Clock)
        self.skipped: dict[str, str] = {}
        self.forwarded = 0
        self.last_ns = 0                          # latest receive time (ns)
        self._stop = threading.Event()
        self._thread = None
        self._lock = threading.Lock()
        self._timer = self.node.create_timer(discovery_period, self.discover)
        self.discover()
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self.node)

    # ------------------------------------------------------------------ topics
    def discover(self) -> None:
        """Subscribe to the wanted topics that are on the graph (or have known types) now."""
        if self._stop.is_set():
            return
        graph = dict(self.node.get_topic_names_and_types())
        wanted = self.topics if self.topics is not None else list(graph)
        for topic in wanted:
            if topic in self.subs or topic in self.skipped:
                continue
            types = graph.get(topic) or ([self.known_types[topic]] if topic in self.known_types else [])
            if types:
                self._subscribe(topic, types[0])

    def _qos(self, topic: str) -> QoSProfile:
        infos = self.node.get_publishers_info_by_topic(topic)
        best_effort = any(_policy(i.qos_profile.reliability) == "best_effort" for i in infos)
        latched = bool(infos) and all(_policy(i.qos_profile.durability) == "transient_local" for i in infos)
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.depth,
                          reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)

    def _subscribe(self, topic: str, msgtype: str) -> None:
        try:
            cls = message_class(msgtype)
            definition = self.definition(msgtype)
        except (ValueError, LookupError, OSError) as exc:
            self.skipped[topic] = str(exc)
            self.warn(f"live view: not serving {topic} ({msgtype}): {exc}")
            return
        channel = self.server.channel(topic, msgtype, definition)
        sub = self.node.create_subscription(cls, topic, lambda data, t=topic: self._forward(t, data),
                                            self._qos(topic), raw=True)
        self.subs[topic] = (sub, channel, msgtype == CLOCK_TYPE)

    # ------------------------------------------------------------------ data
    def _stamp(self) -> int:
        ns = self.clock.now().nanoseconds
        if ns > 0:
            self.last_ns = max(self.last_ns, ns)
        return self.last_ns if ns <= 0 else ns

    def _forward(self, topic: str, data: bytes) -> None:
        stamp = self._stamp()
        _, channel, is_clock = self.subs[topic]
        if is_clock:
            t = clock_ns(data)
            if t is not None:
                self.server.broadcast_time(t)
                stamp = stamp or t
        channel.log(data, log_time=stamp)
        self.forwarded += 1
        for obs in self.observers:
            obs(topic, data, stamp)

    def _drain(self) -> int:
        return drain_subscriptions([(topic, sub) for topic, (sub, _, _) in self.subs.items()], self._forward)

    # ------------------------------------------------------------------ running
    def spin_once(self, timeout: float = 0.05) -> None:
        with self._lock:
            self._executor.spin_once(timeout_sec=timeout)
            self._drain()

    def spin(self, until: Callable[[], bool] | None = None) -> None:
        """Serve until the context shuts down, :meth:`close`, or ``until()``."""
        context = self.node.context
        while context.ok() and not self._stop.is_set() and not (until and until()):
            try:
                self.spin_once()
            except Exception:  # noqa: BLE001 - context shut down under us
                if not context.ok() or self._stop.is_set():
                    break
                raise

    def start(self) -> "LiveBridge":
        """Serve in a thread of its own."""
        self._thread = threading.Thread(target=self.spin, name="live_bridge", daemon=True)
        self._thread.start()
        return self

    def wait_idle(self, quiet: float = 0.3, timeout: float = 5.0) -> None:
        """Wait until no message has come for ``quiet`` s (at most ``timeout`` s)."""
        end = time.monotonic() + timeout
        last, t_last = self.forwarded, time.monotonic()
        while time.monotonic() < end:
            time.sleep(0.02)
            if self.forwarded != last:
                last, t_last = self.forwarded, time.monotonic()
            elif time.monotonic() - t_last >= quiet:
                break

    def close(self) -> None:
        """Stop serving and destroy the node (the server stays: its owner stops it)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        try:
            self._executor.shutdown(timeout_sec=0.5)
        except Exception:  # noqa: BLE001 - context already shut down
            pass
        try:
            self.node.destroy_node()
        except Exception:  # noqa: BLE001
            pass
