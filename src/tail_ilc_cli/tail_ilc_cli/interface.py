"""``ros2 interface show TYPE`` (the interface file as installed, share/PKG/msg|srv|action,
every field of a nested message type expanded below it, indented by a tab), and
``interface list|packages|package`` from the ament index (resource type
rosidl_interfaces, as ros2interface reads it), ``interface proto`` (a default message's
YAML)."""
from __future__ import annotations

import os
from pathlib import Path

from tail_ilc_bags.ros2msg import UnknownType, interface_file, nested_type

SUFFIX = {"msg": ".msg", "srv": ".srv", "action": ".action"}


def _without_comment(line: str) -> str | None:
    """A line with its comment taken away (None: nothing left, as for a comment line or
    a blank one; ros2cli's --no-comments)."""
    text = line.strip()
    if not text or text.startswith("#"):
        return None
    cut = text.find(" #") if " #" in text else text.find("\t#")
    return (text[:cut].rstrip() if cut >= 0 else text) or None


def show(type_name: str, comments: bool = True, nested_comments: bool = False,
         indent: str = "", seen: tuple = ()) -> str:
    """ros2cli's show: the file, each nested type expanded below its field one tab in;
    comments of the top level only by default (--all-comments: also nested ones;
    --no-comments: none, and no blank lines)."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or parts[1] not in SUFFIX:
        raise ValueError(f"{type_name!r}: expected package/msg|srv|action/Name")
    try:
        path = interface_file("/".join(parts), SUFFIX[parts[1]])
    except UnknownType as exc:
        raise LookupError(f"Unknown interface {type_name!r} ({exc})") from exc
    lines = []
    for line in path.read_text().splitlines():
        text = line.rstrip() if comments else _without_comment(line)
        if text is not None:
            lines.append(indent + text if text else "")
        nested = nested_type(line, parts[0])
        if nested and nested not in seen:
            inner = show(nested, nested_comments, nested_comments, indent + "\t",
                         (*seen, nested))
            if inner:
                lines.append(inner)
    return "\n".join(lines)


def interfaces() -> dict[str, list[str]]:
    """Package -> its interface types 'pkg/msg/Name', sorted (first prefix wins)."""
    found: dict[str, list[str]] = {}
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        index = Path(prefix, "share", "ament_index", "resource_index", "rosidl_interfaces")
        if not prefix or not index.is_dir():
            continue
        for entry in sorted(index.iterdir()):
            if entry.name in found:
                continue
            names = {line.strip().rsplit(".", 1)[0] for line in entry.read_text().splitlines()
                     if line.strip()}
            found[entry.name] = sorted(f"{entry.name}/{n}" for n in names)
    return found


def prototype(type_name: str) -> str:
    """ros2interface's interface_to_yaml: the YAML of a default message (a service's
    request, an action's goal), ready to edit into a ``pub``, ``call`` or ``send_goal``."""
    from tail_ilc_cli.message_yaml import message_class, message_to_yaml
    cls = message_class(type_name)
    instance = cls.Goal() if hasattr(cls, "Goal") else cls.Request() if hasattr(
        cls, "Request") else cls()
    return message_to_yaml(instance)
