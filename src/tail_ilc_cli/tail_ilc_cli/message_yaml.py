"""Any ROS message as YAML and back, from its fields (what ros2cli does with
rosidl_runtime_py, which has no PyPI wheel; its convert.py, jazzy, field by field):
``message_to_yaml`` and ``message_to_csv`` for echo, send_goal's feedback and result,
``set_message_fields`` for call and send_goal, ``message_class`` to import a type."""
from __future__ import annotations

import array
import importlib
import sys
from functools import partial
from typing import Any

import numpy as np
import yaml


def message_class(type_name: str):
    """The class of 'pkg/msg/Type' (or 'pkg/Type', 'pkg/srv/Type', 'pkg/action/Type')."""
    parts = type_name.strip().split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"type {type_name!r}: expected package/msg/Type")
    package, kind, name = parts
    try:
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"type {type_name!r} is not installed ({exc})") from exc


def _type_name(t) -> str:
    """rosidl_runtime_py's name of a field's element type (double, string, pkg/msg/T)."""
    from rosidl_parser import definition as d
    if isinstance(t, d.BasicType):
        return t.typename
    if isinstance(t, d.AbstractString):
        return "string"
    if isinstance(t, d.AbstractWString):
        return "wstring"
    if isinstance(t, d.NamespacedType):
        return "/".join(t.namespaced_name())
    return getattr(t, "name", "unknown")


def _abbreviated(value, field_type) -> str:
    """--no-arr's text for an array field, as rosidl_runtime_py writes it."""
    from rosidl_parser import definition as d
    name = _type_name(field_type.value_type)
    if isinstance(field_type, d.Array):
        return f"<array type: {name}[{field_type.size}]>"
    if isinstance(field_type, d.BoundedSequence):
        return f"<sequence type: {name}[{field_type.maximum_size}], length: {len(value)}>"
    return f"<sequence type: {name}, length: {len(value)}>"


def _convert(value, field_type=None, truncate: int | None = None, no_arr: bool = False,
             no_str: bool = False):
    """rosidl_runtime_py.convert._convert_value: a field's value for YAML."""
    if isinstance(value, bytes):
        cut = truncate is not None and len(value) > truncate
        text = "".join(chr(c) for c in (value[:truncate] if cut else value))
        return text + "..." if cut else text
    if isinstance(value, str):
        if no_str:
            return f"<string length: <{len(value)}>>"
        return value[:truncate] + "..." if truncate is not None and len(value) > truncate \
            else value
    if isinstance(value, (list, tuple, array.array, np.ndarray)):
        if no_arr and field_type is not None:
            return _abbreviated(value, field_type)
        cut = truncate is not None and len(value) > truncate
        items = [_convert(v, None, truncate, no_arr, no_str)
                 for v in (value[:truncate] if cut else value)]
        return items + ["..."] if cut else items
    if isinstance(value, np.generic):
        return value.item()
    if not isinstance(value, (bool, float, int)):
        return message_to_ordered(value, truncate, no_arr, no_str)
    return value


def message_to_ordered(msg, truncate: int | None = None, no_arr: bool = False,
                       no_str: bool = False) -> dict:
    """{field: value} in declaration order, nested messages as mappings
    (rosidl_runtime_py's message_to_ordereddict)."""
    return {name: _convert(getattr(msg, name), t, truncate, no_arr, no_str)
            for name, t in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES,
                               strict=True)}


class _MessageDumper(yaml.SafeDumper):
    """rosidl_runtime_py's dumper: a message is a mapping node of no given style, so it
    stays in block style also with ``flow_style`` (which then reaches the arrays only)."""


_MessageDumper.add_representer(dict, lambda dumper, data: yaml.nodes.MappingNode(
    "tag:yaml.org,2002:map", [(dumper.represent_data(k), dumper.represent_data(v))
                              for k, v in data.items()]))


def message_to_yaml(msg, truncate: int | None = None, no_arr: bool = False,
                    no_str: bool = False, flow_style: bool = False) -> str:
    """A message as ros2cli prints it (rosidl_runtime_py's message_to_yaml)."""
    return yaml.dump(message_to_ordered(msg, truncate, no_arr, no_str), Dumper=_MessageDumper,
                     allow_unicode=True, width=sys.maxsize, default_flow_style=flow_style)


def message_to_csv(msg, truncate: int | None = None, no_arr: bool = False,
                   no_str: bool = False) -> str:
    """``--csv``: every field, recursively, comma separated (rosidl_runtime_py)."""
    def text(value, field_type=None) -> str:
        if isinstance(value, (list, tuple, array.array, np.ndarray)):
            if no_arr and field_type is not None:
                return _abbreviated(value, field_type)
            parts = []
            for i, v in enumerate(value):
                if truncate is not None and i >= truncate:
                    parts.append("...")
                    break
                parts.append(text(v))
            return ",".join(parts)
        if isinstance(value, (bool, bytes, float, int, str, np.number)):
            if no_str and isinstance(value, str):
                return f"<string length: <{len(value)}>>"
            if isinstance(value, (bytes, str)) and truncate is not None and \
                    len(value) > truncate:
                value = value[:truncate] + (b"..." if isinstance(value, bytes) else "...")
            return str(value)
        return message_to_csv(value, truncate, no_arr, no_str)
    return ",".join(text(getattr(msg, name), t) for name, t in zip(
        msg.get_fields_and_field_types(), msg.SLOT_TYPES, strict=True))


def field(msg, path: str):
    """The value at 'a.b.c' (LookupError as ros2cli words it: "Invalid field")."""
    value = msg
    for part in path.split("."):
        try:
            value = getattr(value, part)
        except AttributeError as exc:
            raise LookupError(f"Invalid field '{path}': {exc}") from exc
    return value


def _element_class(type_string: str):
    """The message class of a field type like 'sequence<pkg/Type>', 'pkg/Type[3]'."""
    inner = type_string
    if inner.startswith("sequence<"):
        inner = inner[len("sequence<"):].split(",")[0].rstrip(">")
    inner = inner.split("[")[0]
    return message_class(inner) if "/" in inner else None


def set_message_fields(msg, values: dict[str, Any], stamps: bool = False) -> list:
    """Set the fields named in ``values`` (a mapping from YAML), recursively; ValueError
    naming a field that does not exist or a value of the wrong kind. With ``stamps``
    (``topic pub``: rosidl_runtime_py's expand_header_auto and expand_time_now), a
    std_msgs/Header given as ``auto`` and a builtin_interfaces/Time given as ``now`` are
    left for the returned setters, each to be called with the time of every publish."""
    if not isinstance(values, dict):
        raise ValueError(f"{type(msg).__name__}: expected a mapping of fields, got "
                         f"{values!r}")
    types = msg.get_fields_and_field_types()
    setters: list = []
    for name, value in values.items():
        if name not in types:
            raise ValueError(f"{type(msg).__name__} has no field {name!r} (fields: "
                             f"{', '.join(types)})")
        current = getattr(msg, name)
        if stamps and types[name] == "std_msgs/Header" and value == "auto":
            setters.append(partial(setattr, current, "stamp"))
            continue
        if stamps and types[name] == "builtin_interfaces/Time" and value == "now":
            setters.append(partial(setattr, msg, name))
            continue
        try:
            if hasattr(current, "get_fields_and_field_types"):
                setters += set_message_fields(current, value, stamps)
                continue
            element = _element_class(types[name])
            if element is not None:
                items = []
                for v in value:
                    item = element()
                    setters += set_message_fields(item, v, stamps)
                    items.append(item)
                setattr(msg, name, items)
            else:
                setattr(msg, name, value)
        except (TypeError, AssertionError, AttributeError) as exc:
            raise ValueError(f"field {name!r} ({types[name]}): cannot take {value!r} "
                             f"({exc})") from exc
    return setters


def parse_values(text: str | None) -> dict:
    """The YAML of a request or goal on the command line ('' or None: no fields)."""
    if not text:
        return {}
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"values: not YAML ({exc})") from exc
    return values or {}
