"""The expert dataset: for each trajectory of a set, its reference, the converged ILC
feedforward, the final error, the number of trials and the convergence certificate.

On disk, one directory per dataset:

    manifest.json          what it is: set, sample time, length, ILC mode and settings
    trajectories/<id>.npz  one file per learned trajectory, written atomically
    log.jsonl              one line per trajectory learned (id, trials, peak error, time)

A rerun of the builder skips every id that has its .npz: the build resumes. This module
is the one place that reads and writes the format (tail_ilc_ff trains from it); the
same dataset recorded as a bag is read by dataset_bag.py.
"""
from __future__ import annotations

import json
import os
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tail_ilc_common.guards import safe_id

FORMAT = "tail_ilc_expert_dataset"
VERSION = 1
SIGNALS = ("position", "velocity", "acceleration", "jerk", "snap")
ABSURD = 1e12   # no signal of a stage (m .. m/s^4, N, m) is this large


@dataclass
class ExpertRecord:
    """One learned trajectory (one axis)."""

    id: str
    axis: str
    profile: tuple[float, float, float, float, float]
    constant_velocity_window: tuple[float, float]   # [s]
    signals: dict[str, np.ndarray]       # reference position..snap [m..m/s^4]
    learned: np.ndarray                  # the ILC signal (on top of mass FF in correction mode) [N]
    applied: np.ndarray                  # the feedforward applied in the best trial [N]
    error: np.ndarray                    # the error of the best trial [m]
    peak_history: np.ndarray             # peak constant-velocity error per trial [m]
    trials: int
    best_trial: int
    converged: bool
    certificate: float                   # max |Q (1 - J L)|

    @classmethod
    def for_trajectory(cls, traj, **results) -> ExpertRecord:
        """The record of a learned ``traj`` (a tail_ilc_common Trajectory): id, axis,
        profile, window and signals from it, the learning results as keywords."""
        return cls(id=traj.id, axis=traj.axis, profile=traj.profile.as_tuple(),
                   constant_velocity_window=(traj.constant_velocity_start,
                                             traj.constant_velocity_end),
                   signals={k: getattr(traj, k) for k in SIGNALS}, **results)

    @property
    def final_peak_error(self) -> float:
        return float(self.peak_history[self.best_trial])

    def check(self, source: str = "") -> ExpertRecord:
        """self, or ValueError naming the trajectory and the signal: a record whose id is
        not a plain name, whose signals are not finite, beyond ABSURD in size, or of
        unequal length is refused, never learned from."""
        where = f"{source}: " if source else ""
        safe_id(self.id, f"{where}trajectory id")
        n = len(self.signals["position"])
        for name, values in [*self.signals.items(), ("learned", self.learned),
                             ("applied", self.applied), ("error", self.error)]:
            values = np.asarray(values)
            if values.shape != (n,):
                raise ValueError(f"{where}{self.id}: {name} has shape {values.shape}, the "
                                 f"reference {n} samples")
            bad = ~np.isfinite(values) | (np.abs(values) > ABSURD)
            if bad.any():
                k = int(np.argmax(bad))
                raise ValueError(f"{where}{self.id}: {name}[{k}] = {values[k]!r} is not a "
                                 f"finite value of at most {ABSURD:g}")
        if not 0 <= self.best_trial < len(self.peak_history):
            raise ValueError(f"{where}{self.id}: best_trial {self.best_trial} of "
                             f"{len(self.peak_history)} trials")
        return self


def _atomic_write(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as stream:
            write(stream)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def dataset_ids(root: str | Path) -> list[str]:
    """The ids a dataset directory holds, sorted, without reading the records."""
    return sorted(p.stem for p in (Path(root) / "trajectories").glob("*.npz"))


class ExpertDatasetWriter:
    """Creates or continues a dataset directory; refuses one made with other settings."""

    def __init__(self, root: str | Path, manifest: dict):
        self.root = Path(root)
        self.manifest = {"format": FORMAT, "version": VERSION, **manifest}
        path = self.root / "manifest.json"
        if path.exists():
            existing = json.loads(path.read_text())
            keys = [k for k in self.manifest if k not in ("created",)]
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

    def write(self, record: ExpertRecord) -> None:
        record.check(str(self.root))  # its id becomes a file name here
        arrays = {f"ref_{k}": v for k, v in record.signals.items()}
        arrays.update(learned=record.learned, applied=record.applied, error=record.error,
                      peak_history=record.peak_history)
        meta = {"id": record.id, "axis": record.axis, "profile": list(record.profile),
                "constant_velocity_window": list(record.constant_velocity_window),
                "trials": record.trials, "best_trial": record.best_trial,
                "converged": record.converged, "certificate": record.certificate}
        arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
        _atomic_write(self.root / "trajectories" / f"{record.id}.npz",
                      lambda s: np.savez(s, **arrays))
        line = {"id": record.id, "trials": record.trials,
                "final_peak_error": record.final_peak_error, "time": time.time()}
        with open(self.root / "log.jsonl", "a", encoding="utf-8") as log:
            log.write(json.dumps(line) + "\n")


def read_record(path: str | Path) -> ExpertRecord:
    """One record file, checked (``ExpertRecord.check``)."""
    try:
        record = _read_record(path)
    except (KeyError, TypeError, json.JSONDecodeError, UnicodeDecodeError,
            zipfile.BadZipFile, EOFError) as exc:
        raise ValueError(f"{path}: not a record of an expert dataset ({exc!r})") from exc
    return record.check(str(path))


def _read_record(path: str | Path) -> ExpertRecord:
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(bytes(data["meta"]).decode())
        return ExpertRecord(
            id=meta["id"], axis=meta["axis"], profile=tuple(meta["profile"]),
            constant_velocity_window=tuple(meta["constant_velocity_window"]),
            signals={k: data[f"ref_{k}"].copy() for k in SIGNALS},
            learned=data["learned"].copy(), applied=data["applied"].copy(),
            error=data["error"].copy(), peak_history=data["peak_history"].copy(),
            trials=int(meta["trials"]), best_trial=int(meta["best_trial"]),
            converged=bool(meta["converged"]), certificate=float(meta["certificate"]))


@dataclass
class ExpertDataset:
    manifest: dict
    records: list[ExpertRecord]          # sorted by id

    @property
    def ids(self) -> list[str]:
        return [r.id for r in self.records]

    def subset(self, ids: list[str]) -> ExpertDataset:
        """The records with these ids (KeyError for one that is not here)."""
        by_id = {r.id: r for r in self.records}
        return ExpertDataset(self.manifest, [by_id[i] for i in sorted(ids)])

    def stack(self, name: str) -> np.ndarray:
        """(n_t, n_d) array of a reference signal (position..snap) or of learned, applied,
        error over the records."""
        if name in SIGNALS:
            return np.stack([r.signals[name] for r in self.records])
        return np.stack([getattr(r, name) for r in self.records])


def load_expert_dataset(root: str | Path) -> ExpertDataset:
    """Read a dataset directory, or the bag of an expert run (see dataset_bag.py); a
    missing or foreign manifest is a clear error."""
    root = Path(root)
    path = root / "manifest.json"
    if not path.exists():
        from ilc_expert.dataset_bag import expert_dataset_from_bag, is_bag
        if is_bag(root):
            return expert_dataset_from_bag(root)
        raise FileNotFoundError(f"{root}: no manifest.json and no bag: not an expert "
                                "dataset")
    manifest = json.loads(path.read_text())
    if manifest.get("format") != FORMAT or manifest.get("version") != VERSION:
        raise ValueError(f"{root}: format {manifest.get('format')!r} version "
                         f"{manifest.get('version')!r}, expected {FORMAT!r} {VERSION}")
    records = [read_record(p) for p in sorted((root / "trajectories").glob("*.npz"))]
    return ExpertDataset(manifest, records)
