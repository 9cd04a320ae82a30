"""A trained feedforward model of one axis: every policy, the DPCA bases, novelty, and
its directory on disk (model.json + tensors.pt; tensors are loaded with
``weights_only=True``, nothing else is unpickled). Several axes: model_set.py."""
from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from tail_ilc_core.signals import advance
from tail_ilc_core.trajectory import DERIVATIVES, PLANAR_AXES
from tail_ilc_ff.errors import LengthError, ModelError
from tail_ilc_ff.models.model_config import ModelConfig
from tail_ilc_ff.models.novelty import NoveltyModel
from tail_ilc_ff.students.dpca import DPCA
from tail_ilc_ff.students.registry import REGISTRY

FORMAT, VERSION = "tail_ilc_ff_model", 5   # 5: basis_ff's static waves times 1, x~, y~



@dataclass
class FeedforwardModel:
    config: ModelConfig
    dpca_r: DPCA
    dpca_f: DPCA
    students: dict    # name -> a Student (students/registry.py)
    novelty: NoveltyModel
    metrics: dict = field(default_factory=dict)

    @property
    def policies(self) -> list[str]:
        """What this model serves: mass, each student, and (when the students learned a
        correction on top of mass feedforward) each sum mass+<student>."""
        names = ["mass", *self.students]
        if self.config.mode == "correction":
            names += [f"mass+{s}" for s in self.students]
        return names

    @property
    def applied_policies(self) -> list[str]:
        """The policies that are a whole feedforward, to apply as they are."""
        if self.config.mode == "correction":
            return ["mass", *(f"mass+{s}" for s in self.students)]
        return self.policies

    @property
    def default_policy(self) -> str:
        """The whole feedforward that training measured best on held-out tasks
        (training.choose_default: the one place a default is chosen; '' until then)."""
        return self.config.default_policy

    def resolve(self, policy: str) -> str:
        """The policy a request names, '' = the default; ModelError if unknown or if
        none is named and the model has no default (the server's ``default_policy``
        parameter, when set, is what a request that names none names)."""
        policy = policy or self.default_policy
        if not policy:
            raise ModelError(f"policy: none named, and this model has no default (train "
                             f"chooses one); it serves {', '.join(self.policies)}")
        if policy not in self.policies:
            raise ModelError(f"policy: unknown {policy!r}; this model serves "
                             f"{', '.join(self.policies)} (default {self.default_policy})")
        return policy

    def mass(self, refs: dict) -> np.ndarray:
        """m_hat times the delay-advanced acceleration setpoint of the model's axis [N]."""
        c = self.config
        own = refs[c.axis]
        adv = advance({k: np.atleast_2d(own[k]) for k in ("acceleration", "jerk", "snap")},
                      c.sample_time, c.delay_samples)
        return c.mass * adv["acceleration"]

    def max_samples(self, policy: str) -> int | None:
        """The longest reference ``policy`` serves (None: any length)."""
        limits = [self.students[p].n_samples for p in policy.split("+") if p in self.students]
        limits = [n for n in limits if n is not None]
        return min(limits) if limits else None

    def predict(self, policy: str, refs: dict) -> np.ndarray:
        """Feedforward (n_t, n) [N] of the model's axis by a policy, for the references
        of every planar axis {axis: {position..snap: (n_t, n)}}."""
        policy = self.resolve(policy)
        axis = self.config.axis
        total = 0.0
        try:
            for part in policy.split("+"):
                total = total + (self.mass(refs) if part == "mass"
                                 else self.students[part].predict(refs, axis))
        except LengthError as exc:
            raise ModelError(f"{exc} ({policy}; any length: {self.any_length_policies()})") \
                from exc
        return total

    def any_length_policies(self) -> str:
        return ", ".join(p for p in self.applied_policies if self.max_samples(p) is None)

    def warm_up(self) -> None:
        """One prediction of every policy and one novelty on a resting task: builds the
        lazily made operators before the first request, so that a served request never
        pays for them and the memory is flat from the start."""
        rest = rest_refs(self.config.n_samples)
        for policy in self.policies:
            self.predict(policy, rest)
        self.novelty_score(rest)

    def novelty_score(self, refs: dict) -> np.ndarray:
        """Novelty of tasks {axis: {signal: (n_t, n)}}; <= 1 means like the training class."""
        return self.novelty.score(refs)

    # ---- files ---------------------------------------------------------------------
    def write(self, directory: Path) -> None:
        """model.json + tensors.pt (+ metrics.json) into an existing directory."""
        c = self.config
        tensors = {"dpca_r.basis": torch.as_tensor(self.dpca_r.basis[:, :c.n_l_r]),
                   "dpca_r.sv": torch.as_tensor(self.dpca_r.singular_values[:c.n_l_r]),
                   "dpca_f.basis": torch.as_tensor(self.dpca_f.basis[:, :c.n_l_f]),
                   "dpca_f.sv": torch.as_tensor(self.dpca_f.singular_values[:c.n_l_f])}
        for name, student in self.students.items():
            tensors.update(student.tensors(name))
        try:
            torch.save(tensors, directory / "tensors.pt")
        except RuntimeError as exc:  # torch's writer on a full disk, a failed write
            raise OSError(f"{directory / 'tensors.pt'}: not written ({exc})") from exc
        digest = file_sha256(directory / "tensors.pt")
        doc = {"format": FORMAT, "version": VERSION,
               "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
               "config": {**c.as_json(), "students": list(self.students),
                          "student_specs": {n: s.spec() for n, s in self.students.items()}},
               "metrics": self.metrics, "tensors_sha256": digest,
               "tensors_bytes": (directory / "tensors.pt").stat().st_size,
               "novelty": self.novelty.spec()}
        (directory / "model.json").write_text(json.dumps(doc, indent=2))
        if self.metrics:
            (directory / "metrics.json").write_text(json.dumps(self.metrics, indent=2))


def rest_refs(n: int, n_t: int = 1) -> dict:
    """References of every planar axis at rest at 0, (n_t, n) each."""
    return {a: {k: np.zeros((n_t, n)) for k in DERIVATIVES} for a in PLANAR_AXES}


MAX_MODEL_JSON_BYTES = 64 * 2**20
"""A model.json larger than this is not read (it holds settings and metrics: kB)."""


def file_sha256(path: Path, chunk: int = 2**20) -> str:
    """The SHA-256 of a file, read a chunk at a time (a large file is never held whole)."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        while block := stream.read(chunk):
            digest.update(block)
    return digest.hexdigest()


def read_model(directory: str | Path) -> FeedforwardModel:
    """Load a model directory; anything missing, corrupt or foreign is a ModelError.
    Sizes are checked before anything is read: model.json at most
    MAX_MODEL_JSON_BYTES, tensors.pt exactly the ``tensors_bytes`` model.json names."""
    directory = Path(directory)
    for name in ("model.json", "tensors.pt"):  # a FIFO or device would block the reader
        if not (directory / name).is_file():
            raise ModelError(f"{directory}: no regular file {name} (cannot read model.json "
                             "and its tensors)")
    size = (directory / "model.json").stat().st_size
    if size > MAX_MODEL_JSON_BYTES:
        raise ModelError(f"{directory}/model.json: {size} bytes, more than "
                         f"{MAX_MODEL_JSON_BYTES} (not a model's)")
    try:
        doc = json.loads((directory / "model.json").read_text())
    except (OSError, ValueError) as exc:
        raise ModelError(f"{directory}: cannot read model.json ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or doc.get("version") != VERSION:
        found = (doc.get("format"), doc.get("version")) if isinstance(doc, dict) else doc
        raise ModelError(f"{directory}: format/version {found!r}, expected {FORMAT!r} "
                         f"{VERSION} (retrain with `ros2 run tail_ilc_ff train`)")
    path = directory / "tensors.pt"
    expected = doc.get("tensors_bytes")
    if expected is not None and path.stat().st_size != expected:
        raise ModelError(f"{path}: {path.stat().st_size} bytes, model.json names "
                         f"tensors_bytes {expected!r} (corrupt or replaced file)")
    try:
        if file_sha256(path) != doc.get("tensors_sha256"):
            raise ModelError(f"{path}: checksum mismatch (corrupt or replaced file)")
        tensors = torch.load(path, weights_only=True, map_location="cpu")
    except ModelError:
        raise
    except Exception as exc:  # torch raises many types for corrupt files
        raise ModelError(f"{path}: cannot load tensors ({exc})") from exc
    try:
        raw = doc.get("config")
        c = ModelConfig.from_json(raw)
        names, specs = raw.get("students"), raw.get("student_specs")
        if not isinstance(names, list) or not all(x in REGISTRY for x in names):
            raise ValueError(f"config.students: {names!r}, must be a list of "
                             f"{', '.join(REGISTRY)}")
        if not isinstance(specs, dict) or not all(isinstance(specs.get(x), dict)
                                                  for x in names):
            raise ValueError("config.student_specs: must be a spec per student")
        dpca_r = DPCA.from_basis(tensors["dpca_r.basis"].numpy(), tensors["dpca_r.sv"].numpy())
        dpca_f = DPCA.from_basis(tensors["dpca_f.basis"].numpy(), tensors["dpca_f.sv"].numpy())
        students = {}
        for name in names:
            student = REGISTRY[name].load(specs[name], dpca_r, c.n_l_r, dpca_f, c.n_l_f)
            student.load_tensors(tensors, name)
            students[name] = student
        novelty = NoveltyModel.from_spec(doc["novelty"])
        model = FeedforwardModel(c, dpca_r, dpca_f, students, novelty, doc.get("metrics", {}))
        if not model.default_policy:
            raise ValueError("config.default_policy: empty; train chooses a model's "
                             "default on its held-out tasks (a model without one is not "
                             "a trained model)")
        model.resolve(model.default_policy)
    except (KeyError, RuntimeError, ValueError, TypeError, AttributeError) as exc:
        raise ModelError(f"{directory}: inconsistent model ({exc!r})") from exc
    return model
