"""``ros2 interface show TYPE``: the interface file as installed (share/PKG/msg|srv|action),
every field of a nested message type expanded below it, indented by a tab."""
from __future__ import annotations

from tail_ilc_common.ros2msg import UnknownType, interface_file, nested_type

SUFFIX = {"msg": ".msg", "srv": ".srv", "action": ".action"}


def show(type_name: str, indent: str = "", seen: tuple = ()) -> str:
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
        lines.append(indent + line)
        nested = nested_type(line, parts[0])
        if nested and nested not in seen:
            lines.append(show(nested, indent + "\t", (*seen, nested)))
    return "\n".join(lines)
