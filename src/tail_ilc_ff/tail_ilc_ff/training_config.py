"""The settings of ``train``, each declared once with its default, meaning and range
(``tail_ilc_core.declared``): ``config/train.yaml`` is generated from them (``make
config``), and ``--set NAME=VALUE`` sets any of them, unknown names, values of another
kind and values out of range refused by name."""
from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import yaml

from tail_ilc_core.declared import check_declared, declare, defaults, finite

HEADER = """\
Settings of `ros2 run tail_ilc_ff train` (each can be set on the command line: --set
NAME=VALUE). Generated from the declarations in tail_ilc_ff/training.py by `make
config`: edit them there, not this file.
Table I of the paper: TAIL-ILC n_l -> 3 x 800 -> n_l, NN-ILC 4 -> 3 x 6 -> 1, Adam,
lr 1e-3, 5000 epochs, minibatch 128. NN-ILC trains on every sample of every training
trajectory (618 x 20833 = 12.9 million samples): minibatches of 128 would make an epoch
100 000 steps, so it uses minibatches of 16384 and 60 epochs (about the same number of
gradient steps as TAIL-ILC's 5000 epochs x 5 minibatches, on 128x as many samples)."""


def _positive(v, p) -> bool:
    return not isinstance(v, bool) and int(v) == v and v > 0


def _layers(v, p) -> bool:
    return len(v) > 0 and all(_positive(n, p) for n in v)


def _fraction(v, p) -> bool:
    return finite(v) and 0 <= v < 1


POSITIVE, LAYERS = "an integer > 0", "one or more layer widths > 0"


@dataclass(frozen=True)
class TrainingConfig:
    """The training settings, each declared once (``config/train.yaml`` is generated
    from these declarations)."""

    reconstruction_tolerance: float = declare(
        0.002, "n_l: smallest with mean ||f - T_D T_E f|| <= this x mean ||f||", "",
        "in (0, 1)", lambda v, p: finite(v) and 0 < v < 1, section="DPCA and TAIL-ILC")
    n_l: int = declare(0, "fixed latent size for both bases; 0 = choose from the tolerance",
                       "", "an integer >= 0", lambda v, p: int(v) == v and v >= 0)
    max_n_l: int = declare(618, "the largest latent size tried", "", POSITIVE, _positive)
    tail_hidden: tuple = declare((800, 800, 800), "tail_ilc: hidden layers", "", LAYERS,
                                 _layers)
    tail_epochs: int = declare(5000, "tail_ilc: epochs", "", POSITIVE, _positive)
    tail_batch: int = declare(128, "tail_ilc: minibatch", "", POSITIVE, _positive)
    learning_rate: float = declare(0.001, "Adam's learning rate of every net", "", "> 0",
                                   lambda v, p: finite(v) and v > 0)
    nn_hidden: tuple = declare((6, 6, 6), "nn_ilc: hidden layers", "", LAYERS, _layers,
                               section="NN-ILC")
    nn_epochs: int = declare(60, "nn_ilc: epochs", "", POSITIVE, _positive)
    nn_batch: int = declare(16384, "nn_ilc: minibatch", "", POSITIVE, _positive)
    ridge_alphas: tuple = declare(
        (1.0e-6, 1.0e-4, 1.0e-2, 1.0), "tail_ilc_lin: ridges tried, chosen on held-out "
        "trajectories", "", "one or more values > 0", lambda v, p: len(v) > 0 and finite(v)
        and min(v) > 0, section="the closed-form students")
    lti_taps: int = declare(4096, "lti_ilc: impulse response kept for lags |m| <= this",
                            "samples", POSITIVE, _positive)
    lti_ridge: float = declare(1.0e-9, "lti_ilc: ridge, relative to the largest bin power",
                               "", ">= 0", lambda v, p: finite(v) and v >= 0)
    basis_pitch_range_m: tuple = declare(
        (0.004, 0.2), "basis_ff: candidate pitches of the position dependence", "m",
        "[min, max] with 0 < min < max", lambda v, p: len(v) == 2 and finite(v)
        and 0 < v[0] < v[1])
    basis_max_harmonic: int = declare(5, "basis_ff: wavevectors max(|n_x|, |n_y|) <= this "
                                      "tried on held-out data", "", POSITIVE, _positive)
    basis_candidates: int = declare(2, "basis_ff: periodogram peaks per direction tried on "
                                    "held-out data", "", POSITIVE, _positive)
    basis_min_gain: float = declare(0.0005, "basis_ff: keep the fewest wavevectors within "
                                    "this share of the best held-out error", "", "in [0, 1)",
                                    _fraction)
    planar_hidden: tuple = declare((32, 32, 32), "nn_planar: hidden layers", "", LAYERS,
                                   _layers, section="the planar nets")
    planar_stride: int = declare(4, "nn_planar: every n-th sample of every task is a "
                                 "training sample", "", POSITIVE, _positive)
    planar_epochs: int = declare(20, "nn_planar: epochs", "", POSITIVE, _positive)
    planar_batch: int = declare(4096, "nn_planar: minibatch", "", POSITIVE, _positive)
    seq_channels: int = declare(16, "seq_ilc: channels of the temporal convolutional "
                                "network", "", POSITIVE, _positive)
    seq_kernel: int = declare(5, "seq_ilc: kernel of its dilated convolutions (dilations "
                              "1, 2, 4, ...)", "", POSITIVE, _positive)
    seq_levels: int = declare(6, "seq_ilc: residual blocks", "", POSITIVE, _positive)
    seq_decimation: int = declare(4, "seq_ilc: it runs at decimation x Ts (f is "
                                  "band-limited by Q)", "", POSITIVE, _positive)
    seq_window: int = declare(1024, "seq_ilc: training windows", "decimated samples",
                              POSITIVE, _positive)
    seq_epochs: int = declare(20, "seq_ilc: epochs", "", POSITIVE, _positive)
    seq_batch: int = declare(16, "seq_ilc: minibatch", "", POSITIVE, _positive)
    novelty_margin: float = declare(
        1.25, "novelty 1 = this x the training class's top speed per direction, largest "
        "size", "", "> 0", lambda v, p: finite(v) and v > 0, section="novelty, validation, "
        "metrics")
    novelty_place_margin: float = declare(
        0.25, "novelty 1 = this share of the training positions' box beyond it", "", ">= 0",
        lambda v, p: finite(v) and v >= 0)
    validation_fraction: float = declare(
        0.1, "of the training tasks, held out: every choice (the default policy too) is "
        "made on them", "", "in [0, 1)", _fraction)
    eval_trajectories: int = declare(10, "e_train, e_test, peak tracking: averaged over "
                                     "this many", "", POSITIVE, _positive)
    tracking_seed: int = declare(0, "which trajectories the metrics draw (seed + 1..4 per "
                                 "metric)", "", "an integer >= 0", lambda v, p: v >= 0)
    seed: int = declare(0, "split, net initialization, minibatches", "", "an integer >= 0",
                        lambda v, p: v >= 0)

    @classmethod
    def from_yaml(cls, path: str | Path | None = None, settings: dict | None = None,
                  **overrides) -> TrainingConfig:
        """The declared defaults, then the settings of the file ``path`` (a name it does
        not know is refused), then ``settings`` (name -> value, from ``--set``), then
        ``overrides`` (those that are not None); every value of the kind of its default
        and within its declared range, or a ValueError naming it."""
        values = defaults(cls)
        given = (yaml.safe_load(Path(path).read_text()) or {}) if path else {}
        if not isinstance(given, dict):
            raise ValueError(f"{path}: not a mapping of training settings")
        for where, changes in ((str(path), given), ("--set", settings or {}),
                               ("--set", {k: v for k, v in overrides.items() if v is not None})):
            for name, value in changes.items():
                if name not in values:
                    raise ValueError(f"{where} {name}: unknown training setting; known: "
                                     f"{', '.join(sorted(values))}")
                values[name] = _same_kind(name, defaults(cls)[name], value)
        config = cls(**values)
        check_declared(config)
        return config

    def as_dict(self) -> dict:
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in fields(self)}


def _same_kind(name: str, default, value):
    """``value`` if it is of the kind of ``default`` (an int is a float too; a list is a
    tuple), else ValueError naming the setting."""
    if isinstance(default, tuple):
        if isinstance(value, (list, tuple)) and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            return tuple(value)
    elif isinstance(value, bool) == isinstance(default, bool) and (
            isinstance(value, type(default))
            or (isinstance(default, float) and isinstance(value, int))):
        return float(value) if isinstance(default, float) else value
    raise ValueError(f"--set {name}={value!r}: must be a {type(default).__name__} like "
                     f"{default!r}")
