"""Reading the ``ros__parameters`` of a params file without ROS."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from tail_ilc_core.ament_index import package_prefix


def config_file(package: str, filename: str, module_file: str) -> Path:
    """config/<filename> of ``package``: the installed share folder's, or (no ament
    index, e.g. a test run from the source tree) the one beside the package's modules
    (``module_file`` is the caller's ``__file__``)."""
    prefix = package_prefix(package)
    if prefix is not None:
        return Path(prefix) / "share" / package / "config" / filename
    return Path(module_file).resolve().parents[1] / "config" / filename


def load_defaults(path: str | Path) -> dict[str, Any]:
    """The ``ros__parameters`` of the single node section of a params file."""
    with open(path, encoding="utf-8") as stream:
        data = yaml.safe_load(stream)
    if not isinstance(data, dict) or len(data) != 1:
        raise ValueError(f"{path}: expected one node section with ros__parameters")
    (section,) = data.values()
    if not isinstance(section, dict) or "ros__parameters" not in section:
        raise ValueError(f"{path}: the node section has no ros__parameters")
    return dict(section["ros__parameters"])
