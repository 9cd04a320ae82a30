"""A trained feedforward model: every policy, the DPCA bases, normalization, novelty,
and its directory on disk (model.json + tensors.pt, written atomically; tensors are
loaded with ``weights_only=True``, nothing else is unpickled)."""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from mmpa_sim.feedforward import advanced_acceleration

from tail_ilc_common.dataset import SIGNALS
from tail_ilc_ff.dpca import DPCA
from tail_ilc_ff.lti_ilc import LtiIlc
from tail_ilc_ff.nn_ilc import NnIlc
from tail_ilc_ff.novelty import NoveltyModel
from tail_ilc_ff.tail_ilc import TailIlc

FORMAT, VERSION = "tail_ilc_ff_model", 1
STUDENTS = ("tail_ilc", "tail_ilc_lin", "lti_ilc", "nn_ilc")


class ModelError(ValueError):
    """A model directory that is missing, corrupt or does not fit the request."""


@dataclass
class FeedforwardModel:
    config: dict                       # n_l_r, n_l_f, hidden, mode, sample_time, n_samples...
    dpca_r: DPCA
    dpca_f: DPCA
    students: dict                     # name -> TailIlc | NnIlc
    novelty: NoveltyModel
    metrics: dict = field(default_factory=dict)

    @property
    def policies(self) -> list[str]:
        names = ["mass", *self.students]
        if self.config["mode"] == "correction":
            names += [f"mass+{s}" for s in self.students]
        return names

    def mass(self, signals: dict[str, np.ndarray]) -> np.ndarray:
        """m_hat times the delay-advanced acceleration setpoint [N]."""
        c = self.config
        acc = np.atleast_2d(signals["acceleration"])
        jerk, snap = np.atleast_2d(signals["jerk"]), np.atleast_2d(signals["snap"])
        return c["mass"] * np.stack([advanced_acceleration(a, j, s, c["sample_time"],
                                                           c["delay_samples"])
                                     for a, j, s in zip(acc, jerk, snap, strict=True)])

    def predict(self, policy: str, signals: dict[str, np.ndarray]) -> np.ndarray:
        """Feedforward (n_t, n_d) [N] of a policy for references (n_t, n_d) per signal."""
        if policy not in self.policies:
            raise ModelError(f"policy: unknown {policy!r}; this model serves "
                             f"{', '.join(self.policies)}")
        parts = policy.split("+")
        total = 0.0
        for part in parts:
            if part == "mass":
                total = total + self.mass(signals)
            elif part == "nn_ilc":
                total = total + self.students[part].predict(signals)
            elif part == "lti_ilc":
                total = total + self.students[part].predict(np.atleast_2d(signals["velocity"]))
            else:
                total = total + self.students[part].predict(np.atleast_2d(signals["position"]))
        return total

    def warm_up(self) -> None:
        """One prediction of every policy and one novelty on a resting reference: builds
        the lazily made projection operators (tens of MB) before the first request, so
        that a served request never pays for them and the memory is flat from the start."""
        rest = {k: np.zeros((1, int(self.config["n_samples"]))) for k in SIGNALS}
        for policy in self.policies:
            self.predict(policy, rest)
        self.novelty_score(rest)

    def novelty_score(self, signals: dict[str, np.ndarray]) -> np.ndarray:
        """Novelty of references (n_t, n_d) per signal; <= 1 means like the training class."""
        return self.novelty.score(self.dpca_r, self.config["n_l_r"], signals["position"],
                                  signals["velocity"])

    # ---- files ---------------------------------------------------------------------
    def save(self, directory: str | Path) -> Path:
        """Write model.json + tensors.pt into a temporary folder, then rename it."""
        directory = Path(directory)
        directory.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=directory.parent, prefix=f".{directory.name}."))
        tensors = {"dpca_r.basis": torch.as_tensor(self.dpca_r.basis[:, :self.config["n_l_r"]]),
                   "dpca_r.sv": torch.as_tensor(self.dpca_r.singular_values[:self.config["n_l_r"]]),
                   "dpca_f.basis": torch.as_tensor(self.dpca_f.basis[:, :self.config["n_l_f"]]),
                   "dpca_f.sv": torch.as_tensor(self.dpca_f.singular_values[:self.config["n_l_f"]]),
                   "novelty.velocity_basis": torch.as_tensor(self.novelty.velocity_basis.basis),
                   "novelty.velocity_sv": torch.as_tensor(
                       self.novelty.velocity_basis.singular_values)}
        for name, student in self.students.items():
            tensors.update(student.tensors(name))
        torch.save(tensors, tmp / "tensors.pt")
        digest = hashlib.sha256((tmp / "tensors.pt").read_bytes()).hexdigest()
        doc = {"format": FORMAT, "version": VERSION,
               "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
               "config": self.config, "metrics": self.metrics, "tensors_sha256": digest,
               "novelty": {"position_threshold": self.novelty.position_threshold,
                           "velocity_threshold": self.novelty.velocity_threshold,
                           "margin": self.novelty.margin}}
        (tmp / "model.json").write_text(json.dumps(doc, indent=2))
        old = None
        if directory.exists():
            old = directory.with_name(f".{directory.name}.old-{os.getpid()}")
            os.replace(directory, old)
        os.replace(tmp, directory)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return directory


def load_model(directory: str | Path) -> FeedforwardModel:
    """Load a model directory; anything missing, corrupt or foreign is a ModelError."""
    directory = Path(directory)
    try:
        doc = json.loads((directory / "model.json").read_text())
    except (OSError, ValueError) as exc:
        raise ModelError(f"{directory}: cannot read model.json ({exc})") from exc
    if doc.get("format") != FORMAT or doc.get("version") != VERSION:
        raise ModelError(f"{directory}: format {doc.get('format')!r} version "
                         f"{doc.get('version')!r}, expected {FORMAT!r} {VERSION}")
    path = directory / "tensors.pt"
    try:
        if hashlib.sha256(path.read_bytes()).hexdigest() != doc.get("tensors_sha256"):
            raise ModelError(f"{path}: checksum mismatch (corrupt or replaced file)")
        tensors = torch.load(path, weights_only=True, map_location="cpu")
    except ModelError:
        raise
    except Exception as exc:  # torch raises many types for corrupt files
        raise ModelError(f"{path}: cannot load tensors ({exc})") from exc
    try:
        c = doc["config"]
        dpca_r = DPCA.from_basis(tensors["dpca_r.basis"].numpy(), tensors["dpca_r.sv"].numpy())
        dpca_f = DPCA.from_basis(tensors["dpca_f.basis"].numpy(), tensors["dpca_f.sv"].numpy())
        students = {}
        for name in c["students"]:
            if name == "nn_ilc":
                student = NnIlc(tuple(c["nn_hidden"]))
            elif name == "lti_ilc":
                student = LtiIlc()
            else:
                student = TailIlc(dpca_r, c["n_l_r"], dpca_f, c["n_l_f"],
                                  tuple(c["tail_hidden"]), linear=name == "tail_ilc_lin")
            student.load_tensors(tensors, name)
            students[name] = student
        nov = doc["novelty"]
        novelty = NoveltyModel(
            DPCA.from_basis(tensors["novelty.velocity_basis"].numpy(),
                            tensors["novelty.velocity_sv"].numpy()),
            nov["position_threshold"], nov["velocity_threshold"], nov["margin"])
    except (KeyError, RuntimeError, ValueError) as exc:
        raise ModelError(f"{directory}: inconsistent model ({exc!r})") from exc
    return FeedforwardModel(c, dpca_r, dpca_f, students, novelty, doc.get("metrics", {}))
