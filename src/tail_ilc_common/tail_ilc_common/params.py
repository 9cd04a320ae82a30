"""Declared ROS parameters whose defaults live in a package's ``config/*.yaml``.

The YAML file has the ``ros__parameters`` layout of a ROS params file (so it can also be
passed with ``--ros-args --params-file``). Each parameter needs a ``ParamSpec`` (its
description and range): written in the node module, or derived from a dataclass declared
with ``tail_ilc_core.declared`` (``specs_from``; its YAML is generated from the same
declarations). A parameter in one place and not the other is an error, so the two
cannot drift apart. Command-line overrides
(``--ros-args -p name:=value``) win over the file, as with any declared parameter.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ament_index_python.packages import get_package_share_directory
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from tail_ilc_core.config import load_defaults
from tail_ilc_core.declared import declared


@dataclass(frozen=True)
class ParamSpec:
    """Description and inclusive range of one parameter (range only for numbers)."""

    description: str
    min: float | None = None
    max: float | None = None
    read_only: bool = False


def specs_from(cls, read_only: bool = False) -> dict[str, ParamSpec]:
    """The ParamSpecs of a dataclass declared with ``tail_ilc_core.declared``: its
    description with unit and limit, and the declared ROS range."""
    specs = {}
    for name, decl in declared(cls).items():
        text = decl.description + (f" [{decl.unit}]" if decl.unit else "")
        text += f"; {decl.limit}" if decl.limit else ""
        lo, hi = decl.ros_range or (None, None)
        specs[name] = ParamSpec(text, lo, hi, read_only or decl.read_only)
    return specs


def package_config(package: str, filename: str) -> Path:
    """Path of ``config/<filename>`` in the installed share folder of ``package``."""
    return Path(get_package_share_directory(package)) / "config" / filename


def _descriptor(name: str, default: Any, spec: ParamSpec) -> ParameterDescriptor:
    desc = ParameterDescriptor(name=name, description=spec.description, read_only=spec.read_only)
    if spec.min is not None or spec.max is not None:
        if isinstance(default, bool) or not isinstance(default, (int, float)):
            raise ValueError(f"parameter {name}: a range needs a numeric default, got {default!r}")
        if isinstance(default, int):
            desc.integer_range = [IntegerRange(
                from_value=int(spec.min if spec.min is not None else -(2**62)),
                to_value=int(spec.max if spec.max is not None else 2**62), step=1)]
        else:
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(spec.min if spec.min is not None else -1e300),
                to_value=float(spec.max if spec.max is not None else 1e300), step=0.0)]
    return desc


def declare_parameters(node, package: str, filename: str,
                       specs: dict[str, ParamSpec]) -> dict[str, Any]:
    """Declare every parameter of ``config/<filename>`` on ``node``; return their values."""
    path = package_config(package, filename)
    defaults = load_defaults(path)
    missing = sorted(set(specs) - set(defaults))
    unknown = sorted(set(defaults) - set(specs))
    if missing or unknown:
        raise ValueError(f"{path}: parameters without default {missing}, without spec {unknown}")
    for name, spec in specs.items():
        node.declare_parameter(name, defaults[name], _descriptor(name, defaults[name], spec))
    return {name: node.get_parameter(name).value for name in specs}
