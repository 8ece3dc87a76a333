"""ROS 2 recorder: subscribe raw to topics and write a rosbag2 MCAP bag (like `ros2 bag record`).

:class:`BagRecorder` attaches to any node (the simulator's ``--record DIR`` uses it): each topic
is subscribed with ``raw=True``, so the CDR bytes the publisher sent are written unchanged,
stamped with the node clock's receive time (simulated time under ``use_sim_time``). A bag
recorded on simulated time carries simulated-time stamps only, never the wall clock: a ``/clock``
message that arrives before the host has applied any simulated time is stamped with the time it
carries, later messages before the host's clock has started with that time, and messages before
any simulated time at all wait for the first one. Topic
types come from the graph (or are known for the twin's own topics); topics that appear later
are picked up by a periodic graph check. The subscription QoS follows the publishers (reliable
unless a publisher is best effort; transient-local if all are), and the publishers' offered
QoS is stored in the bag. The parameters of every node in the graph (fetched once per node
over its parameter services, asynchronously: the nodes of the twin, a separate simulator,
estimator, controller) go into the bag's ``roller_twin`` metadata record
(:mod:`roller_twin.bag.metadata`), written as soon as a node's arrive (an unfinished recording
keeps them) and again when the bag is closed; a node that does not answer before the end is
missing there. Data is flushed to disk at least every ``flush_period`` s (a timer),
so a SIGKILL loses at most that much; ``close()`` finishes the bag. SIGTERM is turned into a
KeyboardInterrupt (as SIGINT is) when it has its default action, so the ``finally`` of the
process's main closes the bag on both.

Where it writes (:mod:`roller_twin.output`): ``DIR`` is checked first (not replaced without
``overwrite``, only a bag directory is replaced); the recording goes into ``DIR.partial`` and is
renamed to ``DIR`` when it is closed, so ``DIR`` only ever holds a finished bag. A recording
killed (SIGKILL, power loss) stays as ``DIR.partial`` and is rebuilt into ``DIR`` with
``roller-twin recover DIR``. The command line (``roller-twin record``, the ``recorder``
executable) is in :mod:`roller_twin.cli.record`; here :func:`record` takes a
:class:`RecordConfig`.
"""
from __future__ import annotations

import math
import struct
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bag.typestore import typestore
from ..bag.writer import BagWriter, Qos
from ..output import BAG_FILES, PARTIAL_SUFFIX, OutputError, prepare_output
from ..errors import UsageError
from ..signals import install_sigterm_handler
from ..topics import RECORD_DEFAULT, TOPICS, TYPES
from .common import drain_subscriptions, message_class

#: ROS's own parameters of every node: a node with nothing else is not recorded
_BUILTIN_PARAMS = ("use_sim_time", "start_type_description_service")

__all__ = ["BagRecorder", "KNOWN_TYPES", "RecordConfig", "record", "partial_path", "clock_stamp"]

#: the message types of the topics recorded by default (subscribed before a publisher shows them)
KNOWN_TYPES = {name: TYPES[name] for name in RECORD_DEFAULT}
DEFAULT_TOPICS = RECORD_DEFAULT


@dataclass(frozen=True)
class RecordConfig:
    """What to record where (the ``roller-twin record`` / ``recorder`` options, validated)."""

    output: str
    topics: tuple[str, ...] | None = DEFAULT_TOPICS   # None: every topic
    overwrite: bool = False
    flush_period: float = 1.0
    compression: str = "zstd"
    duration: float = 0.0                              # s of wall time; 0: until stopped

    def __post_init__(self):
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration) and self.duration >= 0):
            raise UsageError(f"--duration {self.duration!r}: must be a finite number of seconds >= 0 "
                             "(0 = until Ctrl-C)")
        if not (isinstance(self.flush_period, (int, float)) and math.isfinite(self.flush_period)
                and self.flush_period > 0):
            raise UsageError(f"--flush-period {self.flush_period!r}: must be a finite number of seconds > 0")
        if self.compression not in ("zstd", "lz4", "none"):
            raise UsageError(f"--compression {self.compression!r}: must be zstd, lz4 or none")


def partial_path(out_dir) -> Path:
    """Where a recording into ``out_dir`` lives until it is closed: ``DIR.partial``."""
    p = Path(out_dir)
    return p.with_name(p.name + PARTIAL_SUFFIX)


def clock_stamp(data: bytes) -> int | None:
    """The time (ns) a serialized rosgraph_msgs/Clock carries (None if it does not decode)."""
    if len(data) < 12:
        return None
    endian = "<" if data[1] & 1 else ">"
    sec, nsec = struct.unpack_from(endian + "iI", data, 4)
    return sec * 1_000_000_000 + nsec


class _GraphParameters:
    """The parameters of every node in the graph (but ``skip``), each fetched once over its
    parameter services (ListParameters, then GetParameters) with rclpy's AsyncParameterClient on
    ``node``; ``on_node(fqn)`` is called (in the executor thread of ``node``) when a node's
    values have arrived in :attr:`values` ({fully qualified name: {name: value}})."""

    def __init__(self, node: Node, skip: set[str], on_node):
        self.node, self.skip, self.on_node = node, set(skip), on_node
        self.clients: dict[str, object] = {}
        self.values: dict[str, dict] = {}
        self.pending: set[str] = set()

    def poll(self) -> None:
        """Ask the nodes not asked yet whose parameter services are up."""
        from rclpy.parameter_client import AsyncParameterClient
        for name, ns in self.node.get_node_names_and_namespaces():
            fqn = ns.rstrip("/") + "/" + name
            if fqn in self.skip or fqn in self.values or fqn in self.pending:
                continue
            client = self.clients.get(fqn) or self.clients.setdefault(fqn, AsyncParameterClient(self.node, fqn))
            if not client.services_are_ready():
                continue
            self.pending.add(fqn)
            client.list_parameters().add_done_callback(lambda f, n=fqn: self._listed(n, f))

    def _listed(self, fqn: str, future) -> None:
        try:
            names = list(future.result().result.names)
        except Exception:  # noqa: BLE001 - the node went away: not recorded
            self.pending.discard(fqn)
            return
        self.clients[fqn].get_parameters(names).add_done_callback(lambda f: self._got(fqn, names, f))

    def _got(self, fqn: str, names: list[str], future) -> None:
        from rclpy.parameter import parameter_value_to_python
        self.pending.discard(fqn)
        try:
            values = {n: parameter_value_to_python(v) for n, v in zip(names, future.result().values)}
        except Exception:  # noqa: BLE001 - the node went away: not recorded
            return
        if set(values) - set(_BUILTIN_PARAMS):
            self.values[fqn] = values
            self.on_node(fqn)

    def sections(self) -> dict[str, dict]:
        """{section name (the node's name, with its namespace unless it is the root): values}."""
        return {fqn.lstrip("/") if fqn.count("/") == 1 else fqn: v for fqn, v in sorted(self.values.items())}


def _policy_name(value) -> str:
    return getattr(value, "name", str(value)).lower()


class BagRecorder:
    """Record ``topics`` (None: every topic seen) into ``out_dir``, alongside ``node``.

    The subscriptions live on a node of the recorder's own (same context as ``node``) served by
    its own executor thread, which takes every queued message at each wake-up: recording does not
    depend on how often the host process spins, and nothing queued is lost at ``close()``.
    Receive stamps come from ``node``'s clock (simulated time if the host uses it). Relative topic
    names (the nodes' ``NODE_TOPICS``) are resolved in ``node``'s namespace, so a namespaced twin
    records under the names it publishes (``/roller/...`` in the default namespace).
    """

    def __init__(self, node: Node, out_dir: str, topics=DEFAULT_TOPICS, *, flush_period: float = 1.0,
                 discovery_period: float = 0.5, compression: str = "zstd", overwrite: bool = False,
                 depth: int = 10000):
        from rclpy.executors import SingleThreadedExecutor

        self.host = node
        self.topics = None if topics is None else list(dict.fromkeys(node.resolve_topic_name(t) for t in topics))
        self.depth = int(depth)
        target = Path(out_dir)
        partial = partial_path(target)
        if partial.exists():
            raise OutputError(f"{partial} exists: an unfinished recording into {target}; rebuild it with "
                              f"`roller-twin recover {target}` or remove it")
        self._out = prepare_output(target, overwrite=overwrite, kind="dir", replace_only=BAG_FILES,
                                   tmp=partial)
        self.writer = BagWriter(partial, compression=compression, flush_period=flush_period,
                                custom_data={"recorded_by": "roller_twin recorder"},
                                file_name=f"{target.name}_0.mcap")
        self.writer.metadata.made_by = f"roller_twin recorder ({node.get_fully_qualified_name()})"
        self.path = target            # the finished bag (after close); recording into self.partial
        self.partial = partial
        self._sim_ns = None           # latest simulated time seen (sim-time host)
        self._early: list = []        # messages before simulated time started
        self._subs: dict[str, object] = {}
        self._lock = threading.Lock()
        self._closed = False
        self._stop = threading.Event()
        self.skipped: dict[str, str] = {}
        install_sigterm_handler()
        self.node = Node(f"{node.get_name()}_bag_recorder", context=node.context)
        self.parameters = _GraphParameters(self.node, {self.node.get_fully_qualified_name()}, self._on_parameters)
        self._timer_flush = self.node.create_timer(flush_period, self._flush)
        self._timer_graph = self.node.create_timer(discovery_period, self._discover)
        self._discover()
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._run, name="bag_recorder", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ subscriptions
    def _on_parameters(self, fqn: str) -> None:
        """A node's parameters arrived: into the metadata record, written now (crash safety)."""
        from ..bag.metadata import parameters_yaml
        try:
            text = parameters_yaml(self.parameters.sections())
        except ValueError as exc:   # names that cannot be nested (a and a.b): not recorded
            self.node.get_logger().warning(f"parameters of {fqn} not recorded: {exc}")
            return
        with self._lock:
            if not self._closed:
                self.writer.metadata.parameters = text
                self.writer.write_metadata()

    def _discover(self) -> None:
        if self._closed:
            return
        self.parameters.poll()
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

    def _stamp(self, topic: str, data: bytes) -> int | None:
        """Receive time (ns) on the host's clock; None: simulated time has not started yet."""
        try:
            clock = self.host.get_clock()
            stamp = clock.now().nanoseconds
            sim = bool(getattr(clock, "ros_time_is_active", False))
        except Exception:  # noqa: BLE001 - host node destroyed
            stamp, sim = 0, self._sim_ns is not None
        if not sim:
            return stamp if stamp > 0 else time.time_ns()
        if stamp <= 0 and topic == TOPICS["clock"]:
            # the host has not applied any simulated time yet: the time this /clock brings (once
            # the host runs, /clock is stamped like everything else: in receive order)
            t = clock_stamp(data)
            if t is not None and t > 0:
                stamp = t if self._sim_ns is None else max(self._sim_ns, t)
        if stamp > 0:
            self._sim_ns = stamp if self._sim_ns is None else max(self._sim_ns, stamp)
            return stamp
        return self._sim_ns

    def _on_message(self, topic: str, data: bytes) -> None:
        with self._lock:
            if self._closed:
                return
            stamp = self._stamp(topic, data)
            if stamp is None:           # simulated time not started: wait for its first value
                self._early.append((topic, data))
                return
            for t, d in self._early:
                self.writer.write(t, stamp, d)
            self._early.clear()
            self.writer.write(topic, stamp, data)

    def _drain(self) -> int:
        """Take every message queued in the subscriptions (no wait set per message)."""
        return drain_subscriptions(list(self._subs.items()), self._on_message)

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
        end = time.monotonic() + 0.5     # parameters on their way (another process answers)
        while self.parameters.pending and time.monotonic() < end:
            time.sleep(0.02)
        self._stop.set()
        self._thread.join(2.0)
        self._drain()
        with self._lock:
            self._closed = True
            for t, d in self._early:    # simulated time never started: its origin
                self.writer.write(t, 0, d)
            self._early.clear()
            self.writer.close()
        try:
            self._out.commit(discard_on_error=False)   # DIR.partial -> DIR
        except OutputError as exc:
            self.path = self.partial
            self.host.get_logger().error(f"recording kept in {self.partial}: {exc}")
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


def record(config: RecordConfig, context) -> int:
    """Record until ``config.duration`` s (wall) have passed or the context shuts down
    (Ctrl-C, SIGTERM); the bag is closed (and renamed into place) in every case."""
    node = Node("recorder", context=context)
    recorder = BagRecorder(node, config.output, config.topics, flush_period=config.flush_period,
                           compression=config.compression, overwrite=config.overwrite)
    print(f"recorder: recording into {recorder.partial} (Ctrl-C to stop; {recorder.path} when closed)",
          file=sys.stderr, flush=True)
    end = time.monotonic() + config.duration if config.duration > 0 else None
    try:
        while context.ok() and (end is None or time.monotonic() < end):
            time.sleep(0.05)
    finally:
        recorder.close()
        print(f"recorder: wrote {recorder.message_count} messages to {recorder.path}", file=sys.stderr,
              flush=True)
        node.destroy_node()
    return 0
