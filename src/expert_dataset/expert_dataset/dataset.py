"""The expert dataset: for each task of a set, the references of every axis of its
trial, the converged ILC feedforward and final error of every axis, the number of
trials and the convergence certificates.

On disk, one directory per dataset:

    manifest.json          what it is: set, sample time, ILC mode and settings
    trajectories/<id>.npz  one file per learned task, written atomically
    log.jsonl              one line per task learned (id, trials, peak error, time)

A rerun of the builder skips every id that has its .npz: the build resumes. This module
is the one place that reads and writes the format (tail_ilc_ff trains from it); the
same dataset recorded as a bag is read by bag.py, and loader.py reads either.
"""
from __future__ import annotations

import json
import os
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tail_ilc_common.guards import safe_id
from tail_ilc_core.trajectory import AXES, DERIVATIVES, PLANAR_AXES, MotionProfile, Trajectory
from tail_ilc_core.trajectory import task_windows as _task_windows

FORMAT = "tail_ilc_expert_dataset"
VERSION = 2       # 2: a record is a task (every axis of a trial); 1 was one axis
ABSURD = 1e12   # no signal of a stage (m .. m/s^4, N, m) is this large
LIMITS = {"position": 10.0, "velocity": 100.0, "acceleration": 1e4, "jerk": 1e8,
          "snap": 1e12, "learned": 1e5, "applied": 1e5, "error": 1.0}
"""|value| of a record's signals at most [m or rad, /s .. /s^4; N or N m; m or rad]: a
planar stage moves a few hundred mm at m/s with forces of kN at most; anything beyond
is not a record of one (an error of 1 m is a diverged trial)."""
MAX_TRIALS = 10**6   # a record's trials at most
MANIFEST_RANGES = {"q_cutoff_hz": (1e-3, 1e6), "q_order": (1, 64), "sample_time": (1e-7, 1.0),
                   "learning_gain": (1e-6, 2.0), "edge_taper_samples": (0, 10**7),
                   "max_trials": (1, MAX_TRIALS), "tolerance": (0.0, 1.0)}
"""The numbers a manifest may hold (what an expert can be set to, with room)."""
RESULTS = ("learned", "applied", "error")


@dataclass
class ExpertRecord:
    """One learned task: every axis of one trial (the moving ones and the held ones)."""

    id: str
    references: dict[str, Trajectory]    # axis -> its reference (position..snap, windows)
    learned: dict[str, np.ndarray]       # axis -> ILC signal [N] (on top of mass FF: correction)
    applied: dict[str, np.ndarray]       # axis -> feedforward applied in the best trial [N]
    error: dict[str, np.ndarray]         # axis -> error of the best trial [m]
    peak_history: np.ndarray             # per trial: peak error in the windows, all axes [m]
    trials: int
    best_trial: int
    converged: bool
    certificates: dict[str, float] = field(default_factory=dict)   # axis -> max |Q (1 - J L)|
    axis_histories: dict[str, np.ndarray] = field(default_factory=dict)  # axis -> its peaks [m]
    provenance: dict = field(default_factory=dict)   # how it was learned: source, time, plant, ...

    @property
    def learned_at(self) -> float:
        """When the task was learned [s since the epoch]; 0 when the record does not say."""
        value = self.provenance.get("time", 0.0)
        return float(value) if isinstance(value, (int, float)) else 0.0

    def axis_history(self, axis: str) -> np.ndarray:
        """Peak error of ``axis`` in the scanning windows per trial (the task's when the
        record does not keep it per axis)."""
        return self.axis_histories.get(axis, self.peak_history)

    @property
    def axes(self) -> list[str]:
        """The task's axes in AXES order."""
        return sorted(self.references, key=AXES.index)

    @property
    def n_samples(self) -> int:
        return next(iter(self.references.values())).n_samples

    @property
    def sample_time(self) -> float:
        return next(iter(self.references.values())).sample_time

    @property
    def final_peak_error(self) -> float:
        return float(self.peak_history[self.best_trial])

    def windows(self) -> np.ndarray:
        """(k, 2) the task's scanning windows [s]: every window of every axis."""
        return _task_windows([self.references[a] for a in self.axes])

    def signals(self, axis: str) -> dict[str, np.ndarray]:
        """position..snap of ``axis``; a planar axis the task does not reference rests at 0."""
        if axis in self.references:
            return self.references[axis].signals()
        return {k: np.zeros(self.n_samples) for k in DERIVATIVES}

    def same_as(self, other: ExpertRecord) -> bool:
        """Whether ``other`` holds the same task learned the same way (every signal and
        result equal; provenance aside)."""
        if (self.id, self.axes, self.trials, self.best_trial) != \
                (other.id, other.axes, other.trials, other.best_trial):
            return False
        pairs = [(self.peak_history, other.peak_history)]
        for axis in self.axes:
            pairs += [(v, other.references[axis].signals()[k])
                      for k, v in self.references[axis].signals().items()]
            pairs += [(getattr(self, k)[axis], getattr(other, k)[axis]) for k in RESULTS]
        return all(np.array_equal(a, b) for a, b in pairs)

    def check(self, source: str = "") -> ExpertRecord:
        """self, or ValueError naming the task, the axis and the signal: a record whose id
        is not a plain name, whose axes are unknown, whose signals are not finite, beyond
        ABSURD in size, or of unequal length is refused, never learned from."""
        where = f"{source}: " if source else ""
        safe_id(self.id, f"{where}trajectory id")
        if not self.references:
            raise ValueError(f"{where}{self.id}: no axis")
        n = self.n_samples
        for axis, ref in self.references.items():
            if axis not in AXES:
                raise ValueError(f"{where}{self.id}: axis {axis!r} is not one of {AXES}")
            arrays = [(k, v) for k, v in ref.signals().items()]
            arrays += [(k, getattr(self, k).get(axis)) for k in RESULTS]
            for name, values in arrays:
                if values is None:
                    raise ValueError(f"{where}{self.id}: axis {axis} has no {name}")
                values = np.asarray(values)
                if values.shape != (n,) or values.dtype != np.float64:
                    raise ValueError(f"{where}{self.id}: {axis} {name} has shape "
                                     f"{values.shape} and dtype {values.dtype}, the task "
                                     f"{n} float64 samples")
                limit = LIMITS.get(name, ABSURD)
                bad = ~np.isfinite(values) | (np.abs(values) > limit)
                if bad.any():
                    k = int(np.argmax(bad))
                    raise ValueError(f"{where}{self.id}: {axis} {name}[{k}] = {values[k]!r} "
                                     f"is not a finite value of at most {limit:g}")
        for name, history in [("peak_history", self.peak_history),
                              *((f"{a} history", h) for a, h in self.axis_histories.items())]:
            history = np.asarray(history)
            if history.ndim != 1 or history.dtype.kind != "f" or len(history) < 1 \
                    or not np.all(np.isfinite(history)):
                raise ValueError(f"{where}{self.id}: {name} must be a 1-D array of finite "
                                 f"floats, one per trial (shape {history.shape}, dtype "
                                 f"{history.dtype})")
        if not 1 <= self.trials <= MAX_TRIALS or len(self.peak_history) > MAX_TRIALS:
            raise ValueError(f"{where}{self.id}: trials {self.trials} must be in 1.."
                             f"{MAX_TRIALS}")
        if not 0 <= self.best_trial < len(self.peak_history):
            raise ValueError(f"{where}{self.id}: best_trial {self.best_trial} of "
                             f"{len(self.peak_history)} trials")
        bad = {a: c for a, c in self.certificates.items() if not np.isfinite(c) or c < 0}
        if bad:
            raise ValueError(f"{where}{self.id}: certificates {bad} must be finite and >= 0")
        return self


def expert_record(task_id: str, references: dict[int, Trajectory], result) -> ExpertRecord:
    """The record of a task learned by ``Learner.learn`` (``result``: its LearnResult),
    ``references`` by DOF index."""
    axes = {d: AXES[d] for d in references}
    return ExpertRecord(
        id=task_id, references={axes[d]: t for d, t in references.items()},
        learned={axes[d]: v for d, v in result.learned.items()},
        applied={axes[d]: v for d, v in result.applied.items()},
        error={axes[d]: v for d, v in result.error.items()},
        peak_history=np.array([max(h.values()) for h in result.history]),
        trials=result.trials, best_trial=result.best_trial, converged=result.converged,
        certificates={axes[d]: float(c.value) for d, c in result.certificates.items()},
        axis_histories={axes[d]: np.array([h[d] for h in result.history]) for d in references})


def reference_meta(traj: Trajectory) -> dict:
    """What a record keeps of a reference besides its signals (JSON)."""
    return {"axis": traj.axis, "profile": list(traj.profile.as_tuple()),
            "sample_time": traj.sample_time, "start_time": traj.start_time,
            "windows": traj.windows().tolist(),
            "phase_durations": np.asarray(traj.phase_durations, dtype=float).tolist(),
            "snap_used": traj.snap_used, "move_time": traj.move_time}


def reference_from(meta: dict, signals: dict[str, np.ndarray], traj_id: str) -> Trajectory:
    windows = np.asarray(meta["windows"], dtype=float).reshape(-1, 2)
    return Trajectory(
        id=traj_id, axis=str(meta["axis"]), profile=MotionProfile(*map(float, meta["profile"])),
        sample_time=float(meta["sample_time"]), start_time=float(meta["start_time"]),
        **signals, constant_velocity_start=float(windows[0, 0]),
        constant_velocity_end=float(windows[0, 1]),
        phase_durations=np.asarray(meta["phase_durations"], dtype=float),
        snap_used=float(meta["snap_used"]), move_time=float(meta["move_time"]),
        constant_velocity_windows=windows)


class DuplicateTask(ValueError):
    """A task the dataset already holds: a record is never replaced by an append."""


def _atomic_write(path: Path, write, replace: bool = True) -> None:
    """``write(stream)`` into a temporary sibling, synced, then renamed to ``path`` (a
    reader or a kill never sees half a file). ``replace`` False: linked instead, so an
    existing ``path`` is kept and DuplicateTask raised (atomic even between processes)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as stream:
            write(stream)
            stream.flush()
            os.fsync(stream.fileno())
        if replace:
            os.replace(tmp, path)
        else:
            try:
                os.link(tmp, path)
            except FileExistsError:
                raise DuplicateTask(f"{path.parent.parent}: already holds task "
                                    f"{path.stem!r}; a record is not replaced") from None
    finally:
        Path(tmp).unlink(missing_ok=True)


def dataset_ids(root: str | Path) -> list[str]:
    """The ids a dataset directory holds, sorted, without reading the records;
    ValueError when ``trajectories/`` is a symlink (it would be another dataset's)."""
    folder = Path(root) / "trajectories"
    if folder.is_symlink():
        raise ValueError(f"{folder}: a symlink; a dataset's records live in it")
    return sorted(p.stem for p in folder.glob("*.npz"))


class ExpertDatasetWriter:
    """Creates or continues a dataset directory; refuses one made with other settings."""

    def __init__(self, root: str | Path, manifest: dict, compare: tuple[str, ...] | None = None):
        """``compare``: the manifest keys an existing dataset must match (None: all; an
        append names the ILC's alone, so tasks learned by a goal join a built dataset)."""
        self.root = Path(root)
        self.manifest = {"format": FORMAT, "version": VERSION, **manifest}
        path = self.root / "manifest.json"
        if path.exists():
            existing = json.loads(path.read_text())
            keys = [k for k in self.manifest if k not in ("created",)
                    and (compare is None or k in (*compare, "format", "version"))]
            diff = {k: (existing.get(k), self.manifest[k]) for k in keys
                    if existing.get(k) != self.manifest[k]}
            if diff:
                raise ValueError(f"{self.root}: existing dataset made with other settings "
                                 f"{diff}; choose another --output")
            self.manifest = existing
        else:
            self.manifest.setdefault("created", time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                                              time.gmtime()))
            _atomic_write(path, lambda s: s.write(json.dumps(self.manifest, indent=2).encode()))

    def done_ids(self) -> set[str]:
        return set(dataset_ids(self.root))

    def append(self, record: ExpertRecord) -> None:
        """Add a task the dataset does not hold (DuplicateTask if it does); a kill at any
        point leaves the dataset as it was or with the whole record."""
        self.write(record, replace=False)

    def write(self, record: ExpertRecord, replace: bool = True) -> None:
        record.check(str(self.root))  # its id becomes a file name here
        arrays = {}
        for axis in record.axes:
            for k, v in record.references[axis].signals().items():
                arrays[f"ref_{axis}_{k}"] = v
            for k in RESULTS:
                arrays[f"{k}_{axis}"] = getattr(record, k)[axis]
        arrays["peak_history"] = record.peak_history
        for axis, history in record.axis_histories.items():
            arrays[f"history_{axis}"] = history
        meta = {"id": record.id, "axes": record.axes,
                "references": [reference_meta(record.references[a]) for a in record.axes],
                "trials": record.trials, "best_trial": record.best_trial,
                "converged": record.converged, "certificates": record.certificates,
                "provenance": record.provenance}
        arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
        _atomic_write(self.root / "trajectories" / f"{record.id}.npz",
                      lambda s: np.savez(s, **arrays), replace)
        line = {"id": record.id, "trials": record.trials,
                "final_peak_error": record.final_peak_error, "time": time.time(),
                "provenance": record.provenance}
        with open(self.root / "log.jsonl", "a", encoding="utf-8") as log:
            log.write(json.dumps(line) + "\n")


def read_record(path: str | Path) -> ExpertRecord:
    """One record file, checked (``ExpertRecord.check``); a symlink is refused (a record
    lives in its dataset, not wherever a link points)."""
    if Path(path).is_symlink() or Path(path).parent.is_symlink():
        raise ValueError(f"{path}: a symlink; a record lives in its dataset")
    try:
        record = _read_record(path)
    except (KeyError, TypeError, IndexError, json.JSONDecodeError, UnicodeDecodeError,
            zipfile.BadZipFile, EOFError, ValueError) as exc:
        raise ValueError(f"{path}: not a record of an expert dataset ({exc!r})") from exc
    if record.id != Path(path).stem:
        raise ValueError(f"{path}: holds task {record.id!r}, not {Path(path).stem!r}: a "
                         "record is named by its task")
    return record.check(str(path))


def _read_record(path: str | Path) -> ExpertRecord:
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(bytes(data["meta"]).decode())
        refs = {}
        for ref_meta in meta["references"]:
            axis = str(ref_meta["axis"])
            refs[axis] = reference_from(
                ref_meta, {k: data[f"ref_{axis}_{k}"].copy() for k in DERIVATIVES}, meta["id"])
        results = {k: {a: data[f"{k}_{a}"].copy() for a in refs} for k in RESULTS}
        return ExpertRecord(
            id=meta["id"], references=refs, **results,
            peak_history=data["peak_history"].copy(), trials=int(meta["trials"]),
            best_trial=int(meta["best_trial"]), converged=bool(meta["converged"]),
            certificates={str(k): float(v) for k, v in meta["certificates"].items()},
            axis_histories={a: data[f"history_{a}"].copy() for a in refs
                            if f"history_{a}" in data},
            provenance=dict(meta.get("provenance") or {}))


@dataclass
class ExpertDataset:
    manifest: dict
    records: list[ExpertRecord]          # sorted by id

    @property
    def ids(self) -> list[str]:
        return [r.id for r in self.records]

    @property
    def axes(self) -> list[str]:
        """Every axis some record learned, in AXES order."""
        return sorted({a for r in self.records for a in r.axes}, key=AXES.index)

    def subset(self, ids: list[str]) -> ExpertDataset:
        """The records with these ids (KeyError for one that is not here)."""
        by_id = {r.id: r for r in self.records}
        return ExpertDataset(self.manifest, [by_id[i] for i in sorted(ids)])

    def of_axis(self, axis: str) -> ExpertDataset:
        """The records that learned ``axis``."""
        return ExpertDataset(self.manifest, [r for r in self.records if axis in r.references])

    def stack(self, name: str, axis: str) -> np.ndarray:
        """(n_t, n_d) array of ``axis``: a reference signal (position..snap; a planar axis
        a task does not reference rests at 0), or learned, applied, error."""
        if name in DERIVATIVES:
            return np.stack([r.signals(axis)[name] for r in self.records])
        return np.stack([getattr(r, name)[axis] for r in self.records])

    def task_signals(self, idx=slice(None), axes=PLANAR_AXES) -> dict[str, dict[str, np.ndarray]]:
        """{axis: {position..snap: (n_t, n)}} of the records ``idx``, every planar axis."""
        records = np.asarray(self.records, dtype=object)[idx]
        return {a: {k: np.stack([r.signals(a)[k] for r in records]) for k in DERIVATIVES}
                for a in axes}


def check_manifest(manifest, where: str) -> dict:
    """``manifest`` when it is a dataset's (this format and version, a known ILC mode,
    positive finite settings), else ValueError naming ``where`` and the field."""
    if not isinstance(manifest, dict):
        raise ValueError(f"{where}: a manifest is a JSON object, not {type(manifest).__name__}")
    if manifest.get("format") != FORMAT or manifest.get("version") != VERSION:
        raise ValueError(f"{where}: format {manifest.get('format')!r} version "
                         f"{manifest.get('version')!r}, expected {FORMAT!r} {VERSION}")
    if manifest.get("mode") not in ("correction", "total"):
        raise ValueError(f"{where}: mode {manifest.get('mode')!r} is not correction or total")
    for key, (lo, hi) in MANIFEST_RANGES.items():
        value = manifest.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                  or not np.isfinite(value) or not lo <= value <= hi):
            raise ValueError(f"{where}: {key} {value!r} must be a number in [{lo:g}, {hi:g}]")
    return manifest


MERGE_KEYS = ("mode", "q_cutoff_hz", "q_order", "learning_gain", "sample_time")
"""What parts of one dataset (a build resumed into another bag) must share."""


def merge_datasets(a: ExpertDataset, b: ExpertDataset, what: str = "datasets") -> ExpertDataset:
    """The records of two parts of one dataset: made by the same ILC (MERGE_KEYS), a task
    in both only when its records are the same; ValueError naming what differs."""
    diff = {k: (a.manifest.get(k), b.manifest.get(k)) for k in MERGE_KEYS
            if a.manifest.get(k) != b.manifest.get(k)}
    if diff:
        raise ValueError(f"{what}: two datasets made with other settings {diff}, not parts "
                         "of one")
    by_id = {r.id: r for r in a.records}
    for record in b.records:
        if record.id in by_id and not by_id[record.id].same_as(record):
            raise ValueError(f"{what}: two different records of task {record.id!r}")
        by_id.setdefault(record.id, record)
    sources = [str(m.get("source", "")) for m in (a.manifest, b.manifest)]
    manifest = {**a.manifest, "source": " + ".join(s for s in sources if s)}
    return ExpertDataset(manifest, [by_id[i] for i in sorted(by_id)])


def read_dataset_directory(root: str | Path) -> ExpertDataset:
    """Read a dataset directory (manifest.json and trajectories/); a missing or foreign
    manifest is a clear error. ``loader.load_expert_dataset`` also reads bags."""
    path = Path(root) / "manifest.json"
    try:
        manifest = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not JSON ({exc})") from exc
    check_manifest(manifest, str(path))
    folder = Path(root) / "trajectories"
    records = [read_record(folder / f"{i}.npz") for i in dataset_ids(root)]
    return ExpertDataset(manifest, records)
