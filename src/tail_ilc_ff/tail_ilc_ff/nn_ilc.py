"""NN-ILC (the paper's baseline, after Bosma): one small MLP 4 -> 3 x 6 ReLU -> 1 maps
the reference derivatives at a sample, (position, velocity, acceleration, jerk), to the
feedforward at that sample; trained on every sample of every training trajectory.

``nn_ilc_pos`` is the same net given the position features basis_ff found as well:
cos(h k x), sin(h k x) for h = 1..H of the reference position x, the fairest form of the
baseline for an actuator whose force depends on where the mover is. Both are
sample-wise: they serve references of any length.
"""
from __future__ import annotations

import numpy as np
import torch

from tail_ilc_ff.mlp import (
    Standardizer,
    TrainConfig,
    TrainLog,
    load_net,
    mlp,
    net_tensors,
    predict,
    train,
)
from tail_ilc_ff.position_basis import modulations

INPUTS = ("position", "velocity", "acceleration", "jerk")


class NnIlc:
    n_samples = None  # any length

    def __init__(self, hidden: tuple[int, ...] = (6, 6, 6), pitch_m: float | None = None,
                 harmonics: int = 0):
        self.hidden = tuple(int(h) for h in hidden)
        self.pitch_m, self.harmonics = pitch_m, int(harmonics) if pitch_m else 0
        self.net = mlp(len(INPUTS) + 2 * self.harmonics, self.hidden, 1)
        self.norm_x = self.norm_y = None

    def samples(self, signals: dict[str, np.ndarray]) -> np.ndarray:
        """(n_t * n_d, n_inputs) inputs from reference signals of shape (n_t, n_d) each."""
        cols = [np.asarray(signals[k]).reshape(-1) for k in INPUTS]
        if self.harmonics:
            cols += modulations(cols[0], 2 * np.pi / self.pitch_m, self.harmonics)[1:]
        return np.stack(cols, axis=1)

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

    def predict(self, signals: dict[str, np.ndarray]) -> np.ndarray:
        shape = np.atleast_2d(signals["position"]).shape
        X = self.norm_x.apply(self.samples({k: np.atleast_2d(signals[k]) for k in INPUTS}))
        return self.norm_y.invert(predict(self.net, X)).reshape(shape)

    def spec(self) -> dict:
        return {"hidden": list(self.hidden), "pitch_m": self.pitch_m,
                "harmonics": self.harmonics}

    @classmethod
    def from_spec(cls, spec: dict) -> NnIlc:
        return cls(tuple(spec["hidden"]), spec.get("pitch_m"), int(spec.get("harmonics", 0)))

    def tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        return {**net_tensors(self.net, f"{prefix}.net"),
                **self.norm_x.tensors(f"{prefix}.norm_x"),
                **self.norm_y.tensors(f"{prefix}.norm_y")}

    def load_tensors(self, tensors: dict[str, torch.Tensor], prefix: str) -> None:
        load_net(self.net, tensors, f"{prefix}.net")
        self.norm_x = Standardizer.from_tensors(tensors, f"{prefix}.norm_x")
        self.norm_y = Standardizer.from_tensors(tensors, f"{prefix}.norm_y")
