"""The deep-learning side in its fair form for a planar stage: the inputs of every axis
and the 2-D position features, to a network.

Inputs per sample (``PlanarInputs``): the delay-advanced, Q-filtered velocity,
acceleration, jerk, snap and smooth signs of the velocity of every planar axis, and for
each wavevector basis_ff found, cos and sin of k . q and their change since the start
(the static part). Both nets learn the expert's signal of one axis from them.

* ``nn_planar``: a sample-wise MLP (NN-ILC given everything a sample can know).
* ``seq_ilc``: a sequence model over the whole reference, as the paper suggests at the
  end of its TAIL-vs-NN discussion: a non-causal temporal convolutional network (dilated
  1-D convolutions, residual) on the inputs decimated to ``decimation`` x Ts, its output
  brought back to the sample rate by a zero-phase polyphase filter. Fully
  convolutional: it serves any length by construction.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from tail_ilc_core.declared import declare
from tail_ilc_ff.students.basis_ff import dataset_features, fit_basis
from tail_ilc_ff.students.mlp import StandardizedNet, Standardizer, TrainConfig, TrainLog, mlp
from tail_ilc_ff.students.mlp import predict as mlp_predict
from tail_ilc_ff.students.mlp import train as mlp_train
from tail_ilc_ff.students.planar_features import FeatureSettings, PlanarFeatures, cos_sin
from tail_ilc_ff.students.student_api import (
    FEATURES,
    LAYERS,
    POSITIVE,
    FitContext,
    StudentKind,
    layers,
    loader,
    positive,
)


@dataclass(frozen=True)
class PlanarSettings:
    """The one declaration of each setting of nn_planar (``train --set
    nn_planar.NAME=VALUE``)."""

    hidden: tuple = declare((32, 32, 32), "hidden layers", "", LAYERS, layers)
    stride: int = declare(4, "every n-th sample of every task is a training sample", "",
                          POSITIVE, positive)
    epochs: int = declare(20, "epochs", "", POSITIVE, positive)
    batch: int = declare(4096, "minibatch", "", POSITIVE, positive)


@dataclass(frozen=True)
class SeqSettings:
    """The one declaration of each setting of seq_ilc (``train --set seq_ilc.NAME=VALUE``)."""

    channels: int = declare(16, "channels of the temporal convolutional network", "",
                            POSITIVE, positive)
    kernel: int = declare(5, "kernel of its dilated convolutions (dilations 1, 2, 4, ...)",
                          "", POSITIVE, positive)
    levels: int = declare(6, "residual blocks", "", "an integer in [1, 24]",
                          lambda v, p: positive(v, p) and v <= 24)
    decimation: int = declare(4, "it runs at decimation x Ts (f is band-limited by Q)", "",
                              POSITIVE, positive)
    window: int = declare(1024, "training windows", "decimated samples", POSITIVE, positive)
    epochs: int = declare(20, "epochs", "", POSITIVE, positive)
    batch: int = declare(16, "minibatch", "", POSITIVE, positive)


class PlanarInputs:
    """Per-sample inputs (n_t, n, n_in) of references {axis: {signal: (n_t, n)}}."""

    def __init__(self, settings: FeatureSettings, waves):
        self.features = PlanarFeatures(settings)
        self.waves = np.asarray(waves, dtype=float).reshape(-1, 2)   # (W, 2) [rad/m]

    @property
    def n_inputs(self) -> int:
        return self.features.n_base + 4 * len(self.waves)

    def __call__(self, refs: dict, stride: int = 1) -> np.ndarray:
        """(n_t, ceil(n / stride), n_in): every ``stride``-th sample (the filtering at
        the full rate, the position features only where they are kept)."""
        base, x, y = self.features.signals(refs)
        base, x, y = base[:, ::stride], x[:, ::stride], y[:, ::stride]
        cols = [base]
        for kx, ky in self.waves:
            c, s = (a.astype(float) for a in cos_sin(kx * x + ky * y))
            cols += [c[..., None], s[..., None], (c - c[:, :1])[..., None],
                     (s - s[:, :1])[..., None]]
        return np.concatenate(cols, axis=-1)


class NnPlanar(StandardizedNet):
    """Sample-wise MLP of every axis' derivatives and the 2-D position features."""

    n_samples = None  # any length

    def __init__(self, features: FeatureSettings, waves,
                 settings: PlanarSettings = PlanarSettings()):
        self.feature_settings, self.settings = features, settings
        self.hidden, self.stride = tuple(int(h) for h in settings.hidden), int(settings.stride)
        self.inputs = PlanarInputs(features, waves)
        self.net = mlp(self.inputs.n_inputs, self.hidden, 1)
        self.norm_x = self.norm_y = None

    def fit(self, refs, feedforward, config: TrainConfig, val=None, on_epoch=None) -> TrainLog:
        X = self.inputs(refs, self.stride).reshape(-1, self.inputs.n_inputs)
        Y = np.atleast_2d(feedforward)[:, ::self.stride].reshape(-1, 1)
        self.norm_x, self.norm_y = Standardizer.fit(X), Standardizer.fit(Y)
        Xv = Yv = None
        if val is not None:
            Xv = self.norm_x.apply(self.inputs(val[0], self.stride).reshape(-1, X.shape[1]))
            Yv = self.norm_y.apply(np.atleast_2d(val[1])[:, ::self.stride].reshape(-1, 1))
        return mlp_train(self.net, self.norm_x.apply(X).astype(np.float32),
                         self.norm_y.apply(Y).astype(np.float32), config, Xv, Yv, on_epoch)

    def predict(self, refs, axis: str | None = None) -> np.ndarray:
        X = self.inputs(refs)
        shape = X.shape[:2]
        Z = self.norm_x.apply(X.reshape(-1, X.shape[-1]))
        return self.norm_y.invert(mlp_predict(self.net, Z)).reshape(shape)

    def spec(self) -> dict:
        return {"settings": asdict(self.settings), "waves": self.inputs.waves.tolist(),
                **asdict(self.feature_settings)}

    @classmethod
    def from_spec(cls, spec: dict) -> NnPlanar:
        return cls(FeatureSettings.from_spec(spec), spec["waves"], spec["settings"])


def conv_channels_last(layer: nn.Conv1d, x: torch.Tensor) -> torch.Tensor:
    """``layer`` applied to x (N, C, 1, L) stored channels-last, as the 2-D convolution
    of kernel (1, k): oneDNN's fast path on CPU for a few channels (a training step of
    the default net takes about half the time of nn.Conv1d's: bench/train_threads.py)."""
    weight = layer.weight.unsqueeze(2).contiguous(memory_format=torch.channels_last)
    return F.conv2d(x, weight, layer.bias, padding=(0, layer.padding[0]),
                    dilation=(1, layer.dilation[0]))


def conv_1d(layer: nn.Conv1d, x: torch.Tensor) -> torch.Tensor:
    """``layer`` applied as it is, to x (N, C, L)."""
    return layer(x)


class TemporalBlock(nn.Module):
    """x + conv(relu(conv(x))), two dilated non-causal convolutions ('same' length), on
    x (N, C, 1, L) channels-last (``conv_channels_last``) or (N, C, L) (``conv_1d``)."""

    def __init__(self, channels: int, kernel: int, dilation: int):
        super().__init__()
        pad = dilation * (kernel - 1) // 2
        self.a = nn.Conv1d(channels, channels, kernel, padding=pad, dilation=dilation)
        self.b = nn.Conv1d(channels, channels, kernel, padding=pad, dilation=dilation)

    def forward(self, x, conv=conv_channels_last):
        return x + conv(self.b, torch.relu(conv(self.a, torch.relu(x))))


class Tcn(nn.Sequential):
    """(N, n_in, L) -> (N, 1, L): the layers of ``tcn`` run channels-last."""

    def forward(self, x):
        y = x.unsqueeze(2).contiguous(memory_format=torch.channels_last)
        return self._layers(y, conv_channels_last).squeeze(2)

    def reference(self, x):
        """The same function with each Conv1d applied by nn.Conv1d on (N, C, L): what
        ``forward`` is checked and timed against."""
        return self._layers(x, conv_1d)

    def _layers(self, y, conv):
        """The layers in turn, each convolution by ``conv(layer, y)``."""
        for layer in self:
            if isinstance(layer, nn.Conv1d):
                y = conv(layer, y)
            elif isinstance(layer, TemporalBlock):
                y = layer(y, conv)
            else:
                y = layer(y)
        return y


def tcn(n_in: int, channels: int, kernel: int, levels: int) -> Tcn:
    """n_in -> channels, ``levels`` blocks of dilation 1, 2, 4, ..., -> 1 channel."""
    return Tcn(nn.Conv1d(n_in, channels, 1),
               *(TemporalBlock(channels, kernel, 2 ** i) for i in range(levels)),
               nn.ReLU(), nn.Conv1d(channels, 1, 1))


class SeqIlc(StandardizedNet):
    """A temporal convolutional network over the whole (decimated) reference."""

    n_samples = None  # any length

    def __init__(self, features: FeatureSettings, waves, settings: SeqSettings = SeqSettings()):
        self.feature_settings, self.settings = features, settings
        s = settings
        self.channels, self.kernel, self.levels = int(s.channels), int(s.kernel), int(s.levels)
        self.decimation, self.window = int(s.decimation), int(s.window)
        self.inputs = PlanarInputs(features, waves)
        self.net = tcn(self.inputs.n_inputs, self.channels, self.kernel, self.levels)
        self.norm_x = self.norm_y = None

    def _decimated(self, refs) -> np.ndarray:
        """(n_t, n_in, n / decimation) inputs, standardized."""
        X = self.inputs(refs, self.decimation)
        return np.moveaxis(self.norm_x.apply(X), -1, 1).astype(np.float32)

    def fit(self, refs, feedforward, config: TrainConfig, val=None, on_epoch=None) -> TrainLog:
        """Adam on random windows of ``window`` decimated samples (every task, every
        epoch ``n / window`` windows), seeded."""
        X = self.inputs(refs, self.decimation)
        Y = np.atleast_2d(feedforward)[:, ::self.decimation]
        self.norm_x = Standardizer.fit(X.reshape(-1, X.shape[-1]))
        self.norm_y = Standardizer.fit(Y.reshape(-1, 1))
        Xt = torch.as_tensor(np.moveaxis(self.norm_x.apply(X), -1, 1), dtype=torch.float32)
        Yt = torch.as_tensor(self.norm_y.apply(Y[..., None])[..., 0], dtype=torch.float32)
        val_t = None
        if val is not None:
            Xv = self.inputs(val[0], self.decimation)
            val_t = (torch.as_tensor(np.moveaxis(self.norm_x.apply(Xv), -1, 1),
                                     dtype=torch.float32),
                     torch.as_tensor(self.norm_y.apply(
                         np.atleast_2d(val[1])[:, ::self.decimation][..., None])[..., 0],
                         dtype=torch.float32))
        return train_tcn(self.net, Xt, Yt, config, min(self.window, Xt.shape[-1]), val_t,
                         on_epoch)

    def predict(self, refs, axis: str | None = None) -> np.ndarray:
        from scipy.signal import resample_poly  # (1 s of imports a server needs only here)
        n = np.atleast_2d(next(iter(refs.values()))["position"]).shape[1]
        self.net.eval()
        with torch.no_grad():
            out = self.net(torch.as_tensor(self._decimated(refs)))[:, 0].double().numpy()
        y = self.norm_y.invert(out[..., None])[..., 0]
        return resample_poly(y, self.decimation, 1, axis=1, padtype="line")[:, :n]

    def spec(self) -> dict:
        return {"settings": asdict(self.settings), "waves": self.inputs.waves.tolist(),
                **asdict(self.feature_settings)}

    @classmethod
    def from_spec(cls, spec: dict) -> SeqIlc:
        return cls(FeatureSettings.from_spec(spec), spec["waves"], spec["settings"])


def train_tcn(net: nn.Module, X: torch.Tensor, Y: torch.Tensor, config: TrainConfig,
              window: int, val=None, on_epoch=None) -> TrainLog:
    """Minimize the mean squared error on random windows (``config.batch_size`` of them
    per step), deterministic for a given seed."""

    torch.manual_seed(config.seed)
    for layer in net.modules():
        if isinstance(layer, nn.Conv1d):
            layer.reset_parameters()
    gen = torch.Generator().manual_seed(config.seed)
    opt = torch.optim.Adam(net.parameters(), lr=config.learning_rate, fused=True)
    n_t, _, n = X.shape
    steps = max(1, (n_t * max(1, n // window)) // config.batch_size)
    log = TrainLog()
    t0 = time.perf_counter()
    for epoch in range(config.epochs):
        net.train()
        total = 0.0
        for _ in range(steps):
            rows = torch.randint(0, n_t, (config.batch_size,), generator=gen)
            starts = torch.randint(0, n - window + 1, (config.batch_size,), generator=gen)
            idx = starts[:, None] + torch.arange(window)[None]
            xb = X[rows[:, None], :, idx].permute(0, 2, 1)
            yb = Y[rows[:, None], idx]
            opt.zero_grad(set_to_none=True)
            loss = torch.mean((net(xb)[:, 0] - yb) ** 2)
            loss.backward()
            opt.step()
            total += float(loss.detach())
        log.train_loss.append(total / steps)
        v = float("nan")
        if val is not None:
            net.eval()
            with torch.no_grad():
                v = float(torch.mean((net(val[0])[:, 0] - val[1]) ** 2))
        log.val_loss.append(v)
        if on_epoch is not None:
            on_epoch(epoch, log.train_loss[-1], v)
    log.seconds = time.perf_counter() - t0
    return log


# ---- training: nn_planar and seq_ilc (registered in registry.py) --------------------
def _positions(ctx: FitContext) -> np.ndarray:
    """The wavevectors basis_ff found (trained first if it was not), (W, 2) [rad/m]."""
    basis = ctx.trained.get("basis_ff") or fit_basis(ctx)
    return basis.waves


def fit_nn_planar(ctx: FitContext) -> NnPlanar:
    s = ctx.cfg.nn_planar
    return ctx.train_net("nn_planar", NnPlanar(dataset_features(ctx), _positions(ctx), s), s)


def fit_seq(ctx: FitContext) -> SeqIlc:
    s = ctx.cfg.seq_ilc
    return ctx.train_net("seq_ilc", SeqIlc(dataset_features(ctx), _positions(ctx), s), s)


LEARNED = {**FEATURES, "waves": ("wavevectors",)}
NN_PLANAR = StudentKind("nn_planar", "sample-wise MLP of every axis' derivatives and the 2-D "
                        "position features", fit_nn_planar,
                        loader("nn_planar", NnPlanar, LEARNED, PlanarSettings),
                        PlanarSettings)
SEQ_ILC = StudentKind("seq_ilc", "temporal convolutional network over the whole reference, "
                      "every axis and the 2-D position features", fit_seq,
                      loader("seq_ilc", SeqIlc, LEARNED, SeqSettings), SeqSettings)
