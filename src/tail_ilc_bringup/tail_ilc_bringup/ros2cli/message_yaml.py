"""Any ROS message as YAML and back, from its fields (what ros2cli does with
rosidl_runtime_py, which has no PyPI wheel): ``message_to_ordered`` for echo,
``set_message_fields`` for call and send_goal, ``message_class`` to import a type."""
from __future__ import annotations

import array
import importlib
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


def _plain(value, no_arr: bool, truncate: int | None):
    if hasattr(value, "get_fields_and_field_types"):
        return message_to_ordered(value, no_arr, truncate)
    if isinstance(value, (array.array, np.ndarray, list, tuple)):
        of_messages = len(value) and hasattr(value[0], "get_fields_and_field_types")
        if no_arr and not of_messages:
            return f"<sequence type: {type(value).__name__}, length: {len(value)}>"
        items = list(value.tolist() if hasattr(value, "tolist") else value)
        if truncate is not None and len(items) > truncate:
            items = items[:truncate] + ["..."]
        return [_plain(v, no_arr, truncate) for v in items]
    if isinstance(value, bytes):  # a byte / uint8 field: its value
        return value[0] if len(value) == 1 else list(value)
    if isinstance(value, str) and truncate is not None and len(value) > truncate:
        return value[:truncate] + "..."
    if isinstance(value, np.generic):
        return value.item()
    return value


def message_to_ordered(msg, no_arr: bool = False, truncate: int | None = None) -> dict:
    """{field: value} in declaration order, nested messages as mappings."""
    return {name: _plain(getattr(msg, name), no_arr, truncate)
            for name in msg.get_fields_and_field_types()}


def message_to_yaml(msg, no_arr: bool = False, truncate: int | None = None) -> str:
    """A message, or any field value of one (a nested message, a sequence, a number), as
    YAML."""
    return yaml.safe_dump(_plain(msg, no_arr, truncate), sort_keys=False,
                          default_flow_style=False, width=1000)


def field(msg, path: str):
    """The value at 'a.b.c' (KeyError naming the part that is not a field)."""
    value = msg
    for part in path.split("."):
        if not hasattr(value, "get_fields_and_field_types") or \
                part not in value.get_fields_and_field_types():
            raise KeyError(f"--field {path!r}: {part!r} is not a field here")
        value = getattr(value, part)
    return value


def _element_class(type_string: str):
    """The message class of a field type like 'sequence<pkg/Type>', 'pkg/Type[3]'."""
    inner = type_string
    if inner.startswith("sequence<"):
        inner = inner[len("sequence<"):].split(",")[0].rstrip(">")
    inner = inner.split("[")[0]
    return message_class(inner) if "/" in inner else None


def set_message_fields(msg, values: dict[str, Any]) -> None:
    """Set the fields named in ``values`` (a mapping from YAML), recursively; ValueError
    naming a field that does not exist or a value of the wrong kind."""
    if not isinstance(values, dict):
        raise ValueError(f"{type(msg).__name__}: expected a mapping of fields, got "
                         f"{values!r}")
    types = msg.get_fields_and_field_types()
    for name, value in values.items():
        if name not in types:
            raise ValueError(f"{type(msg).__name__} has no field {name!r} (fields: "
                             f"{', '.join(types)})")
        current = getattr(msg, name)
        try:
            if hasattr(current, "get_fields_and_field_types"):
                set_message_fields(current, value)
                continue
            element = _element_class(types[name])
            if element is not None:
                items = []
                for v in value:
                    item = element()
                    set_message_fields(item, v)
                    items.append(item)
                setattr(msg, name, items)
            else:
                setattr(msg, name, value)
        except (TypeError, AssertionError, AttributeError) as exc:
            raise ValueError(f"field {name!r} ({types[name]}): cannot take {value!r} "
                             f"({exc})") from exc


def parse_values(text: str | None) -> dict:
    """The YAML of a request or goal on the command line ('' or None: no fields)."""
    if not text:
        return {}
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"values: not YAML ({exc})") from exc
    return values or {}
