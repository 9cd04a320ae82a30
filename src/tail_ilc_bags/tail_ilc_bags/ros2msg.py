"""Message definitions and type hashes as rosbag2 writes them into MCAP (no rclpy):
the ``ros2msg`` schema text of a type with every nested type appended, and the RIHS01
type hash from the interface package's generated ``<Type>.json``."""
from __future__ import annotations

import json
import re
from functools import cache
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

SEPARATOR = "=" * 80
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
              "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring"}


class UnknownType(LookupError):
    """No definition of this message type is installed."""


def interface_file(type_name: str, suffix: str) -> Path:
    """The installed interface file share/PKG/KIND/Name<suffix> of 'PKG/KIND/Name'."""
    try:
        package, kind, name = type_name.split("/")
    except ValueError:
        raise UnknownType(f"{type_name!r} is not a 'pkg/msg/Type' name") from None
    try:
        share = Path(get_package_share_directory(package))
    except PackageNotFoundError:
        raise UnknownType(f"package of {type_name} not installed") from None
    path = share / kind / f"{name}{suffix}"
    if not path.exists():
        raise UnknownType(f"{path} not found")
    return path


def _strip(text: str) -> str:
    """The definition without comments and blank lines."""
    lines = (line.split("#", 1)[0].rstrip() for line in text.splitlines())
    return "\n".join(line for line in lines if line.strip())


def nested_type(line: str, package: str) -> str | None:
    """The full 'pkg/msg/Type' of the field a definition line declares (comments
    stripped); None for a primitive, a constant or no field."""
    parts = line.split("#", 1)[0].split()
    if len(parts) < 2 or "=" in parts[1]:
        return None  # constants are primitives
    base = re.sub(r"\[.*\]$", "", parts[0]).split("<=")[0]
    if base in PRIMITIVES:
        return None
    if "/" not in base:
        base = "std_msgs/Header" if base == "Header" else f"{package}/{base}"
    pkg, name = base.split("/")[0], base.split("/")[-1]
    return f"{pkg}/msg/{name}"


def _nested(text: str, package: str) -> list[str]:
    """Non-primitive field types of a definition, as full 'pkg/msg/Type' names."""
    return [t for t in (nested_type(line, package) for line in text.splitlines()) if t]


def _with_nested(main: str, package: str, seen: set[str]) -> str:
    """``main`` (a stripped definition), then each nested type once as
    '====...\\nMSG: pkg/Type\\n<definition>' (depth-first, as rosbag2 does)."""
    parts = [main]
    stack = list(reversed(_nested(main, package)))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.add(dep)
        text = _strip(interface_file(dep, ".msg").read_text())
        pkg, _, name = dep.split("/")
        parts.append(f"{SEPARATOR}\nMSG: {pkg}/{name}\n{text}")
        stack.extend(reversed(_nested(text, pkg)))
    return "\n".join(parts) + "\n"


@cache
def message_definition(type_name: str) -> str:
    """The ros2msg schema text of a message type: its definition and its nested types."""
    main = _strip(interface_file(type_name, ".msg").read_text())
    return _with_nested(main, type_name.split("/")[0], {type_name})


@cache
def service_definitions(type_name: str) -> tuple[str, str]:
    """The ros2msg schema texts of a service type's request and response ('pkg/srv/Name':
    the two halves of Name.srv, each with its nested types)."""
    text = interface_file(type_name, ".srv").read_text()
    halves = re.split(r"^---\s*$", text, maxsplit=1, flags=re.MULTILINE)
    if len(halves) != 2:
        raise UnknownType(f"{type_name}: no '---' between request and response")
    package = type_name.split("/")[0]
    return tuple(_with_nested(_strip(h), package, set()) for h in halves)


@cache
def type_hash(type_name: str) -> str:
    """The RIHS01 hash of a type (from its generated .json), '' when not found."""
    try:
        doc = json.loads(interface_file(type_name, ".json").read_text())
    except (UnknownType, ValueError):
        return ""
    for entry in doc.get("type_hashes", []):
        if entry.get("type_name") == type_name:
            return entry.get("hash_string", "")
    return ""
