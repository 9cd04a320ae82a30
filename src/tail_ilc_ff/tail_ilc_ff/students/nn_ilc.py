"""NN-ILC (the paper's baseline, after Bosma): one small MLP 4 -> 3 x 6 ReLU -> 1 maps
the reference derivatives of its axis at a sample, (position, velocity, acceleration,
jerk), to the feedforward at that sample; trained on every sample of every training
trajectory. Sample-wise: it serves references of any length. Its planar form, with
every axis and the 2-D position features, is planar_nets.NnPlanar.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from tail_ilc_core.declared import declare
from tail_ilc_core.trajectory import DERIVATIVES
from tail_ilc_ff.students.mlp import (
    StandardizedNet,
    Standardizer,
    TrainConfig,
    TrainLog,
    mlp,
    predict,
    train,
)
from tail_ilc_ff.students.student_api import (
    LAYERS,
    POSITIVE,
    FitContext,
    StudentKind,
    layers,
    loader,
    positive,
)

INPUTS = DERIVATIVES[:4]   # position..jerk


@dataclass(frozen=True)
class NnSettings:
    """The one declaration of each setting (``train --set nn_ilc.NAME=VALUE``)."""

    hidden: tuple = declare((6, 6, 6), "hidden layers", "", LAYERS, layers)
    epochs: int = declare(60, "epochs", "", POSITIVE, positive)
    batch: int = declare(16384, "minibatch", "", POSITIVE, positive)


class NnIlc(StandardizedNet):
    n_samples = None  # any length

    def __init__(self, settings: NnSettings = NnSettings()):
        self.settings = settings
        self.hidden = tuple(int(h) for h in settings.hidden)
        self.net = mlp(len(INPUTS), self.hidden, 1)
        self.norm_x = self.norm_y = None

    def samples(self, signals: dict[str, np.ndarray]) -> np.ndarray:
        """(n_t * n_d, n_inputs) inputs from reference signals of shape (n_t, n_d) each."""
        return np.stack([np.asarray(signals[k]).reshape(-1) for k in INPUTS], axis=1)

    def fit(self, signals: dict[str, np.ndarray], feedforward: np.ndarray,
            config: TrainConfig, val=None, on_epoch=None) -> TrainLog:
        X = self.samples(signals)
        Y = np.asarray(feedforward).reshape(-1, 1)
        self.norm_x, self.norm_y = Standardizer.fit(X), Standardizer.fit(Y)
        Xv = Yv = None
        if val is not None:
            Xv, Yv = self.norm_x.apply(self.samples(val[0])), self.norm_y.apply(
                np.asarray(val[1]).reshape(-1, 1))
        return train(self.net, self.norm_x.apply(X).astype(np.float32),
                     self.norm_y.apply(Y).astype(np.float32), config, Xv, Yv, on_epoch)

    def predict(self, refs: dict, axis: str) -> np.ndarray:
        signals = refs[axis]
        shape = np.atleast_2d(signals["position"]).shape
        X = self.norm_x.apply(self.samples({k: np.atleast_2d(signals[k]) for k in INPUTS}))
        return self.norm_y.invert(predict(self.net, X)).reshape(shape)

    def spec(self) -> dict:
        return {"settings": asdict(self.settings)}

    @classmethod
    def from_spec(cls, spec: dict) -> NnIlc:
        return cls(spec["settings"])


# ---- training (registered in registry.py) -------------------------------------------
def fit_nn(ctx: FitContext) -> NnIlc:
    s = ctx.cfg.nn_ilc
    nn = NnIlc(s)
    t0 = time.perf_counter()
    held = ctx.held_out()
    own = ctx.axis
    log = nn.fit({k: v[ctx.fit] for k, v in ctx.own.items()}, ctx.learned[ctx.fit],
                 ctx.train_config(s.epochs, s.batch),
                 (held[0][own], held[1]) if held else None, ctx.progress("nn_ilc", s.epochs))
    ctx.log("nn_ilc", time.perf_counter() - t0, log)
    return nn


KIND = StudentKind("nn_ilc", "NN-ILC (the paper's baseline): sample-wise MLP of (p, v, a, j)",
                   fit_nn, loader("nn_ilc", NnIlc, {}, NnSettings), NnSettings)
