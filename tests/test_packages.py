"""The package boundaries: every package declares in package.xml the packages it imports
(project, ROS and Python ones), nothing imports a package above it, and the ROS-free
cores stay ROS-free."""
import ast
import os
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from conftest import ROOT

SRC = ROOT / "src"
PYTHON_PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / "setup.py").exists())
PROJECT = set(PYTHON_PACKAGES) | {"tail_ilc_msgs"}
ROS_FREE = {"mmpa_model"}  # the whole package; other packages keep ROS in their node modules


def imported_top_levels(package: str) -> dict[str, set[str]]:
    """Top-level module name -> the files of ``package`` that import it."""
    found: dict[str, set[str]] = {}
    for path in sorted((SRC / package / package).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                found.setdefault(name.split(".")[0], set()).add(path.name)
    return found


def declared(package: str) -> set[str]:
    root = ET.parse(SRC / package / "package.xml").getroot()
    return {e.text.strip() for e in root if e.tag.endswith("depend") and e.text}


# rosdep keys whose Python module has another name than python3-<module>
ROSDEP_KEYS = {"yaml": "python3-yaml", "foxglove": "python3-foxglove-sdk"}


def rosdep_key(module: str) -> str:
    """The package.xml key of an imported top-level module: a ROS package (registered in
    the ament index) by its name, a Python package as python3-<name>."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix and (Path(prefix) / "share/ament_index/resource_index/packages" /
                       module).is_file():
            return module
    return ROSDEP_KEYS.get(module, f"python3-{module}")


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_every_imported_package_is_declared(package):
    """ROS and Python packages too: colcon, rosdep and a binary build see what it needs."""
    imports = imported_top_levels(package)
    outside = set(imports) - set(sys.stdlib_module_names) - PROJECT - {"__future__"}
    missing = {rosdep_key(m): sorted(imports[m]) for m in outside
               if rosdep_key(m) not in declared(package)}
    assert not missing, f"{package}/package.xml does not declare {missing}"


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_every_imported_project_package_is_declared(package):
    imports = imported_top_levels(package)
    used = (set(imports) & PROJECT) - {package}
    missing = {name: sorted(imports[name]) for name in used - declared(package)}
    assert not missing, f"{package}/package.xml does not declare {missing}"


def test_the_packages_form_layers_without_cycles():
    deps = {p: (set(imported_top_levels(p)) & PROJECT) - {p} for p in PYTHON_PACKAGES}
    order: list[str] = []
    while len(order) < len(deps):
        ready = sorted(p for p in deps if p not in order and deps[p] <= set(order) | {
            "tail_ilc_msgs"})
        assert ready, f"an import cycle among {sorted(set(deps) - set(order))}: {deps}"
        order += ready
    assert order.index("mmpa_model") < order.index("mmpa_sim")
    assert order.index("ilc_expert") < order.index("tail_ilc_ff") < order.index(
        "tail_ilc_bringup")


@pytest.mark.parametrize("package", sorted(ROS_FREE))
def test_the_model_package_needs_no_ros(package):
    ros = {"rclpy", "rcl_interfaces", "tail_ilc_msgs", "geometry_msgs", "builtin_interfaces",
           "ament_index_python"}
    imports = imported_top_levels(package)
    assert not {name: sorted(imports[name]) for name in ros & set(imports)}
    assert "rclpy" not in declared(package)


def layout_rows() -> dict[str, str]:
    """README's Layout table: package -> the text of its row."""
    text = (ROOT / "README.md").read_text()
    table = text[text.index("## Layout"):].split("\n\n")[1]
    rows = {}
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 2 and cells[0].startswith("`src/"):
            rows[cells[0].strip("`").removeprefix("src/")] = cells[1]
    return rows


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_readme_layout_names_every_module_and_only_those(package):
    """The Layout table is the map: each module of a package is in the package's row,
    and every module the row names exists."""
    import re

    row = layout_rows()[package]
    named = set(re.findall(r"`(?:[\w/]+/)?(\w+\.py)`", row))
    modules = {p.name for p in (SRC / package / package).rglob("*.py")} - {"__init__.py"}
    assert not modules - named, f"README's {package} row does not name {modules - named}"
    assert not named - modules, f"README's {package} row names missing {named - modules}"
