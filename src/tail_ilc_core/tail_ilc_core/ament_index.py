"""The ament index read with the standard library alone: which prefix on
AMENT_PREFIX_PATH holds a package (what ament_index_python and ros2run look up)."""
from __future__ import annotations

import os


def package_prefix(package: str) -> str | None:
    """First prefix on AMENT_PREFIX_PATH whose ament index registers ``package``
    (``share/ament_index/resource_index/packages/<package>``), or None."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        marker = os.path.join(prefix, "share", "ament_index", "resource_index", "packages",
                              package)
        if prefix and os.path.isfile(marker):
            return prefix
    return None
