"""Settings declared once: a dataclass field carries its default, unit, description and
allowed range, and everything else is derived from it: the check of a value
(``check_declared``), the ROS parameter descriptors (``tail_ilc_common.params.
specs_from``) and the params-file reference a package installs (``yaml_reference``).

    mass: float = declare(8.0, "nominal mover mass", "kg", "> 0 kg", lambda v, p: v > 0)
"""
from __future__ import annotations

import math
import textwrap
from collections.abc import Callable
from dataclasses import MISSING, dataclass, field, fields
from typing import Any

import yaml


@dataclass(frozen=True)
class Declared:
    """What a field is: ``description`` [``unit``]; allowed when ``ok(value, whole)``
    (``limit`` says so in words); ``ros_range`` is the inclusive range a ROS parameter
    descriptor carries; ``section`` opens a heading in the reference before it; ``row``
    values of a sequence per line there; ``read_only``: fixed while a node runs."""

    description: str
    unit: str = ""
    limit: str = ""
    ok: Callable[[Any, Any], bool] | None = None
    ros_range: tuple[float, float] | None = None
    section: str = ""
    row: int = 0
    read_only: bool = False


def declare(default, description: str, unit: str = "", limit: str = "",
            ok: Callable[[Any, Any], bool] | None = None, *,
            ros_range: tuple[float, float] | None = None, section: str = "",
            row: int = 0, read_only: bool = False):
    """A dataclass field with its declaration in the metadata (a ``ros_range`` alone is
    also the check: lo <= value <= hi)."""
    if ros_range is not None and ok is None:
        lo, hi = ros_range
        ok = lambda v, p: finite(v) and lo <= v <= hi  # noqa: E731
        limit = limit or f"in [{lo:g}, {hi:g}]"
    return field(default=default, metadata={"declared": Declared(
        description, unit, limit, ok, ros_range, section, row, read_only)})


def declared(cls) -> dict[str, Declared]:
    """Field name -> its declaration, in field order (every field must have one)."""
    out = {}
    for f in fields(cls):
        if "declared" not in f.metadata:
            raise TypeError(f"{cls.__name__}.{f.name} is not declared (use declare())")
        out[f.name] = f.metadata["declared"]
    return out


def defaults(cls) -> dict[str, Any]:
    """Field name -> its default."""
    return {f.name: f.default for f in fields(cls) if f.default is not MISSING}


def finite(values) -> bool:
    """Every number of a scalar or sequence is finite (False for what is not a number)."""
    try:
        seq = values if isinstance(values, (list, tuple)) else [values]
        return all(not isinstance(v, bool) and math.isfinite(float(v)) for v in seq)
    except (TypeError, ValueError):
        return False


def check_declared(obj) -> None:
    """Raise ValueError naming the first field whose value its declaration refuses:
    ``parameter NAME = VALUE: must be LIMIT`` (or the check's own message, when it
    raises one that starts with ``parameter NAME``)."""
    for name, decl in declared(type(obj)).items():
        if decl.ok is None:
            continue
        value = getattr(obj, name)
        try:
            allowed = bool(decl.ok(value, obj))
        except ValueError as exc:
            if str(exc).startswith(f"parameter {name}"):
                raise  # the check named the field and what is wrong itself
            allowed = False
        except (TypeError, IndexError, ZeroDivisionError):
            allowed = False
        if not allowed:
            raise ValueError(f"parameter {name} = {value!r}: must be {decl.limit}")


def _scalar(value) -> str:
    return yaml.safe_dump(value, default_flow_style=True).splitlines()[0]


def _value(value, row: int, indent: int) -> str:
    if not isinstance(value, (list, tuple)):
        return _scalar(value)
    items = [_scalar(v) for v in value]
    if not row or len(items) <= row:
        return "[" + ", ".join(items) + "]"
    lines = [", ".join(items[i:i + row]) for i in range(0, len(items), row)]
    pad = " " * indent
    return "[\n" + ",\n".join(pad + line for line in lines) + "]"


def yaml_reference(cls, header: str, section: str | None = "/**") -> str:
    """A ROS params file of every field's default under ``section`` (None: a plain
    mapping), each with its description, unit and limit as a comment, and ``header``
    (comment lines) on top."""
    lines = [f"# {line}".rstrip() for line in header.strip("\n").splitlines()]
    pad = "    " if section else ""
    if section:
        lines += [f'"{section}":', "  ros__parameters:"]
    values = defaults(cls)
    for name, decl in declared(cls).items():
        if decl.section:
            lines += textwrap.wrap(f"--- {decl.section} ---", 90 - len(pad),
                                   initial_indent=pad + "# ", subsequent_indent=pad + "# ",
                                   break_on_hyphens=False)
        note = decl.description + (f" [{decl.unit}]" if decl.unit else "")
        if decl.limit:
            note += f"; {decl.limit}"
        if decl.read_only:
            note += " (read-only)"
        lines += textwrap.wrap(f"{name}: {note}", 90 - len(pad), initial_indent=pad + "# ",
                               subsequent_indent=pad + "#   ", break_on_hyphens=False)
        lines.append(f"{pad}{name}: {_value(values[name], decl.row, len(pad) + 2)}")
    return "\n".join(lines) + "\n"
