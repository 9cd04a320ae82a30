"""field_net: the deep side in its fair form on a planar stage, a neural field of the
position that multiplies the commanded signals of every axis.

    f(t) = sum_c B_c(t) g_c(q(t)) + h(q(t)) - h(q(0)),   (g, h) = MLP(phi(q))

with B_c the Q-filtered, advanced base channels of every planar axis (velocity ..
snap, the drag signs: planar_features.py), phi(q) Fourier features of the position,
cos and sin of k . q for the wavevectors basis_ff found and for ``features`` random
wavevectors (Gaussian, of scale 2 pi / ``scale_m``, seeded) beside q~ itself, and the
MLP's last layer one output per channel and one for the static field. The same form
as basis_ff's, its fields a network instead of a linear basis: what a neural field
learns that a basis cannot, and what it costs, beside nn_planar (which sees the same
inputs but not this structure) and seq_ilc.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from tail_ilc_core.declared import declare, finite
from tail_ilc_ff.students.basis_ff import dataset_features
from tail_ilc_ff.students.mlp import Standardizer, TrainConfig, TrainLog, load_net, mlp, net_tensors
from tail_ilc_ff.students.mlp import train as mlp_train
from tail_ilc_ff.students.planar_features import FeatureSettings, PlanarFeatures
from tail_ilc_ff.students.student_api import (
    FEATURES,
    LAYERS,
    POSITIVE,
    FitContext,
    StudentKind,
    layers,
    loader,
    non_negative,
    positive,
)


class FieldModule(nn.Module):
    """Rows [x, y, x0, y0, B_1 .. B_C] (standardized B) -> the standardized force."""

    def __init__(self, waves: np.ndarray, center, scale: float, n_base: int,
                 hidden: tuple[int, ...]):
        super().__init__()
        self.register_buffer("waves", torch.as_tensor(np.asarray(waves, dtype=np.float32)))
        self.center = tuple(float(c) for c in center)
        self.scale = float(scale)
        self.n_base = n_base
        self.body = mlp(2 * len(waves) + 2, hidden, n_base + 1)

    def features(self, q: torch.Tensor) -> torch.Tensor:
        phase = q @ self.waves.T
        local = (q - torch.tensor(self.center, dtype=q.dtype)) / self.scale
        return torch.cat([torch.cos(phase), torch.sin(phase), local], dim=1)

    def forward(self, rows: torch.Tensor) -> torch.Tensor:
        out = self.body(self.features(rows[:, :2]))
        start = self.body(self.features(rows[:, 2:4]))[:, -1:]
        return (rows[:, 4:] * out[:, :-1]).sum(dim=1, keepdim=True) + out[:, -1:] - start


@dataclass(frozen=True)
class FieldSettings:
    """The one declaration of each setting of field_net (``train --set
    field_net.NAME=VALUE``)."""

    hidden: tuple = declare((64, 64), "hidden layers of the neural field", "", LAYERS, layers)
    features: int = declare(32, "random Fourier wavevectors beside basis_ff's", "",
                            "an integer >= 0", non_negative)
    scale_m: float = declare(0.05, "the random wavevectors' scale 2 pi / scale", "m",
                             "> 0 m", lambda v, p: finite(v) and v > 0)
    stride: int = declare(16, "every n-th sample of every task is a training sample", "",
                          POSITIVE, positive)
    epochs: int = declare(10, "epochs (stopped early on the held-out loss)", "", POSITIVE,
                          positive)
    batch: int = declare(4096, "minibatch", "", POSITIVE, positive)


class NeuralField:
    """The neural field of one axis (module docstring)."""

    name = "field_net"
    n_samples = None  # any length

    def __init__(self, features: FeatureSettings, waves, center, scale: float,
                 settings: FieldSettings = FieldSettings()):
        self.feature_settings, self.settings = features, settings
        self.hidden, self.stride = tuple(int(h) for h in settings.hidden), int(settings.stride)
        self.features = PlanarFeatures(features)
        self.waves = np.asarray(waves, dtype=float).reshape(-1, 2)
        self.center, self.scale = tuple(float(c) for c in center), float(scale)
        self.net = FieldModule(self.waves, self.center, self.scale, self.features.n_base,
                               self.hidden)
        self.norm_b = self.norm_y = None

    def rows(self, refs, stride: int = 1) -> np.ndarray:
        """(n_t, n / stride, 4 + C) float32: x, y, the task's start, the channels scaled."""
        base, x, y = self.features.signals(refs)
        n_t, n = x.shape
        sub = slice(None, None, stride)
        m = x[:, sub].shape[1]
        out = np.empty((n_t, m, 4 + base.shape[-1]), dtype=np.float32)
        out[..., 0], out[..., 1] = x[:, sub], y[:, sub]
        out[..., 2], out[..., 3] = x[:, :1], y[:, :1]
        out[..., 4:] = base[:, sub] / (self.norm_b.std if self.norm_b is not None else 1.0)
        return out

    def fit(self, refs, feedforward, config: TrainConfig, val=None, on_epoch=None) -> TrainLog:
        base = self.features.signals(refs)[0][:, ::self.stride]
        self.norm_b = Standardizer(np.zeros(base.shape[-1]),
                                   Standardizer.fit(base.reshape(-1, base.shape[-1])).std)
        X = self.rows(refs, self.stride).reshape(-1, 4 + base.shape[-1])
        Y = np.atleast_2d(feedforward)[:, ::self.stride].reshape(-1, 1)
        self.norm_y = Standardizer(np.zeros(1), Standardizer.fit(Y).std)
        Xv = Yv = None
        if val is not None:
            Xv = self.rows(val[0], self.stride).reshape(-1, X.shape[1])
            Yv = np.atleast_2d(val[1])[:, ::self.stride].reshape(-1, 1) / self.norm_y.std
        return mlp_train(self.net, X, (Y / self.norm_y.std).astype(np.float32), config, Xv, Yv,
                         on_epoch)

    def predict(self, refs, axis: str | None = None) -> np.ndarray:
        X = self.rows(refs)
        self.net.eval()
        with torch.no_grad():
            out = self.net(torch.as_tensor(X.reshape(-1, X.shape[-1]))).double().numpy()
        return (out[:, 0] * self.norm_y.std[0]).reshape(X.shape[:2])

    def spec(self) -> dict:
        return {"settings": asdict(self.settings), "waves": self.waves.tolist(),
                "center": list(self.center), "scale": self.scale,
                **asdict(self.feature_settings)}

    @classmethod
    def from_spec(cls, spec: dict) -> NeuralField:
        return cls(FeatureSettings.from_spec(spec), spec["waves"], spec["center"],
                   float(spec["scale"]), spec["settings"])

    def tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        return {**net_tensors(self.net, f"{prefix}.net"),
                f"{prefix}.b_std": torch.as_tensor(self.norm_b.std),
                f"{prefix}.y_std": torch.as_tensor(self.norm_y.std)}

    def load_tensors(self, tensors: dict[str, torch.Tensor], prefix: str) -> None:
        load_net(self.net, tensors, f"{prefix}.net")
        b_std, y_std = tensors[f"{prefix}.b_std"].numpy(), tensors[f"{prefix}.y_std"].numpy()
        self.norm_b = Standardizer(np.zeros_like(b_std), b_std)
        self.norm_y = Standardizer(np.zeros_like(y_std), y_std)


def fit_field(ctx: FitContext) -> NeuralField:
    from tail_ilc_ff.students.planar_nets import _positions

    s = ctx.cfg.field_net
    basis = ctx.trained.get("basis_ff")
    center, scale = (basis.design.center, basis.design.scale) if basis is not None else (
        (0.0, 0.0), 0.25)
    rng = np.random.default_rng(ctx.cfg.seed)
    random = rng.standard_normal((int(s.features), 2)) * (2 * np.pi / s.scale_m)
    waves = np.concatenate([_positions(ctx), random])
    field = NeuralField(dataset_features(ctx), waves, center, scale, s)
    return ctx.train_net("field_net", field, s, patience=3)


LEARNED = {**FEATURES, "waves": ("wavevectors",), "center": ("pair",),
           "scale": ("float", 1e-9, 1e3)}
KIND = StudentKind("field_net", "a neural field of the position (Fourier features) that "
                   "multiplies every axis' signals, the form basis_ff fits, learned by a net",
                   fit_field, loader("field_net", NeuralField, LEARNED, FieldSettings),
                   FieldSettings)
