"""ROS 2 bag player: publish a bag's messages with their original timing (like `ros2 bag play`).

:class:`BagPlayer` reads the bag with :class:`roller_twin.bag.reader.BagReader` (streaming,
damage-tolerant) and publishes each message's CDR bytes unchanged at
``wall_start + (log_time - t0) / rate`` (t0: the bag's earliest log time, from its metadata or
MCAP summary, plus ``start_offset``), optionally looping, with ``/clock`` (rosgraph_msgs/Clock,
the bag time) at ``clock_hz`` for nodes on ``use_sim_time``. Every message is published, in
log-time order within a chunk; nothing is skipped without a word: a message stamped earlier
than one already played (out of order across chunks) is published at once, one stamped more
than ``MAX_JUMP_S`` beyond the time played so far (a wall-clock stamp in a simulated-time bag,
as older recorders of simulated-time runs stamped some messages) is published at once without waiting, and both are counted in
:attr:`BagPlayer.problems` (exit status 3). Topics can be selected and remapped (a measured
bag's ``/drum/vibration`` published as ``/roller/vibration``). Publishers are reliable,
keep-last 2000 (transient-local for topics recorded from latched publishers), matching the
nodes' subscriptions. :func:`play` takes a :class:`PlayConfig`; the command line (``play``
executable, ``roller-twin play``) is in :mod:`roller_twin.cli.play`.
"""
from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import dataclass, field

import yaml
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bag.reader import BagReader
from ..errors import UsageError
from ..signals import install_sigterm_handler
from ..topics import NODE_TOPICS
from .common import message_class

__all__ = ["BagPlayer", "PlayConfig", "play", "MAX_JUMP_S"]

MAX_JUMP_S = 86400.0   # bag seconds: a later stamp is taken for a stray clock, not waited for


def _seconds(name: str, value, low: float, strict: bool = False) -> None:
    ok = isinstance(value, (int, float)) and math.isfinite(value) and (value > low if strict else value >= low)
    if not ok:
        raise UsageError(f"{name} {value!r}: must be a finite number {'>' if strict else '>='} {low:g}")


@dataclass(frozen=True)
class PlayConfig:
    """What to play how (the ``play`` options, validated)."""

    input: str
    rate: float = 1.0
    loop: bool = False
    start_offset: float = 0.0
    clock_hz: float = 0.0
    topics: tuple[str, ...] | None = None
    remap: dict = field(default_factory=dict)
    wait_for_subscribers: float = 0.0
    delay: float = 0.0

    def __post_init__(self):
        _seconds("--rate", self.rate, 0.0, strict=True)
        _seconds("--start-offset", self.start_offset, 0.0)
        _seconds("--clock", self.clock_hz, 0.0)
        _seconds("--wait-for-subscribers", self.wait_for_subscribers, 0.0)
        _seconds("--delay", self.delay, 0.0)


def _latched(qos_text: str) -> bool:
    try:
        profiles = yaml.safe_load(qos_text) if qos_text else None
    except yaml.YAMLError:
        return False
    return bool(profiles) and isinstance(profiles, list) and all(
        isinstance(p, dict) and str(p.get("durability", "")).lower() == "transient_local" for p in profiles)


class BagPlayer:
    """Publish ``bag`` on ``node`` (see module docstring). ``play()`` blocks until done/stopped."""

    def __init__(self, node: Node, bag, *, rate: float = 1.0, loop: bool = False, start_offset: float = 0.0,
                 clock_hz: float = 0.0, topics=None, remap: dict | None = None, depth: int = 2000):
        _seconds("rate", rate, 0.0, strict=True)
        _seconds("start offset", start_offset, 0.0)
        _seconds("clock rate", clock_hz, 0.0)
        self.node, self.bag = node, bag
        self.rate, self.loop, self.start_offset, self.clock_hz = rate, loop, start_offset, clock_hz
        self.remap = dict(remap or {})
        self.stop_event = threading.Event()
        self.published = 0
        self.skipped: dict[str, str] = {}
        with BagReader(bag) as reader:          # opens and checks the bag up front
            self.topic_info = dict(reader.topics)
            self.start_ns, self.end_ns = reader.start_ns, reader.end_ns
        if self.start_ns is not None and self.end_ns is not None and \
                start_offset * 1e9 > self.end_ns - self.start_ns:
            raise ValueError(f"--start-offset {start_offset:g} s is beyond the end of {bag} "
                             f"({(self.end_ns - self.start_ns) * 1e-9:.3f} s long)")
        self.wanted = set(topics) if topics else None
        if self.wanted:
            missing = sorted(self.wanted - set(self.topic_info)) if self.topic_info else []
            if missing:
                raise ValueError(f"{bag}: no topic {', '.join(missing)} (topics: {', '.join(self.topic_info)})")
        self.publishers: dict[str, object] = {}
        for name, info in self.topic_info.items():
            if self.wanted is None or name in self.wanted:
                self._publisher(name, info.msgtype, info.qos)
        self.clock_pub = None
        if clock_hz > 0:
            from rosgraph_msgs.msg import Clock
            self.clock_pub = node.create_publisher(Clock, NODE_TOPICS["clock"], 10)
        self.problems: list[str] = []

    def _publisher(self, topic: str, msgtype: str, qos_text: str = ""):
        if topic in self.publishers or topic in self.skipped:
            return self.publishers.get(topic)
        try:
            cls = message_class(msgtype)
        except ValueError as exc:
            self.skipped[topic] = str(exc)
            self.node.get_logger().warning(f"not playing {topic}: {exc}")
            return None
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if _latched(qos_text)
                         else DurabilityPolicy.VOLATILE)
        pub = self.node.create_publisher(cls, self.remap.get(topic, topic), qos)
        self.publishers[topic] = pub
        return pub

    def wait_for_subscribers(self, timeout: float) -> bool:
        """Wait until every publisher has a subscriber (or ``timeout`` s). True if they all do."""
        end = time.monotonic() + timeout
        while time.monotonic() < end and not self.stop_event.is_set():
            if self.publishers and all(p.get_subscription_count() > 0 for p in self.publishers.values()):
                return True
            time.sleep(0.02)
        return all(p.get_subscription_count() > 0 for p in self.publishers.values())

    def stop(self) -> None:
        self.stop_event.set()

    # ------------------------------------------------------------------ playing
    def _publish_clock(self, bag_ns: int) -> None:
        from builtin_interfaces.msg import Time
        from rosgraph_msgs.msg import Clock
        sec, nsec = divmod(int(bag_ns), 1_000_000_000)
        self.clock_pub.publish(Clock(clock=Time(sec=sec, nanosec=nsec)))

    def _sleep_until(self, wall: float, bag_at, limit: int | None = None) -> None:
        """Sleep until wall time ``wall`` (monotonic s), publishing /clock on the way (never
        beyond ``limit``, the bag time of the message waited for, even when woken late)."""
        while not self.stop_event.is_set():
            now = time.monotonic()
            if self.clock_pub is not None and now >= self._next_clock:
                t = bag_at(now)
                self._publish_clock(t if limit is None else min(t, limit))
                self._next_clock += 1.0 / self.clock_hz
                if self._next_clock < now:
                    self._next_clock = now + 1.0 / self.clock_hz
            if now >= wall:
                return
            nxt = wall if self.clock_pub is None else min(wall, self._next_clock)
            self.stop_event.wait(max(0.0, min(nxt - now, 0.05)))

    def play_once(self) -> int:
        """One pass over the bag; returns the messages published (see the module docstring)."""
        count = late = stray = 0
        t0 = None
        played = None          # bag time played up to (the latest message published on schedule)
        wall0 = time.monotonic()
        self._next_clock = wall0
        offset_ns = int(round(self.start_offset * 1e9))

        def bag_at(now: float) -> int:
            return int(t0 + (now - wall0) * self.rate * 1e9) if t0 is not None else 0

        with BagReader(self.bag) as reader:
            topics = sorted(self.wanted) if self.wanted else None
            for batch in reader.batches(topics):
                batch = sorted(batch, key=lambda m: m.log_time)   # stable: file order among equal stamps
                if t0 is None:
                    base = self.start_ns if self.start_ns is not None else batch[0].log_time
                    t0 = base + offset_ns
                for m in batch:
                    if self.stop_event.is_set():
                        self.problems = reader.problems
                        return count
                    if m.log_time < t0 and m.log_time >= t0 - offset_ns:
                        continue                       # before --start-offset: not asked for
                    pub = self.publishers.get(m.topic)
                    if pub is None:
                        info = self.topic_info.get(m.topic) or reader.topics.get(m.topic)
                        pub = self._publisher(m.topic, m.msgtype, info.qos if info else "")
                        if pub is None:
                            continue
                    ref = played if played is not None else t0
                    if m.log_time < ref:
                        late += 1                      # out of time order: at once
                    elif (m.log_time - ref) * 1e-9 > MAX_JUMP_S:
                        stray += 1                     # a stray (wall-clock) stamp: at once, no wait
                    else:
                        due = wall0 + (m.log_time - t0) * 1e-9 / self.rate
                        if due > time.monotonic() or self.clock_pub is not None:
                            self._sleep_until(due, bag_at, m.log_time)
                        played = m.log_time
                    pub.publish(m.data)
                    count += 1
            self.problems = list(reader.problems)
        if late:
            self.problems.append(f"{late} message(s) stamped before messages earlier in the file were "
                                 "published at once (log times out of order)")
        if stray:
            self.problems.append(f"{stray} message(s) stamped more than {MAX_JUMP_S:g} s beyond the rest of "
                                 "the bag were published at once instead of waited for (a wall-clock stamp "
                                 "in a simulated-time bag?)")
        if count == 0 and offset_ns > 0 and t0 is not None:
            raise ValueError(f"--start-offset {self.start_offset:g} s is beyond the end of {self.bag}")
        return count

    def play(self) -> int:
        """Play (looping if asked) until done or :meth:`stop`; returns messages published."""
        while not self.stop_event.is_set():
            n = self.play_once()
            self.published += n
            if not self.loop or n == 0:
                break
        return self.published


def play(config: PlayConfig, context) -> int:
    """Play ``config.input`` on a node in ``context`` until done or stopped; 0, or 3 when the
    bag was damaged or had stamps out of order (each problem one warning line)."""
    from rclpy.executors import SingleThreadedExecutor

    node = Node("play", context=context)
    install_sigterm_handler()
    try:
        player = BagPlayer(node, config.input, rate=config.rate, loop=config.loop,
                           start_offset=config.start_offset, clock_hz=config.clock_hz,
                           topics=config.topics, remap=config.remap)
    except BaseException:
        node.destroy_node()
        raise
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=lambda: _spin(executor, context, player), daemon=True)
    spinner.start()
    try:
        if config.delay > 0:
            time.sleep(config.delay)
        if config.wait_for_subscribers > 0 and not player.wait_for_subscribers(config.wait_for_subscribers):
            print("play: warning: not every topic has a subscriber; playing anyway", file=sys.stderr)
        n = player.play()
    finally:
        player.stop()
        spinner.join(1.0)
        node.destroy_node()
    for problem in player.problems:
        print(f"play: warning: {problem}", file=sys.stderr)
    print(f"play: published {n} messages", file=sys.stderr)
    return 3 if player.problems else 0


def _spin(executor, context, player) -> None:
    while context.ok() and not player.stop_event.is_set():
        try:
            executor.spin_once(timeout_sec=0.05)
        except Exception:  # noqa: BLE001 - shutting down
            return
