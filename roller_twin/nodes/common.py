"""Shared plumbing of the roller_twin nodes: parameters from Param specs, QoS, executors, main().

- :func:`declare_params` declares every :class:`~roller_twin.params.Param` as a ROS parameter
  with a ParameterDescriptor (description with unit and bounds, floating-point / integer range)
  and returns the values validated by :func:`roller_twin.params.validate`; any bad value,
  from ``--ros-args -p`` or ``--params-file``, raises one ParamError naming the parameter and bound.
- :func:`run_main` wraps a node's ``main``: ROS arguments are handled by rclpy, bad parameters
  and user errors print one line and exit non-zero, Ctrl-C exits 0; never a traceback for those.
- :func:`make_executor`: "single" (rclpy SingleThreadedExecutor: regular timers, also on
  simulated time) or "events" (rclpy.experimental.EventsExecutor: ~1/3 of the CPU for
  subscription-heavy nodes; its spin calls are always given timeouts here).
"""
from __future__ import annotations

import argparse
import sys
from typing import Any, Callable, Iterable, Mapping, Sequence

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..errors import UsageError
from ..params import Param, ParamError, validate
from ..topics import NODE_TOPICS, TOPICS  # the node topics (CONTRACT), defined without rclpy

__all__ = ["message_class", "node_parser", "record_target", "spin_main", "sensor_qos", "event_qos", "publisher", "subscription", "declare_params", "params_callback", "make_executor",
           "run_main", "split_args", "EXECUTORS", "DrainableExecutor"]

EXECUTORS = ("single", "events")


def message_class(msgtype: str):
    """The rclpy message class of 'pkg/msg/Type' (ValueError if it cannot be imported)."""
    import importlib
    try:
        pkg, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ValueError, ImportError, AttributeError):
        raise ValueError(f"message type {msgtype} is not available in this Python environment") from None

_BIG = 1.0e300


def sensor_qos(depth: int = 2000, reliability: str = "reliable") -> QoSProfile:
    """Keep-last ``depth`` (default: 1 s of 2 kHz per-sample messages), volatile; reliable, or
    ``best_effort`` (REP 2003 sensor data; parameter ``sensor_reliability``)."""
    policy = ReliabilityPolicy.BEST_EFFORT if reliability == "best_effort" else ReliabilityPolicy.RELIABLE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(depth), reliability=policy,
                      durability=DurabilityPolicy.VOLATILE)


def event_qos(depth: int = 100) -> QoSProfile:
    """Reliable, keep-last, volatile: estimates and commands."""
    return sensor_qos(depth)


def _incompatible_qos_logger(node, topic: str, kind: str):
    """An incompatible-QoS event handler that logs once per endpoint (then stays quiet: a
    mismatch repeats with every matching attempt)."""
    told = []

    def report(event) -> None:
        if not told:
            told.append(True)
            policy = getattr(event.last_policy_kind, "name", event.last_policy_kind)
            node.get_logger().warning(
                f"{kind} on {node.resolve_topic_name(topic)}: incompatible QoS with a peer "
                f"(policy {policy}); no data flows between them. Set the same reliability on both "
                "sides (parameter sensor_reliability, or qos_overrides.<topic>.*)")
    return report


def publisher(node, msg_type, topic: str, qos: QoSProfile):
    """``node.create_publisher`` with QoS overridable by parameters (``qos_overrides.<topic>.
    publisher.{history,depth,reliability,durability}``) and incompatible QoS logged once.

    Only the incompatible-QoS handler is installed, not rclpy's default set: each handler is one
    more entity in every wait of the executor, which costs at kHz rates (bench/bench_nodes.py)."""
    from rclpy.event_handler import PublisherEventCallbacks
    from rclpy.qos_overriding_options import QoSOverridingOptions
    events = PublisherEventCallbacks(incompatible_qos=_incompatible_qos_logger(node, topic, "publisher"),
                                     use_default_callbacks=False)
    return node.create_publisher(msg_type, topic, qos, event_callbacks=events,
                                 qos_overriding_options=QoSOverridingOptions.with_default_policies())


def subscription(node, msg_type, topic: str, callback, qos: QoSProfile, **kwargs):
    """``node.create_subscription`` with QoS overrides and incompatible QoS logged once (see
    :func:`publisher`)."""
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.qos_overriding_options import QoSOverridingOptions
    events = SubscriptionEventCallbacks(incompatible_qos=_incompatible_qos_logger(node, topic, "subscription"),
                                        use_default_callbacks=False)
    return node.create_subscription(msg_type, topic, callback, qos, event_callbacks=events,
                                    qos_overriding_options=QoSOverridingOptions.with_default_policies(),
                                    **kwargs)


def descriptor(spec: Param, read_only: bool = False) -> ParameterDescriptor:
    """A ROS ParameterDescriptor for ``spec``: description (unit, bounds, choices) and range.

    Dynamic typing is on so that ``2000`` is accepted for a float parameter and ``[]`` for a
    list; the type and every bound are then checked by the spec (clear message)."""
    text = spec.description + (f" [{spec.unit}]" if spec.unit else "")
    bounds = spec.bounds_text()
    d = ParameterDescriptor(description=text, additional_constraints=bounds, read_only=read_only,
                            dynamic_typing=True)
    if spec.type is float and (spec.min is not None or spec.max is not None):
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.min if spec.min is not None else -_BIG),
            to_value=float(spec.max if spec.max is not None else _BIG), step=0.0)]
    elif spec.type is int and (spec.min is not None or spec.max is not None):
        d.integer_range = [IntegerRange(from_value=int(spec.min if spec.min is not None else -2 ** 62),
                                        to_value=int(spec.max if spec.max is not None else 2 ** 62), step=0)]
    return d


def _ros_default(value: Any) -> Any:
    if isinstance(value, tuple):
        value = list(value)
    return value


def declare_params(node, specs: Iterable[Param], defaults: Mapping[str, Any] | None = None,
                   read_only: bool = False, source: str | None = None, check_unknown: bool = True,
                   known: Iterable[str] = ()) -> dict[str, Any]:
    """Declare ``specs`` on ``node`` (defaults from ``defaults`` over the spec defaults) and
    return the validated values. ROS overrides (-p, --params-file) win over both.

    Raises ParamError listing every bad value, and (``check_unknown``) every override that is
    not a parameter of this node (nor in ``known``: names other nodes of the same process own,
    since ``-p`` applies to every node of a process)."""
    specs = tuple(specs)
    defaults = dict(defaults or {})
    by_name = {p.name: p for p in specs}
    problems = [f"unknown parameter {k!r}" for k in defaults if k not in by_name]
    values: dict[str, Any] = {}
    overrides = getattr(node, "_parameter_overrides", {})
    for spec in specs:
        default = _ros_default(defaults.get(spec.name, spec.default))
        try:
            p = node.declare_parameter(spec.name, default, descriptor(spec, read_only))
            value = p.value
        except (InvalidParameterValueException, ParameterException, TypeError, ValueError):
            # out of the descriptor's range (or not representable): report in our words
            value = overrides[spec.name].value if spec.name in overrides else default
        if value is None:  # e.g. `[]` in a parameter file arrives as "not set"
            value = default
        if isinstance(spec.default, (list, tuple)) and not isinstance(value, (list, str, bytes)) \
                and hasattr(value, "__iter__"):
            value = list(value)  # array.array from a ROS double array; other types: the spec says
        values[spec.name] = value
    problems += [f"unknown parameter {name!r} (not declared by this node)"
                 for name in overrides if check_unknown and name not in by_name
                 and name not in known and not node.has_parameter(name)
                 and not name.startswith("qos_overrides.")]
    source = source or f"node {node.get_name()}"
    try:
        checked = validate(specs, values, source=source)
    except ParamError as exc:
        problems += exc.problems
    if problems:
        raise ParamError(problems, source)
    return checked


def params_callback(specs: Iterable[Param], current: Callable[[], Mapping[str, Any]],
                    apply: Callable[[dict[str, Any]], None] | None = None):
    """An on-set-parameters callback: validates the whole new set against ``specs`` (and
    ``apply``, which may raise ValueError to reject); rejects with the validation message."""
    specs = tuple(specs)
    names = {p.name for p in specs}

    def callback(parameters) -> SetParametersResult:
        new = dict(current())
        for p in parameters:
            if p.name in names:
                new[p.name] = p.value
        try:
            values = validate(specs, new)
            if apply is not None:
                apply(values)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    return callback


class DrainableExecutor(SingleThreadedExecutor):
    """SingleThreadedExecutor that can tell whether a spin did any work (to drain queues)."""

    def spin_once_did_work(self, timeout_sec: float = 0.0) -> bool:
        """Run at most one ready callback (waiting up to ``timeout_sec``); True if one ran."""
        from rclpy.executors import ConditionReachedException, ShutdownException, TimeoutException
        try:
            handler, _entity, _node = self.wait_for_ready_callbacks(timeout_sec)
        except (TimeoutException, ShutdownException, ConditionReachedException):
            return False
        handler()
        if handler.exception() is not None:
            raise handler.exception()
        return True

    def drain(self, cap: int = 100000, settle: float = 1e-4) -> int:
        """Run every ready callback (new ones included); return how many ran. A zero-timeout
        wait can miss a sample queued behind one just taken (seen with Fast DDS), so the
        drain ends only after a wait of ``settle`` s found nothing."""
        n = 0
        while n < cap and (self.spin_once_did_work(0.0) or self.spin_once_did_work(settle)):
            n += 1
        return n


def drain_subscriptions(subs, on_message: Callable[[str, Any], None]) -> int:
    """Take every message queued in the raw subscriptions ``subs`` (``(topic, subscription)``
    pairs), without a wait set per message, handing each to ``on_message(topic, data)``;
    returns how many (the recorder's and the live bridge's wake-ups)."""
    n = 0
    for topic, sub in subs:
        while True:
            try:
                with sub.handle:
                    got = sub.handle.take_message(sub.msg_type, True)
            except Exception:  # noqa: BLE001 - destroyed / context shut down
                break
            if got is None:
                break
            on_message(topic, got[0])
            n += 1
    return n


def make_executor(kind: str, context=None):
    """'single' -> DrainableExecutor (a SingleThreadedExecutor), 'events' ->
    rclpy.experimental.EventsExecutor."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == "single":
        return DrainableExecutor(context=context)
    raise ValueError(f"executor {kind!r}: must be one of {', '.join(EXECUTORS)}")


_ROS_FLAGS_WITH_VALUE = ("--params-file", "-p", "--param", "-r", "--remap", "-e", "--enclave",
                         "--log-level", "--log-config-file", "--log-file-name")


def _yaml_problem(path: str) -> str | None:
    """What is wrong with a --params-file, in words (None: it looks like a parameter file)."""
    import yaml
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except FileNotFoundError:
        return "no such file"
    except IsADirectoryError:
        return "is a directory, not a parameter file"
    except UnicodeDecodeError:
        return "not UTF-8 text"
    except OSError as exc:
        return f"cannot read it ({exc.strerror})"
    try:
        tree = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        return "not valid YAML" + (f" (line {mark.line + 1})" if mark is not None else "")
    if tree is None:
        return None
    if not isinstance(tree, dict):
        return "the top level must map node names to {ros__parameters: {...}}"
    for node, body in tree.items():
        if not isinstance(body, dict) or not isinstance(body.get("ros__parameters", None), (dict, type(None))):
            return f"node {node!r}: expected a 'ros__parameters' mapping"
    return None


class DomainBusy(RuntimeError):
    """Another publisher of the twin's topics is on this ROS domain (see :func:`refuse_if_busy`)."""


def foreign_publishers(node, topics: Iterable[str], own: Iterable[tuple[str, str]] = (),
                       wait: float = 1.0) -> dict[str, list[str]]:
    """Publishers of ``topics`` (resolved in ``node``'s namespace) that are not the nodes ``own``
    ((name, namespace) pairs): topic -> node names, looked for during up to ``wait`` s of
    discovery (returns as soon as one is seen)."""
    import time
    own = {(n, ns.rstrip("/") or "/") for n, ns in own}
    names = [node.resolve_topic_name(t) for t in topics]
    end = time.monotonic() + wait
    while True:
        found: dict[str, list[str]] = {}
        for t in names:
            for i in node.get_publishers_info_by_topic(t):
                if (i.node_name, i.node_namespace.rstrip("/") or "/") in own:
                    continue
                who = ("another process" if "_UNKNOWN_" in i.node_name + i.node_namespace
                       else f"{i.node_namespace.rstrip('/')}/{i.node_name}")
                found.setdefault(t, [])
                if who not in found[t]:
                    found[t].append(who)
        if found or time.monotonic() >= end:
            return found
        time.sleep(0.05)


def refuse_if_busy(node, topics: Iterable[str], own: Iterable[tuple[str, str]] = (), wait: float = 1.0) -> None:
    """Raise :class:`DomainBusy` (one line naming ROS_DOMAIN_ID) when another process already
    publishes one of ``topics``: two twins on one domain read each other's messages."""
    import os
    busy = foreign_publishers(node, topics, own, wait)
    if busy:
        topic, nodes = next(iter(busy.items()))
        domain = os.environ.get("ROS_DOMAIN_ID", "0") or "0"
        other = int(domain) + 1 if domain.isdigit() and int(domain) < 101 else 1
        raise DomainBusy(f"ROS_DOMAIN_ID={domain} is in use: {', '.join(nodes)} already publishes {topic} "
                         "(another demo or twin?); both runs would mix their messages. Stop it or run with "
                         f"another ROS_DOMAIN_ID, e.g. ROS_DOMAIN_ID={other}")


TWIN_TOPICS = (NODE_TOPICS["vibration"], NODE_TOPICS["truth"], NODE_TOPICS["estimate"], NODE_TOPICS["command"],
               TOPICS["clock"])


def check_ros_args(argv: Sequence[str]) -> None:
    """Raise ValueError (one line, in words) for a malformed ``--ros-args`` section: a missing,
    unreadable, non-YAML or non-mapping ``--params-file``, ``-p`` without ``NAME:=VALUE``, a
    remap without ``FROM:=TO``, a flag without its value. rclpy's own error for these is a
    traceback with C source locations."""
    ros = False
    args = list(argv)
    i = 0
    while i < len(args):
        a = args[i]
        i += 1
        if a == "--ros-args":
            ros = True
            continue
        if a == "--":
            ros = False
            continue
        if not ros or a not in _ROS_FLAGS_WITH_VALUE:
            continue
        if i >= len(args) or args[i] in ("--ros-args", "--"):
            raise UsageError(f"--ros-args {a}: needs a value")
        value = args[i]
        i += 1
        if a == "--params-file":
            problem = _yaml_problem(value)
            if problem:
                raise UsageError(f"--params-file {value}: {problem}")
        elif a in ("-p", "--param"):
            name, sep, _ = value.partition(":=")
            if not sep or not name:
                raise UsageError(f"-p {value}: expected NAME:=VALUE")
        elif a in ("-r", "--remap"):
            src, sep, dst = value.partition(":=")
            if not sep or not src or not dst:
                raise UsageError(f"-r {value}: expected FROM:=TO")


def _rcl_message(exc: Exception) -> str:
    """rclpy's argument error without its C source locations."""
    import re
    msg = str(exc).strip().replace("Failed to parse ROS arguments: ", "")
    msg = re.sub(r",? at /\S+:\d+", "", msg)
    return " ".join(msg.split())


def split_args(argv: Sequence[str] | None) -> tuple[list[str], list[str]]:
    """(full argv for rclpy.init, the non-ROS arguments after the program name).

    Raises ValueError (one line) for malformed ROS arguments (:func:`check_ros_args`)."""
    from rclpy.utilities import remove_ros_args
    if argv is None:
        argv = list(sys.argv) or ["roller_twin"]  # argv[0] is the program (may be "-c")
    else:
        argv = list(argv)
        if not argv or argv[0].startswith("-"):
            argv = ["roller_twin"] + argv
    check_ros_args(argv[1:])
    try:
        rest = remove_ros_args(args=argv)[1:]
    except Exception as exc:  # noqa: BLE001 - rclpy's RCLInvalidROSArgsError (private type)
        raise UsageError(f"invalid ROS arguments: {_rcl_message(exc)}") from None
    return argv, rest


def run_main(prog: str, argv: Sequence[str] | None, parser: argparse.ArgumentParser,
             body: Callable[[argparse.Namespace, Any], int | None]) -> int:
    """Parse, rclpy.init, run ``body(args, context)``, shut down. Returns the exit code.

    Exit status (README, :mod:`roller_twin.errors`): bad ROS arguments, a bad parameter or
    option, an input or output that cannot be used (ParamError / ValueError / OSError) print
    ``prog: error: ...`` (one line) and give 2; Ctrl-C, SIGTERM or an external shutdown give 0
    (the node closes what it writes)."""
    try:
        full, rest = split_args(argv)
    except UsageError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    args = parser.parse_args(rest)
    # SIGTERM like Ctrl-C (KeyboardInterrupt: exit 0, what is written gets closed). Installed
    # before rclpy.init, whose own SIGTERM handler shuts the context down and then calls the
    # previous handler: the default one would end the process by the signal (status 143).
    from ..kernels import announce_compilation, stop_announcing
    from ..signals import install_sigterm_handler
    install_sigterm_handler()
    announce_compilation(prog)   # the first start after installing compiles (1-2 min)
    context = rclpy.Context()
    try:
        rclpy.init(args=full, context=context)
    except Exception as exc:  # malformed --ros-args (rclpy raises its own error types)
        print(f"{prog}: error: invalid ROS arguments: {_rcl_message(exc)}", file=sys.stderr)
        stop_announcing()
        return 2
    code = 0
    try:
        code = int(body(args, context) or 0)
    except KeyboardInterrupt:
        code = 0
    except ExternalShutdownException:
        code = 0
    except (ParamError, ValueError, OSError, DomainBusy) as exc:
        msg = str(exc).strip() or exc.__class__.__name__
        print(f"{prog}: error: {msg}", file=sys.stderr)
        code = 2
    finally:
        stop_announcing()
        try:
            if context.ok():
                rclpy.shutdown(context=context)
        except Exception:
            pass
    return code


def node_parser(prog: str, description: str, executor: str = "single", *,
                record: bool = False) -> argparse.ArgumentParser:
    """The command line of a node executable (the ROS arguments, ``--ros-args ...``, are
    rclpy's): ``--executor`` (default ``executor``) and with ``record`` ``--record DIR`` and
    ``--overwrite`` (the simulator, the twin: :func:`record_target`)."""
    p = argparse.ArgumentParser(prog=prog, description=description)
    if record:
        p.add_argument("--record", metavar="DIR", help="record the run into a rosbag2 MCAP bag in DIR (recorded "
                       "into DIR.partial, renamed to DIR when it closes)")
        p.add_argument("--overwrite", action="store_true", help="with --record: replace DIR if it holds a bag "
                       "(of an earlier run; nothing but a bag's files); the old bag stays until the new one is closed")
    p.add_argument("--executor", choices=EXECUTORS, default=executor, help=f"rclpy executor (default: {executor})")
    return p


def record_target(args) -> str | None:
    """The --record directory, checked before anything starts (refused if it exists, without
    ``--overwrite``, or holds other files; ``--overwrite`` without ``--record``: a usage error)."""
    from ..output import BAG_FILES, check_outputs
    if args.overwrite and not args.record:
        raise UsageError("--overwrite needs --record DIR")
    if args.record:
        check_outputs([(args.record, "dir", "--record", BAG_FILES)], overwrite=args.overwrite)
    return args.record


def spin_node(node, executor_kind: str, context) -> int:
    """Spin ``node`` on a new executor of ``executor_kind`` until the context shuts down
    (Ctrl-C / SIGTERM); the node is destroyed afterwards. The body of a one-node ``main``."""
    executor = make_executor(executor_kind, context)
    executor.add_node(node)
    try:
        while context.ok():
            executor.spin_once(timeout_sec=0.1)
    finally:
        node.destroy_node()
    return 0


def spin_main(prog: str, argv: Sequence[str] | None, parser: argparse.ArgumentParser, node_class) -> int:
    """The ``main`` of a one-node executable: :func:`run_main` of ``node_class(context=...)``
    spun on ``--executor`` until shutdown (:func:`spin_node`)."""
    return run_main(prog, argv, parser, lambda args, context: spin_node(node_class(context=context), args.executor,
                                                                         context))


def run_in_own_context(body, args) -> int:
    """``body(args, context)`` in a fresh rclpy Context (for the roller-twin subcommands that
    talk ROS); Ctrl-C and SIGTERM return 0."""
    from ..signals import install_sigterm_handler
    install_sigterm_handler()
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        return body(args, context)
    except KeyboardInterrupt:
        return 0
    finally:
        if context.ok():
            rclpy.shutdown(context=context)
