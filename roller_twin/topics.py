"""The twin's topics: the one table of their names (CONTRACT, README "Topics") and message types.

Every module that names a topic or a message type of the twin takes it from here (no rclpy,
no rosbags: the ground floor, usable from every layer):

- :data:`TOPICS`: key -> name in the default namespace (``/roller/vibration``, ...);
- :data:`NODE_TOPICS`: key -> name as the nodes declare it: relative, so that a node namespace
  (``--ros-args -r __ns:=/roller2``, a launch file's ``namespace``) moves a whole twin; in the
  default namespace they resolve to :data:`TOPICS` exactly. /diagnostics and /clock stay global
  (one diagnostics aggregator and one clock per graph, as ROS tools expect);
- :data:`MSGTYPES`: key -> message type (``pkg/msg/Type``), :data:`TYPES`: name -> type;
- :func:`record_topics`: what a twin run records (``--record``, ``demo``, ``site``);
  :data:`RECORD_DEFAULT`: what ``roller-twin record`` / ``recorder`` record by default.
"""
from __future__ import annotations

__all__ = ["PACKAGE", "TOPICS", "NODE_TOPICS", "MSGTYPES", "TYPES", "GLOBAL", "RECORD_DEFAULT", "record_topics"]

#: the interface package of the twin's own messages (msg_defs/)
PACKAGE = "roller_twin_msgs"

#: key -> (name in the default namespace, message type)
_TABLE = {
    "vibration": ("/roller/vibration", f"{PACKAGE}/msg/RollerVibration"),
    "truth": ("/twin/truth", f"{PACKAGE}/msg/TwinTruth"),
    "command": ("/roller/excitation_command", f"{PACKAGE}/msg/ExcitationCommand"),
    "estimate": ("/roller/soil_stiffness", f"{PACKAGE}/msg/SoilStiffness"),
    "diagnostics": ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
    "clock": ("/clock", "rosgraph_msgs/msg/Clock"),
    "fix": ("/roller/fix", "sensor_msgs/msg/NavSatFix"),   # the simulator's GNSS fixes (site scenarios)
}

#: the topics that stay global under a node namespace
GLOBAL = ("diagnostics", "clock")

TOPICS: dict[str, str] = {key: name for key, (name, _) in _TABLE.items()}
NODE_TOPICS: dict[str, str] = {key: name if key in GLOBAL else name.lstrip("/") for key, name in TOPICS.items()}
MSGTYPES: dict[str, str] = {key: msgtype for key, (_, msgtype) in _TABLE.items()}
TYPES: dict[str, str] = {name: msgtype for name, msgtype in _TABLE.values()}

#: what ``roller-twin record`` and the ``recorder`` record by default (names in the default namespace)
RECORD_DEFAULT: tuple[str, ...] = tuple(TOPICS[k] for k in ("vibration", "truth", "command", "estimate",
                                                            "diagnostics", "clock"))

#: what a twin run records: everything the twin publishes (in simulated time /clock as well)
_RECORDED = ("vibration", "truth", "command", "estimate", "diagnostics", "fix")


def record_topics(sim_time: bool = True, *, node_names: bool = True) -> tuple[str, ...]:
    """What a twin run records: every topic the twin publishes (vibration, truth, command,
    estimate, diagnostics, a site's fixes) and, in simulated time, /clock; as the nodes name
    them (``node_names``: resolved in the recording node's namespace) or in the default namespace."""
    names = NODE_TOPICS if node_names else TOPICS
    return tuple(names[k] for k in _RECORDED) + ((TOPICS["clock"],) if sim_time else ())
