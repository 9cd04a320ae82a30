"""The networks of Table I and their training: Adam, minibatches, seeded, with train and
validation loss curves (mean squared error on standardized targets), and early stopping
on the validation loss (``TrainConfig.patience``)."""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn


@dataclass
class Standardizer:
    """z = (x - mean) / std per column (std 0 -> 1), fitted on training data."""

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def fit(cls, X: np.ndarray) -> Standardizer:
        std = X.std(axis=0)
        return cls(X.mean(axis=0), np.where(std > 0, std, 1.0))

    def apply(self, X: np.ndarray) -> np.ndarray:
        return (X - self.mean) / self.std

    def invert(self, Z: np.ndarray) -> np.ndarray:
        return Z * self.std + self.mean

    def tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        return {f"{prefix}.mean": torch.as_tensor(self.mean),
                f"{prefix}.std": torch.as_tensor(self.std)}

    @classmethod
    def from_tensors(cls, tensors: dict[str, torch.Tensor], prefix: str) -> Standardizer:
        return cls(tensors[f"{prefix}.mean"].numpy(), tensors[f"{prefix}.std"].numpy())


class StandardizedNet:
    """The files of a student that is a net ``net`` between the standardizers ``norm_x``
    (inputs) and ``norm_y`` (outputs)."""

    net: nn.Module
    norm_x: Standardizer
    norm_y: Standardizer

    def tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        return {**net_tensors(self.net, f"{prefix}.net"),
                **self.norm_x.tensors(f"{prefix}.norm_x"),
                **self.norm_y.tensors(f"{prefix}.norm_y")}

    def load_tensors(self, tensors: dict[str, torch.Tensor], prefix: str) -> None:
        load_net(self.net, tensors, f"{prefix}.net")
        self.norm_x = Standardizer.from_tensors(tensors, f"{prefix}.norm_x")
        self.norm_y = Standardizer.from_tensors(tensors, f"{prefix}.norm_y")


def net_tensors(net: nn.Module, prefix: str) -> dict[str, torch.Tensor]:
    """The net's parameters under ``<prefix>.<name>``."""
    return {f"{prefix}.{k}": v for k, v in net.state_dict().items()}


def load_net(net: nn.Module, tensors: dict[str, torch.Tensor], prefix: str) -> None:
    """Load the parameters saved by ``net_tensors`` (strict: every one, nothing else)."""
    head = f"{prefix}."
    net.load_state_dict({k[len(head):]: v for k, v in tensors.items() if k.startswith(head)})


def mlp(n_in: int, hidden: tuple[int, ...], n_out: int) -> nn.Sequential:
    """n_in -> hidden... (ReLU) -> n_out, PyTorch default initialization."""
    layers: list[nn.Module] = []
    width = n_in
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU()]
        width = h
    layers.append(nn.Linear(width, n_out))
    return nn.Sequential(*layers)


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 5000
    batch_size: int = 128
    learning_rate: float = 1e-3
    seed: int = 0
    patience: int = 0     # epochs without a lower validation loss before stopping; 0: off


@dataclass
class TrainLog:
    train_loss: list[float] = field(default_factory=list)
    val_loss: list[float] = field(default_factory=list)
    seconds: float = 0.0
    best_epoch: int | None = None     # the epoch whose weights the net keeps (patience > 0)
    stopped_early: bool = False


def train(net: nn.Module, X: np.ndarray, Y: np.ndarray, config: TrainConfig,
          X_val: np.ndarray | None = None, Y_val: np.ndarray | None = None,
          on_epoch: Callable[[int, float, float], None] | None = None,
          eval_every: int = 1) -> TrainLog:
    """Minimize mean ||net(X) - Y||^2 with Adam from a fresh initialization; deterministic
    for a given seed: the weights are initialized here from it (PyTorch's default
    initialization), and the minibatches drawn from it.

    With ``config.patience`` > 0 and validation data, the validation loss (computed every
    ``eval_every`` epochs) is watched: training stops once it has not fallen below its
    best for ``patience`` epochs, and the net keeps the weights of its best epoch."""
    torch.manual_seed(config.seed)
    for layer in net.modules():
        if isinstance(layer, nn.Linear):
            layer.reset_parameters()
    gen = torch.Generator().manual_seed(config.seed)
    Xt = torch.as_tensor(X, dtype=torch.float32)
    Yt = torch.as_tensor(Y, dtype=torch.float32)
    has_val = X_val is not None and len(X_val) > 0
    if has_val:
        Xv = torch.as_tensor(X_val, dtype=torch.float32)
        Yv = torch.as_tensor(Y_val, dtype=torch.float32)
    opt = torch.optim.Adam(net.parameters(), lr=config.learning_rate, fused=True)
    log = TrainLog()
    watch = has_val and config.patience > 0
    best_val, best_state = math.inf, None
    n = len(Xt)
    t0 = time.perf_counter()
    for epoch in range(config.epochs):
        net.train()
        perm = torch.randperm(n, generator=gen)
        total = 0.0
        for start in range(0, n, config.batch_size):
            idx = perm[start:start + config.batch_size]
            opt.zero_grad(set_to_none=True)
            loss = torch.mean((net(Xt[idx]) - Yt[idx]) ** 2)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        log.train_loss.append(total / n)
        val = float("nan")
        if has_val and (epoch % eval_every == 0 or epoch == config.epochs - 1):
            net.eval()
            with torch.no_grad():
                val = float(torch.mean((net(Xv) - Yv) ** 2))
        log.val_loss.append(val)
        if on_epoch is not None:
            on_epoch(epoch, log.train_loss[-1], val)
        if watch and val < best_val:
            best_val, log.best_epoch = val, epoch
            best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
        elif watch and log.best_epoch is not None and epoch - log.best_epoch >= config.patience:
            log.stopped_early = epoch < config.epochs - 1
            break
    if best_state is not None:
        net.load_state_dict(best_state)
    log.seconds = time.perf_counter() - t0
    return log


def predict(net: nn.Module, X: np.ndarray) -> np.ndarray:
    net.eval()
    with torch.no_grad():
        return net(torch.as_tensor(X, dtype=torch.float32)).double().numpy()
