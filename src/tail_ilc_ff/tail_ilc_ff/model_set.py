"""A model directory: one trained model per axis, ``<dir>/<axis>/`` (model.json,
tensors.pt, metrics.json, figures), and ``<dir>/models.json`` naming the axes.

Written into a temporary sibling and renamed into place, so a reader never sees half a
model; an existing model directory is replaced, anything else at that path is refused
(never deleted).
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from tail_ilc_common.trajectory import AXES
from tail_ilc_ff.model import FeedforwardModel, ModelError, read_model

INDEX, FORMAT = "models.json", "tail_ilc_ff_models"


@dataclass
class ModelSet:
    models: dict[str, FeedforwardModel]   # axis -> model

    @property
    def axes(self) -> list[str]:
        return list(self.models)

    def for_axis(self, axis: str) -> FeedforwardModel:
        if axis not in self.models:
            raise ModelError(f"axis {axis!r} has no model; this model serves axis "
                             f"{', '.join(self.models)}")
        return self.models[axis]


def is_regular_file(path: Path) -> bool:
    """A regular file (not a FIFO or device, which would block a reader); False where
    the path cannot be examined (is_file raises on EACCES)."""
    try:
        return path.is_file()
    except OSError:
        return False


def is_model_dir(path: Path) -> bool:
    return is_regular_file(path / INDEX) or is_regular_file(path / "model.json")


def load_models(directory: str | Path) -> ModelSet:
    """The model set of a directory (or a single axis model directory)."""
    directory = Path(directory)
    if is_regular_file(directory / "model.json"):
        model = read_model(directory)
        return ModelSet({model.config["axis"]: model})
    # One answer for a path that does not exist, is a file, a FIFO or an unreadable or
    # other directory: the server says it to anyone who sets model:= over the domain,
    # who must not learn from it what exists on the host.
    not_a_model = f"{directory}: not a model directory (no readable {INDEX} or model.json)"
    if not is_regular_file(directory / INDEX):
        raise ModelError(not_a_model)
    try:
        index = json.loads((directory / INDEX).read_text())
        axes = list(index["axes"])
    except OSError as exc:
        raise ModelError(not_a_model) from exc
    except (ValueError, KeyError, TypeError) as exc:
        raise ModelError(f"{directory}/{INDEX}: not a model index ({exc})") from exc
    bad = [a for a in axes if a not in AXES]
    if not axes or bad or index.get("format") != FORMAT:
        raise ModelError(f"{directory}/{INDEX}: format {index.get('format')!r}, axes {axes}")
    models = {axis: read_model(directory / axis) for axis in axes}
    for axis, model in models.items():
        if model.config.get("axis") != axis:
            raise ModelError(f"{directory}/{axis}: a model of axis {model.config.get('axis')!r}")
    return ModelSet(models)


def save_models(directory: str | Path, models: dict[str, FeedforwardModel],
                extra_files=None) -> Path:
    """Write ``<directory>/<axis>/`` for every model and the index, atomically.
    ``extra_files(axis_dir, axis)`` may add files (figures) before the rename."""
    directory = Path(directory)
    if directory.exists() and not (directory.is_dir() and is_model_dir(directory)):
        raise ModelError(f"{directory}: exists and is not a model directory; refusing to "
                         "replace it (choose another --output)")
    directory.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=directory.parent, prefix=f".{directory.name}."))
    try:
        for axis, model in models.items():
            (tmp / axis).mkdir()
            model.write(tmp / axis)
            if extra_files is not None:
                extra_files(tmp / axis, axis)
        (tmp / INDEX).write_text(json.dumps(
            {"format": FORMAT, "axes": list(models),
             "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}, indent=2))
        old = None
        if directory.exists():
            old = directory.with_name(f".{directory.name}.old-{os.getpid()}")
            os.replace(directory, old)
        os.replace(tmp, directory)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return directory
