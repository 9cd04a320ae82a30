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
from dataclasses import MISSING, dataclass, field, fields, is_dataclass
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


def check_declared(obj, prefix: str = "") -> None:
    """Raise ValueError naming the first field whose value its declaration refuses:
    ``parameter NAME = VALUE: must be LIMIT`` (or the check's own message, when it
    raises one that starts with ``parameter NAME``); a field that holds declared settings
    of its own (a section) is checked field by field, named ``SECTION.NAME``."""
    for name, decl in declared(type(obj)).items():
        value = getattr(obj, name)
        if is_dataclass(value):
            check_declared(value, f"{prefix}{name}.")
            continue
        if decl.ok is None:
            continue
        try:
            allowed = bool(decl.ok(value, obj))
        except ValueError as exc:
            if str(exc).startswith(f"parameter {name}"):
                raise  # the check named the field and what is wrong itself
            allowed = False
        except (TypeError, IndexError, ZeroDivisionError):
            allowed = False
        if not allowed:
            raise ValueError(f"parameter {prefix}{name} = {value!r}: must be {decl.limit}")


def same_kind(name: str, default, value):
    """``value`` if it is of the kind of ``default`` (an int is a float too; a list is a
    tuple), else ValueError naming the setting."""
    if isinstance(default, tuple):
        if isinstance(value, (list, tuple)) and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            return tuple(value)
    elif isinstance(value, bool) == isinstance(default, bool) and (
            isinstance(value, type(default))
            or (isinstance(default, float) and isinstance(value, int))):
        return float(value) if isinstance(default, float) else value
    raise ValueError(f"{name}={value!r}: must be a {type(default).__name__} like "
                     f"{default!r}")


def settings_from(cls, given, where: str):
    """An instance of the declared settings ``cls``: its defaults, then ``given`` (name ->
    value), each of the kind of its default and within its declared range; a ValueError
    naming ``where``.NAME otherwise (an unknown name, another kind, a value out of range).
    The one check of a student's settings, whether they come from ``train --set`` or
    from a model's spec."""
    if not isinstance(given, dict):
        raise ValueError(f"{where}: a mapping of settings, got {type(given).__name__}")
    values = defaults(cls)
    for name, value in given.items():
        if name not in values:
            raise ValueError(f"{where}.{name}: unknown setting; known: "
                             f"{', '.join(values)}")
        values[name] = same_kind(f"{where}.{name}", values[name], value)
    out = cls(**values)
    check_declared(out, f"{where}.")
    return out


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
    lines += _reference_lines(cls, pad)
    return "\n".join(lines) + "\n"


def _reference_lines(cls, pad: str) -> list[str]:
    """The reference lines of ``cls``'s fields at indent ``pad``; a section (a field of
    declared settings) as a mapping of its own, its fields one level deeper."""
    lines = []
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
        if is_dataclass(values[name]):
            lines += [f"{pad}{name}:"] + _reference_lines(type(values[name]), pad + "  ")
        else:
            lines.append(f"{pad}{name}: {_value(values[name], decl.row, len(pad) + 2)}")
    return lines
