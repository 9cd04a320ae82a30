"""A model directory is replaced atomically: a writer killed at any step leaves the old
model or the new one, whole and loadable, never none; the next writer removes what the
killed one left; a model the server's loader refuses replaces nothing."""
from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
from dataclasses import replace

import pytest
from small_class import ROOT

from tail_ilc_ff.models.model import ModelError
from tail_ilc_ff.models.model_set import load_models, save_models

KILLED_SAVE = """
import os, signal, sys
sys.path.insert(0, {tests!r})
import tail_ilc_ff.models.model_set as model_set
from tail_ilc_ff.models.model import FeedforwardModel
models = model_set.load_models({source!r}).models
for m in models.values():
    m.metrics = {{**m.metrics, "marker": "new"}}
step = {step!r}
def die():
    os.kill(os.getpid(), signal.SIGKILL)
real_write, real_load = FeedforwardModel.write, model_set.load_models
real_exchange = model_set.exchange
def write(self, directory):
    real_write(self, directory)
    if step == "writing":
        die()
def load(directory):
    out = real_load(directory)
    if step == "checked":
        die()
    return out
def exchange(a, b):
    real_exchange(a, b)
    if step == "exchanged":
        die()
FeedforwardModel.write, model_set.load_models, model_set.exchange = write, load, exchange
model_set.save_models({target!r}, models)
"""


def marker(path) -> str:
    model = load_models(path).models["x"]
    return model.metrics.get("marker", "old")


@pytest.mark.parametrize("step", ["writing", "checked", "exchanged"])
def test_a_writer_killed_at_any_step_leaves_a_whole_model(small_model, tmp_path, step):
    target = tmp_path / "model"
    shutil.copytree(small_model, target)
    code = KILLED_SAVE.format(tests=str(ROOT / "tests"), source=str(small_model),
                              target=str(target), step=step)
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=120)
    assert child.returncode == -signal.SIGKILL, child.stderr
    assert marker(target) == ("new" if step == "exchanged" else "old")
    assert list(tmp_path.glob(".model.tmp-*"))          # what it left behind
    models = load_models(small_model).models
    save_models(target, models)                         # the next writer
    assert marker(target) == "old" and not list(tmp_path.glob(".model.*"))


def test_a_model_the_loader_refuses_replaces_nothing(small_model, tmp_path):
    target = tmp_path / "model"
    shutil.copytree(small_model, target)
    models = load_models(small_model).models
    models["x"].config = replace(models["x"].config, axis="y")  # x's directory, a y model
    with pytest.raises(ModelError, match="a model of axis 'y'"):
        save_models(target, models)
    assert json.loads((target / "x" / "model.json").read_text())["config"]["axis"] == "x"
    assert not list(tmp_path.glob(".model.*"))


def test_a_full_disk_while_saving_is_an_oserror_naming_the_file_and_replaces_nothing(
        small_model, tmp_path, monkeypatch):
    """torch's writer on a full disk raises RuntimeError; saving says OSError with the
    file (train's one-line error) and the model at the path is the old one."""
    import torch
    target = tmp_path / "model"
    shutil.copytree(small_model, target)
    before = (target / "x" / "tensors.pt").read_bytes()
    models = load_models(small_model).models

    def full_disk(*_args, **_kwargs):
        raise RuntimeError("[enforce fail at inline_container.cc:603] . unexpected pos")
    monkeypatch.setattr(torch, "save", full_disk)
    with pytest.raises(OSError, match=r"tensors\.pt: not written \(\[enforce fail"):
        save_models(target, models)
    assert (target / "x" / "tensors.pt").read_bytes() == before
    assert not list(tmp_path.glob(".model.*"))
