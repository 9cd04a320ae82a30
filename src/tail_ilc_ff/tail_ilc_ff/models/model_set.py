"""A model directory: one trained model per axis, ``<dir>/<axis>/`` (model.json,
tensors.pt, metrics.json, figures), and ``<dir>/models.json`` naming the axes.

Written into a temporary sibling, loaded back with the server's loader, and then
exchanged with the directory it replaces in one step (Linux renameat2 RENAME_EXCHANGE):
at every instant the path holds a whole loadable model, the old or the new, whenever
the writer is killed. What a killed writer left (``.<name>.tmp-<pid>-*``) is removed by
the next. Anything at the path that is not a model directory is refused (never deleted).
"""
from __future__ import annotations

import ctypes
import errno
import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from tail_ilc_core.trajectory import AXES
from tail_ilc_ff.errors import ModelError
from tail_ilc_ff.models.model import FeedforwardModel, read_model

INDEX, FORMAT = "models.json", "tail_ilc_ff_models"


@dataclass
class ModelSet:
    models: dict[str, FeedforwardModel]   # axis -> model

    @property
    def axes(self) -> list[str]:
        return list(self.models)

    @property
    def quality_warning(self) -> str:
        """The training's warning that the default tracks far worse than the expert on
        held-out tasks (train: ``quality``), or ""."""
        for model in self.models.values():
            warning = (model.metrics.get("quality") or {}).get("warning")
            if isinstance(warning, str) and warning:
                return warning
        return ""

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
        return ModelSet({model.config.axis: model})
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
        if model.config.axis != axis:
            raise ModelError(f"{directory}/{axis}: a model of axis {model.config.axis!r}")
    return ModelSet(models)


RENAME_EXCHANGE, AT_FDCWD = 2, -100


def exchange(a: Path, b: Path) -> None:
    """Swap two existing paths in one step (renameat2 RENAME_EXCHANGE); OSError where the
    system or the file system cannot."""
    renameat2 = getattr(ctypes.CDLL(None, use_errno=True), "renameat2", None)
    if renameat2 is None:
        raise OSError(errno.ENOSYS, "renameat2 is not available", str(a))
    if renameat2(AT_FDCWD, os.fsencode(str(a)), AT_FDCWD, os.fsencode(str(b)),
                 RENAME_EXCHANGE) != 0:
        code = ctypes.get_errno()
        raise OSError(code, os.strerror(code), str(a), None, str(b))


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_leftovers(directory: Path) -> list[Path]:
    """The temporary siblings a killed writer of ``directory`` left, removed."""
    removed = []
    for path in directory.parent.glob(f".{directory.name}.tmp-*"):
        pid = path.name[len(f".{directory.name}.tmp-"):].split("-")[0]
        if pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed


def save_models(directory: str | Path, models: dict[str, FeedforwardModel],
                extra_files=None) -> Path:
    """Write ``<directory>/<axis>/`` for every model and the index, checked and
    exchanged into place (module docstring). ``extra_files(axis_dir, axis)`` may add
    files (figures) before the check."""
    directory = Path(directory)
    if directory.exists() and not (directory.is_dir() and is_model_dir(directory)):
        raise ModelError(f"{directory}: exists and is not a model directory; refusing to "
                         "replace it (choose another --output)")
    directory.parent.mkdir(parents=True, exist_ok=True)
    remove_leftovers(directory)
    tmp = Path(tempfile.mkdtemp(dir=directory.parent,
                                prefix=f".{directory.name}.tmp-{os.getpid()}-"))
    try:
        for axis, model in models.items():
            (tmp / axis).mkdir()
            model.write(tmp / axis)
            if extra_files is not None:
                extra_files(tmp / axis, axis)
        (tmp / INDEX).write_text(json.dumps(
            {"format": FORMAT, "axes": list(models),
             "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}, indent=2))
        load_models(tmp)      # what the server will load: a model it refuses replaces nothing
        if directory.exists():
            try:
                exchange(tmp, directory)          # tmp now holds the old model
            except OSError as exc:
                if exc.errno not in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
                    raise
                _replace_in_two_steps(tmp, directory)
        else:
            os.replace(tmp, directory)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return directory


def _replace_in_two_steps(tmp: Path, directory: Path) -> None:
    """Where no exchange is possible: the old model moved aside, the new one renamed in
    (a reader may find no model between the two renames)."""
    old = directory.with_name(f".{directory.name}.tmp-{os.getpid()}-old")
    os.replace(directory, old)
    os.replace(tmp, directory)
    os.replace(old, tmp)
