"""ROS 2 node ``simulator``: steps the roller-soil physics, publishes /roller/vibration and
/twin/truth at the sensor rate, applies /roller/excitation_command through the actuator.

Two clocks (parameter ``clock``):

- ``real_time``: sample i is stamped ``t0 + i / sample_rate`` on the system clock and published
  when its time has come (wall-clock paced; a message goes out at the time of its last sample).
  Physics is computed ``chunk_duration`` ahead, so a command takes effect at the next chunk
  (<= 10 ms by default) and then through the actuator's slew limits. /diagnostics reports the
  measured message rate and the publishing lateness (jitter) p50/p99/max.
- ``sim_time``: as fast as possible from t = 0 at the calendar time ``clock_start`` (the UNIX
  epoch when ''), publishing /clock after every chunk so that the other nodes run with
  ``use_sim_time``. To close the loop as in real time, the simulator runs
  at most ``sim_time.max_lead`` beyond the end of the next expected estimate (last
  SoilStiffness stamp + its duration); with no estimate for ``sim_time.lead_timeout`` wall
  seconds it runs free until estimates resume, and it does not wait while no estimator is in
  the graph (start the estimator first to have it from t = 0). ``sim_time.real_time_factor``
  caps the speed.

No sample is ever skipped: first_index runs 0, n, 2n, ... (n = ``samples_per_message``) and a
late loop publishes the backlog at once. Scenario: see :mod:`roller_twin.closed_loop.scenario`.
``--record DIR`` records the run (BagRecorder, MCAP; ``--overwrite`` replaces an earlier bag there).

Executor: a SingleThreadedExecutor that can *drain* (run every queued callback, see
:class:`~roller_twin.nodes.common.DrainableExecutor`): the node mostly publishes and handles a
few commands per chunk; in the one-process twin the same drain runs the estimator and the
controller after every chunk, which keeps the simulated-time loop as tight as in real time
(a zero-timeout wait alone misses samples queued behind one just taken, and the estimates then
fall behind the simulation). ``--executor events`` is faster but only approximately drained.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from collections import deque
from contextlib import contextmanager

from rclpy.node import Node

from ..topics import NODE_TOPICS, TOPICS, record_topics
from .common import (declare_params, event_qos, make_executor, node_parser, publisher, record_target, run_main,
                     sensor_qos, subscription)
from .convert import command_from_msg, fix_to_msg, stamp_ns, time_msg, truth_to_msg, vibration_to_msg
from ..closed_loop.scenario import (SCENARIO_PARAM, SIMULATOR_PARAMS, build_simulator, chunk_samples, clock_ns, load_scenario,
                       message_slices, run_duration, sim_start_ns)
from .stats import OK, WARN, Window, diagnostic_array

__all__ = ["SimulatorNode", "main", "RECORD_TOPICS"]

# what --record keeps: the twin's topics as its nodes name them (resolved in the node's namespace)
RECORD_TOPICS = record_topics(sim_time=False)


class SimulatorNode(Node):
    """Roller twin simulator node (see module docstring). Drive it with :meth:`run`."""

    def __init__(self, context=None, defaults: dict | None = None, name: str = "simulator",
                 known: tuple = (), **kwargs):
        super().__init__(name, context=context, **kwargs)
        scen = declare_params(self, (SCENARIO_PARAM,), {"scenario": (defaults or {}).get("scenario", "")},
                              read_only=True, check_unknown=False)["scenario"]
        # precedence: spec defaults < scenario file < ``defaults`` given here < ROS overrides
        base = dict(load_scenario(scen)) if scen else {}
        base.update({k: v for k, v in (defaults or {}).items() if k != "scenario"})
        self.values = declare_params(self, SIMULATOR_PARAMS, base, read_only=True, known=known)
        v = self.values
        self.sim_time = v["clock"] == "sim_time"
        self.start_time_ns = sim_start_ns(v) if self.sim_time else time.time_ns()
        self.sim = build_simulator(v, start_time_ns=self.start_time_ns)
        self.fs = v["sample_rate"]
        self.spm = v["samples_per_message"]
        self.chunk = chunk_samples(v)
        duration = run_duration(v, self.sim)
        self.max_samples = int(round(duration * self.fs)) if duration > 0 else None
        from diagnostic_msgs.msg import DiagnosticArray
        from rosgraph_msgs.msg import Clock
        from roller_twin_msgs.msg import ExcitationCommand, RollerVibration, SoilStiffness, TwinTruth
        self.vib_pub = publisher(self, RollerVibration, NODE_TOPICS["vibration"], sensor_qos(v["output_depth"], v["sensor_reliability"]))
        self.truth_pub = (publisher(self, TwinTruth, NODE_TOPICS["truth"], sensor_qos(v["output_depth"], v["sensor_reliability"]))
                          if v["publish_truth"] else None)
        self.diag_pub = publisher(self, DiagnosticArray, NODE_TOPICS["diagnostics"], event_qos(10))
        self.clock_pub = publisher(self, Clock, NODE_TOPICS["clock"], event_qos(10)) if self.sim_time else None
        self._clock_msg = Clock()
        self.cmd_sub = subscription(self, ExcitationCommand, NODE_TOPICS["command"], self._on_command,
                                                event_qos(100))
        self.est_sub = (subscription(self, SoilStiffness, NODE_TOPICS["estimate"], self._on_estimate,
                                                 event_qos(100))
                        if self.sim_time and v["sim_time.max_lead"] > 0 else None)
        self.fix_pub = None
        if self.sim.site is not None:
            from sensor_msgs.msg import NavSatFix
            self.fix_pub = publisher(self, NavSatFix, NODE_TOPICS["fix"], event_qos(100))
        self.fixes = 0
        self.diag_timer = None  # diagnostics are sent from run() on the wall clock
        # state and statistics
        self.work = 0                 # callbacks handled (for draining the executor)
        self.commands = 0
        self.commands_rejected = 0
        self.last_command = None
        self.messages = 0
        self.samples = 0
        self.lateness = Window()
        self.overruns = 0
        self.pacing_timeouts = 0
        self.paced = True
        self._est_end_ns: int | None = None  # last estimate stamp + its duration
        self.finished = False
        self.wall_start = None
        self.wall_end = None

    # ------------------------------------------------------------------ callbacks
    def _on_command(self, msg) -> None:
        self.work += 1
        cmd = command_from_msg(msg)
        try:
            self.sim.set_excitation(cmd.frequency, cmd.eccentric_moment)
        except ValueError as exc:
            self.commands_rejected += 1
            self.get_logger().warning(f"command rejected: {exc}", throttle_duration_sec=5.0)
            return
        self.commands += 1
        self.last_command = cmd

    def _on_estimate(self, msg) -> None:
        self.work += 1
        duration = msg.duration if math.isfinite(msg.duration) and 0 < msg.duration < 10 else 0.0
        end = stamp_ns(msg.header.stamp) + int(duration * 1e9)
        if self._est_end_ns is None or end > self._est_end_ns:
            self._est_end_ns = end
        if not self.paced:
            self.paced = True

    # ------------------------------------------------------------------ stepping
    def _compute_chunk(self):
        n = self.chunk
        if self.max_samples is not None:
            n = min(n, self.max_samples - self.sim.sample_index)
        vib, truth = self.sim.advance(n)
        return message_slices(vib, truth if self.truth_pub is not None else None, self.spm)

    def _publish(self, vib, truth) -> None:
        self.vib_pub.publish(vibration_to_msg(vib))
        if truth is not None:
            self.truth_pub.publish(truth_to_msg(truth))
        self.messages += 1
        self.samples += len(vib)
        if self.fix_pub is not None:   # the fixes due by this block's last sample
            for fix in self.sim.site.fixes_until((vib.first_index + len(vib)) / self.fs,
                                                 self.sim.start_time_ns):
                self.fix_pub.publish(fix_to_msg(fix))
                self.fixes += 1

    def _publish_clock(self, ns: int | None = None) -> None:
        """/clock = time of the next sample (the end of what has been computed), or ``ns``.
        Never 0 (ROS reads time 0 as "not started"): the first tick is 1 ns."""
        if ns is None:
            ns = clock_ns(self.start_time_ns, self.sim.sample_index, self.fs)
        self._clock_msg.clock = time_msg(max(ns, 1))
        self.clock_pub.publish(self._clock_msg)

    @property
    def done(self) -> bool:
        return self.max_samples is not None and self.sim.sample_index >= self.max_samples

    def diagnostics(self) -> tuple[int, str, dict]:
        wall = (self.wall_end or time.monotonic()) - (self.wall_start or time.monotonic())
        st = self.sim.state()
        values = {"clock": self.values["clock"], "sim_time": self.sim.time, "samples": self.samples,
                  "messages": self.messages, "wall_time": wall,
                  "message_rate": self.messages / wall if wall > 0 else math.nan,
                  "real_time_factor": self.sim.time / wall if wall > 0 else math.nan,
                  "overruns": self.overruns, "commands": self.commands,
                  "commands_rejected": self.commands_rejected,
                  "frequency": st["frequency"], "eccentric_moment": st["eccentric_moment"],
                  "travel_distance": st["travel_distance"], "in_contact": st["in_contact"],
                  "pacing_timeouts": self.pacing_timeouts, "paced": self.paced}
        values.update(self.lateness.summary("lateness", 1e3, "_ms"))
        values.update(self.lateness.summary_all("lateness", 1e3, "_ms"))
        level, message = OK, "ok"
        if self.overruns:
            level, message = WARN, f"{self.overruns} chunks computed late"
        if self.sim_time and not self.paced:
            level, message = WARN, "no estimates: running free"
        return level, message, values

    def _send_diagnostics(self) -> None:
        level, message, values = self.diagnostics()
        stamp = time_msg(self.start_time_ns + int(self.sim.time * 1e9)) if self.sim_time \
            else self.get_clock().now().to_msg()
        self.diag_pub.publish(diagnostic_array(stamp, f"{self.get_name()}: physics", level, message, values))

    def _drain(self, executor, progress, cap: int = 100000) -> None:
        """Run every pending callback: exactly with a DrainableExecutor, else spin_once(0)
        while ``progress()`` changes."""
        if hasattr(executor, "drain"):
            executor.drain(cap)
            return
        for _ in range(cap):
            before = progress()
            executor.spin_once(timeout_sec=0.0)
            if progress() == before:
                return

    def run(self, executor, progress=None) -> None:
        """Simulate until ``duration`` or shutdown. ``executor`` must hold this node (and may hold
        others: ``progress()`` should then count their callbacks, e.g. messages processed)."""
        progress = progress or (lambda: self.work)
        self.wall_start = time.monotonic()
        v = self.values
        until = f"for {self.max_samples / self.fs:g} s" if self.max_samples is not None else "until stopped"
        self.get_logger().info(
            f"{v['model']} at {self.fs:g} Hz, {self.spm} samples/message, {v['clock']}, {until}; "
            f"excitation {self.sim.state().get('frequency', float('nan')):.4g} Hz")
        try:
            if self.sim_time:
                self._run_sim_time(executor, progress)
            else:
                self._run_real_time(executor, progress)
        finally:
            self.wall_end = time.monotonic()
            self.finished = True
            if self.context.ok():
                self._send_diagnostics()
                wall = max(self.wall_end - self.wall_start, 1e-9)
                self.get_logger().info(f"done: {self.sim.time:.3f} s simulated in {wall:.2f} s "
                                       f"({self.sim.time / wall:.1f}x real time), {self.messages} messages, "
                                       f"{self.commands} commands applied")

    def _run_real_time(self, executor, progress) -> None:
        # the sensor clock starts now: sample i is stamped t0 + i / fs and published at that time
        if self.sim.sample_index == 0:
            self.start_time_ns = self.sim.start_time_ns = time.time_ns()
            self.wall_start = time.monotonic()
        mono0 = self.wall_start
        next_diag = mono0 + self.values["diagnostics_period"]
        pending: deque = deque()
        period = 1.0 / self.fs
        ahead = self.chunk * period  # keep about one chunk computed ahead of the wall clock
        while self.context.ok() and (pending or not self.done):
            now = time.monotonic()
            if not self.done and (not pending or mono0 + self.sim.sample_index * period - now < ahead):
                self._drain(executor, progress)  # commands, once per chunk
                if mono0 + self.sim.sample_index * period < now - ahead:
                    self.overruns += 1  # this chunk should already be out: the loop fell behind
                pending.extend(self._compute_chunk())
                continue
            vib, truth, last = pending[0]
            due = mono0 + (vib.first_index + len(vib) - 1) * period
            wait = due - time.monotonic()
            if wait > 0.002:
                executor.spin_once(timeout_sec=wait - 0.001)
                continue
            if wait > 0:
                time.sleep(wait)
            self._publish(vib, truth)
            self.lateness.add(time.monotonic() - due)
            pending.popleft()
            if now >= next_diag:
                self._send_diagnostics()
                next_diag = now + self.values["diagnostics_period"]

    def _run_sim_time(self, executor, progress) -> None:
        v = self.values
        max_lead = int(v["sim_time.max_lead"] * 1e9)
        startup = int(v["sim_time.startup_lead"] * 1e9)
        timeout = v["sim_time.lead_timeout"]
        rtf = v["sim_time.real_time_factor"]
        next_diag = time.monotonic() + v["diagnostics_period"]
        self._publish_clock(self.start_time_ns)  # time starts (1 ns): receivers' clocks are valid
        self._drain(executor, progress)
        while self.context.ok() and not self.done:
            if max_lead > 0 and self.paced:
                waited = time.monotonic()
                while self.context.ok():
                    sim_ns = clock_ns(self.start_time_ns, self.sim.sample_index, self.fs)
                    limit = (self.start_time_ns + startup) if self._est_end_ns is None \
                        else self._est_end_ns + max_lead
                    if sim_ns <= limit:
                        break
                    if self._est_end_ns is None and self.count_publishers(NODE_TOPICS["estimate"]) == 0:
                        break  # no estimator in the graph (yet): nothing to wait for
                    if time.monotonic() - waited > timeout:
                        self.pacing_timeouts += 1
                        self.paced = False
                        self.get_logger().warning(
                            f"no estimate for {timeout:g} s (wall): running free until estimates resume",
                            throttle_duration_sec=10.0)
                        break
                    executor.spin_once(timeout_sec=0.005)
            if rtf > 0:
                ahead = self.sim.time / rtf - (time.monotonic() - self.wall_start)
                if ahead > 0:
                    executor.spin_once(timeout_sec=ahead)
            messages = self._compute_chunk()
            self._publish_clock()  # first the time, then the data stamped before it
            for vib, truth, _ in messages:
                self._publish(vib, truth)
            self._drain(executor, progress)
            now = time.monotonic()
            if now >= next_diag:
                self._send_diagnostics()
                next_diag = now + v["diagnostics_period"]


def attach_recorder(node, out_dir: str, topics=RECORD_TOPICS, overwrite: bool = False):
    """A BagRecorder (roller_twin.nodes.recorder) on ``node`` writing ``out_dir`` (an existing
    bag there is replaced, when the recording closes, only with ``overwrite``).

    The recorder stamps with ``node``'s clock: a simulator in sim_time mode is switched to
    ``use_sim_time`` (its clock then follows its own /clock), so bag times are simulated time."""
    try:
        from .recorder import BagRecorder
    except ImportError as exc:
        raise OSError(f"--record needs roller_twin.nodes.recorder ({exc})") from None
    if getattr(node, "sim_time", False) and not node.get_parameter("use_sim_time").value:
        from rclpy.parameter import Parameter
        node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])
    topics = list(topics)
    if getattr(node, "sim_time", False) and TOPICS["clock"] not in topics:
        topics.append(TOPICS["clock"])
    return BagRecorder(node, out_dir, topics, overwrite=overwrite)


@contextmanager
def recording(node, out_dir, topics=RECORD_TOPICS, overwrite: bool = False):
    """:func:`attach_recorder` for a ``with`` block (yields None when ``out_dir`` is empty). At
    the end it waits until the last messages still in flight have arrived, then closes the bag."""
    recorder = attach_recorder(node, str(out_dir), topics, overwrite) if out_dir else None
    try:
        yield recorder
    finally:
        if recorder is not None:
            recorder.wait_idle()
            recorder.close()


def build_parser(prog: str = "simulator") -> argparse.ArgumentParser:
    return node_parser(prog, "roller_twin simulator node (parameters via --ros-args -p NAME:=VALUE / "
                       "--params-file FILE; -p scenario:=FILE)", record=True)


def main(argv=None) -> int:
    def body(args, context):
        target = record_target(args)
        node = SimulatorNode(context=context)
        executor = make_executor(args.executor, context)
        executor.add_node(node)
        try:
            with recording(node, target, overwrite=args.overwrite):
                node.run(executor)
        finally:
            node.destroy_node()
        return 0

    return run_main("simulator", argv, build_parser(), body)


if __name__ == "__main__":
    sys.exit(main())
