"""rosbags type store with the roller_twin_msgs types registered (no rclpy).

The roller_twin_msgs definitions are read from ``msg_defs/msg/*.msg`` (the same text the
interface package is built from) and registered with rosbags' ``get_types_from_msg`` on top
of the rosbags ROS 2 Jazzy store (std_msgs, sensor_msgs, diagnostic_msgs, rosgraph_msgs, ...).

:func:`message_definition` gives the full ``ros2msg`` definition text that rosbag2 embeds in
an MCAP schema: the type's own ``.msg`` text (comments kept, as rosbag2 does) followed by
every dependency as ``===...\\nMSG: pkg/Type\\n<definition>`` blocks.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = ["MSG_DIR", "PACKAGE", "VIBRATION", "STIFFNESS", "EXCITATION", "TRUTH", "IMU",
           "JOINT_STATE", "CLOCK", "DIAGNOSTICS", "FIX", "typestore", "message_definition",
           "type_hash", "register_from_definition", "own_types", "legacy_typestore"]

PACKAGE = "roller_twin_msgs"
MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"

VIBRATION = f"{PACKAGE}/msg/RollerVibration"
STIFFNESS = f"{PACKAGE}/msg/SoilStiffness"
EXCITATION = f"{PACKAGE}/msg/ExcitationCommand"
TRUTH = f"{PACKAGE}/msg/TwinTruth"
IMU = "sensor_msgs/msg/Imu"
JOINT_STATE = "sensor_msgs/msg/JointState"
CLOCK = "rosgraph_msgs/msg/Clock"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"
FIX = "sensor_msgs/msg/NavSatFix"

_SEPARATOR = "=" * 80


@lru_cache(maxsize=1)
def own_types() -> dict[str, str]:
    """``{'roller_twin_msgs/msg/Name': msg text}`` read from msg_defs/msg/*.msg."""
    files = sorted(MSG_DIR.glob("*.msg"))
    if not files:
        raise OSError(f"no message definitions found in {MSG_DIR}")
    return {f"{PACKAGE}/msg/{f.stem}": f.read_text() for f in files}


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """The shared type store: rosbags' ROS 2 Jazzy types plus roller_twin_msgs."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, text in own_types().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


# Earlier versions of our own messages, for reading bags recorded before a field was added:
# (type, marker line where the newer fields start in today's .msg text). Bags keep decoding
# (the missing fields take their defaults) instead of failing on the shorter CDR.
_LEGACY_CUTS = ((STIFFNESS, "\n# pooling"),    # v1: SoilStiffness without pooled_cycles
                (TRUTH, "\n# site"))           # v1: TwinTruth without site_x, site_y


@lru_cache(maxsize=1)
def legacy_typestore() -> Typestore:
    """A type store holding the previous versions of roller_twin_msgs types (see _LEGACY_CUTS)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    own = own_types()
    for name, text in own.items():
        types.update(get_types_from_msg(text, name))
    for name, marker in _LEGACY_CUTS:
        types.update(get_types_from_msg(own[name].split(marker, 1)[0] + "\n", name))
    store.register(types)
    return store


def _dependencies(store: Typestore, typename: str, seen: dict[str, None]) -> None:
    """Depth-first list of the message types ``typename`` uses (rosbag2 order)."""
    msgdef = store.get_msgdef(typename)
    for _, desc in msgdef.fields:
        node = desc
        # (Nodetype.NAME, name) for nested types; arrays/sequences wrap the element type
        while True:
            kind, args = node
            if kind.name == "NAME":
                sub = args
                break
            if kind.name in ("ARRAY", "SEQUENCE"):
                node = args[0]
                continue
            sub = None
            break
        if sub and sub not in seen:
            seen[sub] = None
            _dependencies(store, sub, seen)


@lru_cache(maxsize=None)
def message_definition(typename: str) -> str:
    """Full ros2msg definition of ``typename`` as embedded in rosbag2 MCAP schemas."""
    store = typestore()
    if typename not in store.types:
        raise ValueError(f"unknown message type {typename!r}")
    own = own_types()

    def text_of(name: str) -> str:
        if name in own:
            return own[name].rstrip("\n")
        single, _ = store.generate_msgdef(name, ros_version=2)
        return single.split("\n" + _SEPARATOR + "\n", 1)[0].rstrip("\n")

    deps: dict[str, None] = {}
    _dependencies(store, typename, deps)
    parts = [text_of(typename)]
    for dep in deps:
        parts.append(f"{_SEPARATOR}\nMSG: {dep.replace('/msg/', '/')}\n{text_of(dep)}")
    return "\n".join(parts) + "\n"


@lru_cache(maxsize=None)
def type_hash(typename: str) -> str:
    """RIHS01 type hash (as ``ros2 bag`` stores it in ``type_description_hash``)."""
    return typestore().hash_rihs01(typename)


def register_from_definition(typename: str, definition: str, encoding: str = "ros2msg") -> bool:
    """Register a type found in a bag's schema (ros2msg text) if the store lacks it.

    Returns True if the type is (now) known. Definitions that do not parse are ignored
    (the type stays unknown and the caller reports it).
    """
    store = typestore()
    if typename in store.types:
        return True
    if encoding != "ros2msg" or not definition:
        return False
    types = {}
    try:
        chunks = definition.split("\n" + _SEPARATOR + "\n")
        types.update(get_types_from_msg(chunks[0], typename))
        for chunk in chunks[1:]:
            head, _, body = chunk.partition("\n")
            if head.startswith("MSG: "):
                name = head[5:].strip()
                if "/msg/" not in name and name.count("/") == 1:
                    pkg, base = name.split("/")
                    name = f"{pkg}/msg/{base}"
                if name not in store.types:
                    types.update(get_types_from_msg(body, name))
        store.register(types)
    except Exception:  # rosbags raises several parser error types; the type simply stays unknown
        return False
    return typename in store.types
