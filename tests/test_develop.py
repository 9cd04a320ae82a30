"""docs/develop.md stays true: its plant parameter added on a copy of mmpa_model is
declared, generated, read, checked and described by that one change; the generated
config files match their declarations; every registered executable and student is
where the guide says."""
import ast
import os
import re
import shutil
import subprocess
import sys

import pytest
from conftest import ROOT

GUIDE = (ROOT / "docs/develop.md").read_text()


def guide_snippet(heading: str) -> str:
    """The first python block under ``## heading``, dedented to class-body level."""
    section = GUIDE[GUIDE.index(f"## {heading}"):]
    block = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    lines = block.splitlines()
    indent = min(len(line) - len(line.lstrip()) for line in lines if line.strip())
    return "\n".join(line[indent - 4:] if line.strip() else "" for line in lines) + "\n"


def test_the_generated_config_files_match_their_declarations():
    out = subprocess.run([sys.executable, str(ROOT / "scripts/config_files.py"), "--check"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_tables_and_the_benchmarks_page_are_those_the_results_give():
    """README's and docs/study.md's tracking tables and docs/benchmarks.md are written by
    `make docs` from bench/results: nobody types a number of them."""
    out = subprocess.run([sys.executable, str(ROOT / "scripts/benchmarks_page.py"),
                          "--check"], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    for page in ("README.md", "docs/study.md"):
        assert "<!-- tracking: default -->" in (ROOT / page).read_text(), page


def test_a_plant_parameter_is_added_by_its_declaration_alone(tmp_path):
    """The guide's snippet pasted after the last field of a copy of parameters.py, then
    `make config`'s generation: the YAML has it, load_parameters gives its default, a
    plant file may set it, a bad value is refused by name and limit, the node's
    ParamSpec describes it."""
    copy = tmp_path / "mmpa_model"
    shutil.copytree(ROOT / "src/mmpa_model", copy, ignore=shutil.ignore_patterns(
        "__pycache__", "*.egg-info"))
    module = copy / "mmpa_model/parameters.py"
    text = module.read_text()
    anchor = "\n    @classmethod\n    def from_mapping"
    assert anchor in text
    module.write_text(text.replace(anchor, "\n" + guide_snippet("Add a plant parameter")
                                   + anchor, 1))
    script = f"""
import sys
from pathlib import Path
from mmpa_model import parameters
from tail_ilc_core.declared import yaml_reference
from tail_ilc_common.params import specs_from
config = Path({str(copy)!r}) / "config" / "mmpa.yaml"
config.write_text(yaml_reference(parameters.MMPAParameters, parameters.HEADER))
assert "    sensor_scale_error: 0.0" in config.read_text()
assert parameters.default_config_path() == config, parameters.default_config_path()
p = parameters.load_parameters()
assert p.sensor_scale_error == 0.0 and p.mass == 8.0
plant = Path({str(tmp_path)!r}) / "plant.yaml"
plant.write_text("/**:\\n  ros__parameters:\\n    sensor_scale_error: 0.002\\n")
assert parameters.load_parameters(plant).sensor_scale_error == 0.002
try:
    p.replace(sensor_scale_error=0.5)
except ValueError as exc:
    print(exc)
spec = specs_from(parameters.MMPAParameters, read_only=True)["sensor_scale_error"]
print(spec.description, spec.read_only)
"""
    env = {k: v for k, v in os.environ.items() if k != "AMENT_PREFIX_PATH"}
    env["PYTHONPATH"] = os.pathsep.join([str(copy), str(ROOT / "src/tail_ilc_core"),
                                         str(ROOT / "src/tail_ilc_common")])
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "parameter sensor_scale_error = 0.5: must be in (-0.01, 0.01)"
    assert lines[1] == ("scale error of the position sensors (measured / true - 1); "
                        "in (-0.01, 0.01) True")


def entry_points(package: str) -> dict[str, str]:
    """console_scripts of a package's setup.py: executable -> 'module:function'."""
    tree = ast.parse((ROOT / "src" / package / "setup.py").read_text())
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and " = " in \
                node.value and ":" in node.value:
            exe, target = (s.strip() for s in node.value.split("=", 1))
            out[exe] = target
    return out


PACKAGES = sorted(p.name for p in (ROOT / "src").iterdir() if (p / "setup.py").exists())


@pytest.mark.parametrize("package", PACKAGES)
def test_every_executable_is_a_main_of_its_package(package):
    """Each console script names a ``main`` that exists; a node's main is run_node's."""
    for exe, target in entry_points(package).items():
        module, _, function = target.partition(":")
        path = ROOT / "src" / package / (module.replace(".", "/") + ".py")
        assert module.split(".")[0] == package and path.exists(), f"{exe}: {target}"
        source = path.read_text()
        assert f"def {function}(" in source, f"{exe}: no {function} in {path.name}"
        if path.name.endswith("_node.py"):
            assert "return run_node(" in source, f"{path.name}: main is not run_node"


def test_every_student_lives_in_one_module_with_its_training_and_settings():
    """The guide's promise: a student's class, fit, loader and declared settings are in
    its own module; registry.py only lists it; TrainingConfig has its settings."""
    import inspect

    from tail_ilc_core.declared import declared
    from tail_ilc_ff.students.registry import REGISTRY
    from tail_ilc_ff.training.training_config import TrainingConfig
    readme = (ROOT / "README.md").read_text()
    row = next(line for line in readme.splitlines() if line.startswith("| `src/tail_ilc_ff`"))
    sections = declared(TrainingConfig)
    for name, kind in REGISTRY.items():
        home = inspect.getmodule(kind.fit)
        assert home is inspect.getmodule(kind.settings), name
        assert home.__name__ != "tail_ilc_ff.students.registry", name
        assert f"`{home.__name__.rsplit('.', 1)[1]}.py`" in row, name
        assert kind.settings_section in sections, name
        assert type(getattr(TrainingConfig(), kind.settings_section)) is kind.settings, name
    students = (ROOT / "src/tail_ilc_ff/tail_ilc_ff/students/registry.py").read_text()
    assert "def " not in students and "declare(" not in students
