"""rosbags type store with the roller_twin_msgs types registered (no rclpy).

The roller_twin_msgs definitions (``*.msg``) are found, in this order, in the source tree's
``msg_defs/msg`` (a checkout: the text the interface package is built from), in the installed
interface package's share directory (``share/roller_twin_msgs/msg``, through the ament index:
a colcon workspace, a system install, the venv of ``make setup``), or in
``<sys.prefix>/share/roller_twin_msgs/msg``. They are registered with rosbags'
``get_types_from_msg`` on top of the rosbags ROS 2 Jazzy store (std_msgs, sensor_msgs,
diagnostic_msgs, rosgraph_msgs, ...). Reading a bag needs none of them: a bag embeds the
definition of every type it holds (see :func:`store_for`).

Bags recorded with an earlier version of one of our messages (e.g. SoilStiffness before
``pooled_cycles``) are decoded with the definition embedded in the bag: :func:`store_for` gives
a type store built from that schema, keyed by its RIHS01 type hash; fields the old version
lacks take their defaults in the streams record.

:func:`message_definition` gives the full ``ros2msg`` definition text that rosbag2 embeds in
an MCAP schema: the type's own ``.msg`` text (comments kept, as rosbag2 does) followed by
every dependency as ``===...\\nMSG: pkg/Type\\n<definition>`` blocks.
"""
from __future__ import annotations

import sys
from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from ..topics import MSGTYPES, PACKAGE

__all__ = ["PACKAGE", "VIBRATION", "STIFFNESS", "EXCITATION", "TRUTH", "IMU",
           "JOINT_STATE", "CLOCK", "DIAGNOSTICS", "FIX", "typestore", "message_definition",
           "type_hash", "own_types", "msg_dir", "store_for",
           "definition_hash"]

SOURCE_MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"

# the twin's message types (:mod:`roller_twin.topics`, the one table) and the measured input's
VIBRATION, STIFFNESS, EXCITATION, TRUTH, CLOCK, DIAGNOSTICS, FIX = (
    MSGTYPES[k] for k in ("vibration", "estimate", "command", "truth", "clock", "diagnostics", "fix"))
IMU = "sensor_msgs/msg/Imu"
JOINT_STATE = "sensor_msgs/msg/JointState"

_SEPARATOR = "=" * 80


def msg_dir() -> Path:
    """Directory of the roller_twin_msgs ``.msg`` files (search order in the module docstring)."""
    if any(SOURCE_MSG_DIR.glob("*.msg")):
        return SOURCE_MSG_DIR
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            return Path(get_package_share_directory(PACKAGE)) / "msg"
        except (PackageNotFoundError, LookupError, ValueError, OSError):
            pass
    except ImportError:
        pass
    return Path(sys.prefix) / "share" / PACKAGE / "msg"


@lru_cache(maxsize=1)
def own_types() -> dict[str, str]:
    """``{'roller_twin_msgs/msg/Name': msg text}`` of the installed (or source) definitions."""
    where = msg_dir()
    files = sorted(where.glob("*.msg"))
    if not files:
        raise OSError(f"no roller_twin_msgs message definitions found (looked in {SOURCE_MSG_DIR}, "
                      f"the ament index and {where}): build and install the interface package "
                      "msg_defs/ (make setup, or colcon build)")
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


def _parse_definition(typename: str, definition: str) -> dict:
    """rosbags types of a ros2msg schema text (the type, then its ``MSG:`` dependency blocks)."""
    chunks = definition.split("\n" + _SEPARATOR + "\n")
    types = dict(get_types_from_msg(chunks[0], typename))
    for chunk in chunks[1:]:
        head, _, body = chunk.partition("\n")
        if head.startswith("MSG: "):
            name = head[5:].strip()
            if "/msg/" not in name and name.count("/") == 1:
                pkg, base = name.split("/")
                name = f"{pkg}/msg/{base}"
            types.update(get_types_from_msg(body, name))
    return types


@lru_cache(maxsize=64)
def _schema_store(typename: str, definition: str) -> tuple[str, Typestore]:
    """(RIHS01 hash, type store) of ``typename`` exactly as ``definition`` declares it."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = _parse_definition(typename, definition)
    store.register({k: v for k, v in types.items() if k == typename or k not in store.types})
    return store.hash_rihs01(typename), store


_BY_HASH: dict[str, Typestore] = {}


def definition_hash(typename: str, definition: str) -> str:
    """RIHS01 type hash of ``typename`` as the schema text ``definition`` declares it."""
    return _schema_store(typename, definition)[0]


def store_for(typename: str, definition: str = "") -> Typestore:
    """The type store to decode ``typename`` recorded with the embedded schema ``definition``.

    The shared :func:`typestore` when the schema is today's (same RIHS01 hash) or absent; else a
    store built from the bag's own schema, one per type hash. A schema that does not parse gives
    the shared store (decoding then fails on the bytes, and the caller reports it)."""
    if not definition:
        return typestore()
    try:
        digest, store = _schema_store(typename, definition)
    except Exception:  # noqa: BLE001 - rosbags raises several parser error types
        return typestore()
    try:
        if typename in typestore().types and digest == type_hash(typename):
            return typestore()
    except OSError:      # our own definitions are not installed: the bag's schema is all we have
        pass
    return _BY_HASH.setdefault(digest, store)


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
