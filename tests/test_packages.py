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
ROS_FREE = {"tail_ilc_core", "mmpa_model"}  # whole packages; others keep ROS in node modules
ROS = {"rclpy", "rcl_interfaces", "tail_ilc_msgs", "geometry_msgs", "builtin_interfaces",
       "ament_index_python", "rosidl_runtime_py", "tail_ilc_common", "tail_ilc_bags"}
HEAVY = {"torch", "mcap", "matplotlib"}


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
    assert order[0] == "tail_ilc_core"
    assert order.index("tail_ilc_common") < order.index("tail_ilc_bags") < order.index(
        "tail_ilc_cli")
    assert order.index("mmpa_model") < order.index("mmpa_sim")
    assert order.index("ilc_expert") < order.index("tail_ilc_bringup")
    assert order.index("expert_dataset") < min(order.index("ilc_expert"),
                                               order.index("tail_ilc_ff"))
    assert "ilc_expert" not in deps["tail_ilc_ff"], "the students train from expert_dataset"


def module_name(package: str, path: Path) -> str:
    """``pkg.mod`` or ``pkg.sub.mod`` of a file (a package's __init__.py: ``pkg.sub``)."""
    parts = path.relative_to(SRC / package).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def module_imports() -> dict[str, set[str]]:
    """Project module (``pkg.mod``, ``pkg.sub.mod``) -> the project modules it imports at
    any depth of its code (function-level imports count: a circle through them is still a
    circle)."""
    graph: dict[str, set[str]] = {}
    for package in PYTHON_PACKAGES:
        for path in sorted((SRC / package / package).rglob("*.py")):
            name = module_name(package, path)
            targets = set()
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    mods = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
                elif isinstance(node, ast.Import):
                    mods = [a.name for a in node.names]
                else:
                    continue
                targets |= {m for m in mods if m.split(".")[0] in PYTHON_PACKAGES
                            and m != name}
            graph[name] = targets
    return {m: {t for t in ts if t in graph} for m, ts in graph.items()}


def test_each_subpackage_imports_only_what_its_docstring_allows():
    """A package split into subpackages (tail_ilc_ff: students, models, training, serving,
    clients) names in each subpackage's docstring the ones it may import ("May import:
    pkg.a, pkg.b."); no module of it imports another subpackage."""
    import re

    graph = module_imports()
    for package in PYTHON_PACKAGES:
        allowed = {}
        for init in sorted((SRC / package / package).glob("*/__init__.py")):
            sub = module_name(package, init)
            doc = ast.get_docstring(ast.parse(init.read_text())) or ""
            found = re.search(r"^May import: (.*)\.$", doc, re.M)
            assert found, f"{init}: no 'May import: ...' line in its docstring"
            allowed[sub] = {a.strip() for a in found[1].split(",")} | {sub}

        def home(module: str, subs=tuple(allowed)) -> str | None:
            return next((s for s in subs if module == s or module.startswith(s + ".")), None)

        for module, targets in graph.items():
            if home(module) is None:
                continue
            for target in targets:
                there = home(target)
                assert there is None or there in allowed[home(module)], \
                    f"{module} imports {target}: {home(module)} may import " \
                    f"{sorted(allowed[home(module)] - {home(module)})}"


def test_no_module_imports_itself_in_a_circle():
    graph = module_imports()
    state: dict[str, int] = {}

    def visit(module: str, path: list[str]) -> None:
        state[module] = 1
        for target in sorted(graph[module]):
            assert state.get(target) != 1, "import circle: " + " -> ".join(
                path[path.index(target):] + [target]) if target in path else target
            if target not in state:
                visit(target, path + [target])
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])


@pytest.mark.parametrize("package", sorted(ROS_FREE))
def test_the_ros_free_packages_import_no_ros(package):
    imports = imported_top_levels(package)
    assert not {name: sorted(imports[name]) for name in (ROS | HEAVY) & set(imports)}
    assert not declared(package) & {"rclpy", "python3-torch", "python3-mcap"}


BLOCKER = """
import importlib.abc, sys
class Absent(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in BLOCKED:
            raise ModuleNotFoundError(f'No module named {name!r} (not installed here)')
sys.meta_path.insert(0, Absent())
"""


def test_mmpa_model_runs_a_trial_without_ros_torch_or_mcap(tmp_path):
    """The source trees of tail_ilc_core and mmpa_model alone on the path, no ament index,
    and every ROS package, torch and mcap absent (numpy, scipy, control with its
    matplotlib, numba and PyYAML are there): the model loads its parameters and
    simulates a trial."""
    import subprocess
    script = "BLOCKED = " + repr(sorted(ROS | {"torch", "mcap",
        "rclpy", "ilc_expert", "tail_ilc_ff", "mmpa_sim", "trajectory_server"})) + BLOCKER + """
import numpy as np
from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.parameters import load_parameters
params = load_parameters()
t = np.arange(0, 0.5, params.sample_time)
r = np.zeros((6, t.size))
r[0] = 0.01 * (1 - np.cos(2 * np.pi * t / 0.5)) / 2
signals = ClosedLoopSimulator(params).run(r, None, 0)
assert signals.diverged_at is None and np.isfinite(signals.error).all()
print(sorted(m for m in sys.modules if m.split('.')[0] in BLOCKED), int(signals.error.size))
"""
    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "PYTHONPATH")}
    env["PYTHONPATH"] = os.pathsep.join(str(SRC / p) for p in ROS_FREE)
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[0] == "[]" and int(out.stdout.split()[1]) > 0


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


def package_test_files() -> dict[str, list[str]]:
    """What `colcon test` runs per package: the test files its setup.cfg's testpaths
    name (a Python package), or its CMakeLists' pytest test (tail_ilc_msgs)."""
    import configparser
    import re

    files = {}
    for package in PYTHON_PACKAGES:
        cfg = configparser.ConfigParser()
        cfg.read(SRC / package / "setup.cfg")
        files[package] = [Path(p).name for p in cfg["tool:pytest"]["testpaths"].split()]
        setup_py = (SRC / package / "setup.py").read_text()
        assert 'extras_require={"test": ["pytest"]}' in setup_py, \
            f"{package}/setup.py: colcon test runs pytest only with a test extra of pytest"
    cmake = (SRC / "tail_ilc_msgs" / "CMakeLists.txt").read_text()
    files["tail_ilc_msgs"] = re.findall(r"tests/(test_\w+\.py)", cmake)
    return files


def test_colcon_test_runs_every_file_of_the_suite_once():
    """Each test file belongs to one package (its `colcon test`), and every package has
    tests: together the packages' tests are `make test`'s suite."""
    files = package_test_files()
    assert set(files) == PROJECT and all(files.values()), files
    claimed = [name for names in files.values() for name in names]
    suite = sorted(p.name for p in (ROOT / "tests").glob("test_*.py"))
    assert sorted(claimed) == suite, (set(suite) - set(claimed), len(claimed) - len(suite))
    for package in PROJECT:
        assert "python3-pytest" in declared(package), f"{package}/package.xml: test_depend"


def _creates_feedforward_client(call: ast.Call) -> bool:
    """``x.create_client(GetFeedforward, ...)`` or ``OnDemandClient(x, GetFeedforward, ...)``."""
    func = call.func
    if isinstance(func, ast.Attribute) and func.attr == "create_client":
        return bool(call.args) and getattr(call.args[0], "id", None) == "GetFeedforward"
    return (getattr(func, "id", None) == "OnDemandClient" and len(call.args) > 1
            and getattr(call.args[1], "id", None) == "GetFeedforward")


def test_every_get_feedforward_client_keeps_its_answers_among_many():
    """Every answer of a service reaches every client of it (rmw_fastrtps); a client at
    rclpy's depth of 10 loses its own behind others' (docs/faults.md). Each
    ``create_client(GetFeedforward, ...)`` and ``OnDemandClient(node, GetFeedforward,
    ...)`` of the project and its benchmarks passes ``qos_profile=shared_service_qos()``."""
    calls, bare = 0, []
    for path in sorted([*SRC.rglob("*.py"), *(ROOT / "bench").glob("*.py")]):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and _creates_feedforward_client(node):
                calls += 1
                qos = next((k.value for k in node.keywords if k.arg == "qos_profile"), None)
                if not (isinstance(qos, ast.Call)
                        and getattr(qos.func, "id", None) == "shared_service_qos"):
                    bare.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert calls >= 5 and not bare, bare
