"""``ros2 interface show TYPE``: the interface file as installed (share/PKG/msg|srv|action),
every field of a nested message type expanded below it, indented by a tab."""
from __future__ import annotations

from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
              "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring"}
SUFFIX = {"msg": ".msg", "srv": ".srv", "action": ".action"}


def interface_file(type_name: str) -> Path:
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or parts[1] not in SUFFIX:
        raise ValueError(f"{type_name!r}: expected package/msg|srv|action/Name")
    package, kind, name = parts
    try:
        share = Path(get_package_share_directory(package))
    except PackageNotFoundError as exc:
        raise LookupError(f"Unknown package {package!r}") from exc
    path = share / kind / f"{name}{SUFFIX[kind]}"
    if not path.is_file():
        raise LookupError(f"Could not find the interface {path}")
    return path


def _nested(type_token: str, package: str) -> str | None:
    """The msg type of a field's type token, None for a primitive."""
    base = type_token.split("[")[0].split("<=")[0]
    if base in PRIMITIVES or base.startswith(("string", "wstring")):
        return None
    return base if "/" in base else f"{package}/{base}"


def show(type_name: str, indent: str = "", seen: tuple = ()) -> str:
    path = interface_file(type_name)
    package = path.parent.parent.name
    lines = []
    for line in path.read_text().splitlines():
        lines.append(indent + line)
        code = line.split("#", 1)[0].strip()
        if not code or code == "---" or "=" in code.split()[-1]:
            continue
        tokens = code.split()
        if len(tokens) < 2:
            continue
        nested = _nested(tokens[0], package)
        if nested and nested not in seen:
            lines.append(show(nested, indent + "\t", (*seen, nested)))
    return "\n".join(lines)
