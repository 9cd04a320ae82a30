"""NN-ILC (the paper's baseline, after Bosma): one small MLP 4 -> 3 x 6 ReLU -> 1 maps
the reference derivatives at a sample, (position, velocity, acceleration, jerk), to the
feedforward at that sample; trained on every sample of every training trajectory."""
from __future__ import annotations

import numpy as np
import torch

from tail_ilc_ff.mlp import TrainConfig, TrainLog, mlp, predict, train
from tail_ilc_ff.tail_ilc import Standardizer

INPUTS = ("position", "velocity", "acceleration", "jerk")


def samples(signals: dict[str, np.ndarray]) -> np.ndarray:
    """(n_t * n_d, 4) inputs from reference signals of shape (n_t, n_d) each."""
    return np.stack([np.asarray(signals[k]).reshape(-1) for k in INPUTS], axis=1)


class NnIlc:
    def __init__(self, hidden: tuple[int, ...] = (6, 6, 6)):
        self.hidden = hidden
        self.net = mlp(len(INPUTS), hidden, 1)
        self.norm_x = self.norm_y = None

    def fit(self, signals: dict[str, np.ndarray], feedforward: np.ndarray,
            config: TrainConfig, val=None, on_epoch=None) -> TrainLog:
        X = samples(signals)
        Y = np.asarray(feedforward).reshape(-1, 1)
        self.norm_x, self.norm_y = Standardizer.fit(X), Standardizer.fit(Y)
        Xv = Yv = None
        if val is not None:
            Xv, Yv = self.norm_x.apply(samples(val[0])), self.norm_y.apply(
                np.asarray(val[1]).reshape(-1, 1))
        return train(self.net, self.norm_x.apply(X).astype(np.float32),
                     self.norm_y.apply(Y).astype(np.float32), config, Xv, Yv, on_epoch)

    def predict(self, signals: dict[str, np.ndarray]) -> np.ndarray:
        shape = np.atleast_2d(signals["position"]).shape
        X = self.norm_x.apply(samples({k: np.atleast_2d(signals[k]) for k in INPUTS}))
        return self.norm_y.invert(predict(self.net, X)).reshape(shape)

    def tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        out = {f"{prefix}.net.{k}": v for k, v in self.net.state_dict().items()}
        for name, norm in (("norm_x", self.norm_x), ("norm_y", self.norm_y)):
            out[f"{prefix}.{name}.mean"] = torch.as_tensor(norm.mean)
            out[f"{prefix}.{name}.std"] = torch.as_tensor(norm.std)
        return out

    def load_tensors(self, tensors: dict[str, torch.Tensor], prefix: str) -> None:
        self.net.load_state_dict({k[len(prefix) + 5:]: v for k, v in tensors.items()
                                  if k.startswith(f"{prefix}.net.")})
        self.norm_x = Standardizer(tensors[f"{prefix}.norm_x.mean"].numpy(),
                                   tensors[f"{prefix}.norm_x.std"].numpy())
        self.norm_y = Standardizer(tensors[f"{prefix}.norm_y.mean"].numpy(),
                                   tensors[f"{prefix}.norm_y.std"].numpy())
