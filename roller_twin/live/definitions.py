"""ROS 2 message definitions from the installed interface packages, as rosbag2 and
foxglove_bridge give them (no rclpy; the bridge's schemas).

The definition of ``pkg/msg/Type`` is the text of ``share/pkg/msg/Type.msg`` (comments kept),
found through the ament index (``ament_index_python``: a colcon workspace, a system ROS, a
venv with ``AMENT_PREFIX_PATH``), else in ``<sys.prefix>/share`` (the venv of ``make setup``,
where the PyPI wheels and ``roller_twin_msgs`` install their share directories). Its full
``ros2msg`` text, as rosbag2 embeds it in an MCAP schema (``LocalMessageDefinitionSource``),
is that text followed, depth first and each type once, by every message type it uses, each as

    \\n================================================================================
    MSG: pkg/Type
    <text of pkg/Type.msg>

in the sorted order of each definition's dependencies (the field types that are not
primitives; a type without a package is in the same package as the file naming it).
"""
from __future__ import annotations

import re
import sys
from functools import lru_cache
from pathlib import Path

__all__ = ["SEPARATOR", "msg_path", "msg_text", "dependencies", "ros2msg_definition", "DefinitionError"]

SEPARATOR = "=" * 80
#: primitive field types of the ROS 2 .msg format (no dependency)
PRIMITIVES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
                        "int32", "uint32", "int64", "uint64", "string", "wstring"})
# a field line: type (maybe pkg/Type, bounded string, array), then a name (rosbag2's expression)
_FIELD = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:<=[0-9]+)?(?:\[(?:<=)?[0-9]*\])?\s+[a-zA-Z0-9_]+")


class DefinitionError(LookupError):
    """No installed definition for a message type (the package or its .msg file is missing)."""


def _split(msgtype: str) -> tuple[str, str]:
    parts = msgtype.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise DefinitionError(f"{msgtype!r} is not a message type (pkg/msg/Type)")


def _share_dirs(package: str) -> list[Path]:
    dirs = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            dirs.append(Path(get_package_share_directory(package)))
        except (PackageNotFoundError, LookupError, ValueError, OSError):
            pass
    except ImportError:
        pass
    dirs.append(Path(sys.prefix) / "share" / package)
    return dirs


def msg_path(msgtype: str) -> Path:
    """The installed ``.msg`` file of ``msgtype`` (DefinitionError if there is none)."""
    package, name = _split(msgtype)
    tried = []
    for share in _share_dirs(package):
        path = share / "msg" / f"{name}.msg"
        if path.is_file():
            return path
        tried.append(str(path))
    raise DefinitionError(f"no installed definition of {package}/msg/{name} (looked for {', '.join(tried)})")


@lru_cache(maxsize=None)
def msg_text(msgtype: str) -> str:
    """The text of the installed ``.msg`` file of ``msgtype``."""
    return msg_path(msgtype).read_text()


def dependencies(text: str, package: str) -> list[str]:
    """Sorted ``pkg/Type`` names of the non-primitive field types in a .msg text."""
    deps = set()
    for match in _FIELD.finditer(text):
        kind = match.group(1)
        if kind in PRIMITIVES:
            continue
        deps.add(kind if "/" in kind else f"{package}/{kind}")
    return sorted(deps)


@lru_cache(maxsize=None)
def ros2msg_definition(msgtype: str) -> str:
    """The full ros2msg definition of ``msgtype`` from the installed packages (module docstring)."""
    seen: set[str] = set()

    def full(name: str) -> str:
        package, _ = _split(name)
        text = msg_text(name)
        out = text
        for dep in dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                out += f"\n{SEPARATOR}\nMSG: {dep}\n" + full(dep)
        return out

    return full(msgtype)
