"""ROS 2 bag player: publish a bag's messages with their original timing (like `ros2 bag play`).

:class:`BagPlayer` reads the bag with :class:`roller_twin.bag.reader.BagReader` (streaming,
damage-tolerant) and publishes each message's CDR bytes unchanged at
``wall_start + (log_time - t0) / rate`` (t0: the first message time plus ``start_offset``),
optionally looping, with ``/clock`` (rosgraph_msgs/Clock, the bag time) at ``clock_hz`` for
nodes on ``use_sim_time``. Topics can be selected and remapped (a measured bag's
``/drum/vibration`` published as ``/roller/vibration``). Publishers are reliable, keep-last
2000 (transient-local for topics recorded from latched publishers), matching the nodes'
subscriptions. ``main(argv)`` is the ``play`` executable; ``roller-twin play`` calls the same.
"""
from __future__ import annotations

import argparse
import sys
import threading
import time

import yaml
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bag.reader import BagReader
from .common import NODE_TOPICS, run_in_own_context, run_main
from .recorder import install_sigterm_handler, message_class

__all__ = ["BagPlayer", "main", "play_from_args", "parse_remaps"]


def parse_remaps(items) -> dict[str, str]:
    """['FROM:=TO', ...] -> {FROM: TO} (ValueError naming a malformed item)."""
    out = {}
    for item in items or []:
        src, sep, dst = item.partition(":=")
        if not sep or not src or not dst:
            raise ValueError(f"--remap {item!r}: expected FROM:=TO")
        out[src] = dst
    return out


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
        if not rate > 0:
            raise ValueError(f"rate {rate!r}: must be > 0")
        if start_offset < 0:
            raise ValueError(f"start offset {start_offset!r} s: must be >= 0")
        if clock_hz < 0:
            raise ValueError(f"clock rate {clock_hz!r} Hz: must be >= 0")
        self.node, self.bag = node, bag
        self.rate, self.loop, self.start_offset, self.clock_hz = rate, loop, start_offset, clock_hz
        self.remap = dict(remap or {})
        self.stop_event = threading.Event()
        self.published = 0
        self.skipped: dict[str, str] = {}
        with BagReader(bag) as reader:          # opens and checks the bag up front
            self.topic_info = dict(reader.topics)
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

    def _sleep_until(self, wall: float, bag_at) -> None:
        """Sleep until wall time ``wall`` (monotonic s), publishing /clock on the way."""
        while not self.stop_event.is_set():
            now = time.monotonic()
            if self.clock_pub is not None and now >= self._next_clock:
                self._publish_clock(bag_at(now))
                self._next_clock += 1.0 / self.clock_hz
                if self._next_clock < now:
                    self._next_clock = now + 1.0 / self.clock_hz
            if now >= wall:
                return
            nxt = wall if self.clock_pub is None else min(wall, self._next_clock)
            self.stop_event.wait(max(0.0, min(nxt - now, 0.05)))

    def play_once(self) -> int:
        """One pass over the bag; returns the messages published."""
        count = 0
        t0 = None
        wall0 = time.monotonic()
        self._next_clock = wall0

        def bag_at(now: float) -> int:
            return int(t0 + (now - wall0) * self.rate * 1e9) if t0 is not None else 0

        with BagReader(self.bag) as reader:
            topics = sorted(self.wanted) if self.wanted else None
            for batch in reader.batches(topics):
                for m in batch:
                    if self.stop_event.is_set():
                        self.problems = reader.problems
                        return count
                    if t0 is None:
                        t0 = m.log_time + int(self.start_offset * 1e9)
                    if m.log_time < t0:
                        continue
                    pub = self.publishers.get(m.topic)
                    if pub is None:
                        info = self.topic_info.get(m.topic) or reader.topics.get(m.topic)
                        pub = self._publisher(m.topic, m.msgtype, info.qos if info else "")
                        if pub is None:
                            continue
                    due = wall0 + (m.log_time - t0) * 1e-9 / self.rate
                    if due > time.monotonic() or self.clock_pub is not None:
                        self._sleep_until(due, bag_at)
                    pub.publish(m.data)
                    count += 1
            self.problems = reader.problems
        return count

    def play(self) -> int:
        """Play (looping if asked) until done or :meth:`stop`; returns messages published."""
        while not self.stop_event.is_set():
            n = self.play_once()
            self.published += n
            if not self.loop or n == 0:
                break
        return self.published


def build_parser(prog: str = "play") -> argparse.ArgumentParser:
    from ..cli.play import add_arguments
    p = argparse.ArgumentParser(prog=prog, description="publish a bag's messages with their original timing")
    add_arguments(p)
    return p


def _play(args, context) -> int:
    from rclpy.executors import SingleThreadedExecutor

    node = Node("play", context=context)
    install_sigterm_handler()
    player = BagPlayer(node, args.input, rate=args.rate, loop=args.loop, start_offset=args.start_offset,
                       clock_hz=args.clock, topics=args.topics, remap=parse_remaps(args.remap))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=lambda: _spin(executor, context, player), daemon=True)
    spinner.start()
    try:
        if args.delay > 0:
            time.sleep(args.delay)
        if args.wait_for_subscribers > 0 and not player.wait_for_subscribers(args.wait_for_subscribers):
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


def play_from_args(args) -> int:
    """Run the player for parsed `roller-twin play` arguments (own rclpy context)."""
    return run_in_own_context(_play, args)


def main(argv=None) -> int:
    return run_main("play", argv, build_parser(), _play)


if __name__ == "__main__":
    sys.exit(main())
