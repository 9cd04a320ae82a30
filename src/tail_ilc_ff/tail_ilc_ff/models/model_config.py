"""What a model of one axis is (the ``config`` of its model.json), as a typed, frozen
dataclass read once: each field declared with its meaning and range
(``tail_ilc_core.declared``), so a hand-edited or foreign model.json is refused naming
the field, never half-used at the first request."""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from tail_ilc_core.declared import check_declared, declare, finite
from tail_ilc_core.trajectory import AXES


def _number(lo: float, hi: float, integer: bool = False):
    def ok(v, _p) -> bool:
        if isinstance(v, bool) or not isinstance(v, int if integer else (int, float)):
            return False
        return finite(v) and lo <= v <= hi
    return ok


def _optional(check):
    return lambda v, p: v is None or check(v, p)


@dataclass(frozen=True)
class ModelConfig:
    axis: str = declare("x", "the axis whose feedforward the model gives", "",
                        f"one of {' '.join(AXES)}", lambda v, p: v in AXES)
    mode: str = declare("correction", "what the expert learned: a correction on top of mass "
                        "feedforward, or the total", "", "correction or total",
                        lambda v, p: v in ("correction", "total"))
    sample_time: float = declare(0.00012, "sample time", "s", "a number in [1e-7, 1] s",
                                 _number(1e-7, 1.0))
    n_samples: int = declare(2, "length of the training tasks", "samples",
                             "an integer in [2, 1e8]", _number(2, 10**8, True))
    mass: float = declare(1.0, "nominal mass (or inertia) of the axis", "kg | kg m^2",
                          "a number in [1e-6, 1e6] kg (or kg m^2)", _number(1e-6, 1e6))
    delay_samples: int = declare(0, "computation delay the mass feedforward advances by",
                                 "samples", "an integer in 0..10", _number(0, 10, True))
    n_l_r: int = declare(1, "latent size of the references' DPCA", "", "an integer >= 1",
                         _number(1, 10**6, True))
    n_l_f: int = declare(1, "latent size of the feedforwards' DPCA", "", "an integer >= 1",
                         _number(1, 10**6, True))
    q_cutoff_hz: float | None = declare(None, "the expert's Q cutoff (None: not recorded)",
                                        "Hz", "a number in (0, 1e6] or null",
                                        _optional(_number(1e-3, 1e6)))
    q_order: int | None = declare(None, "the expert's Q order (None: not recorded)", "",
                                  "an integer in 1..12 or null",
                                  _optional(_number(1, 12, True)))
    default_policy: str = declare("", "the whole feedforward training measured best on "
                                  "held-out tasks (train sets it; a saved model needs it)",
                                  "",
                                  "a string", lambda v, p: isinstance(v, str))
    dataset: str = declare("", "the expert dataset(s) it was trained from", "", "a string",
                           lambda v, p: isinstance(v, str))
    dataset_ids: int = declare(0, "tasks of that dataset", "", "an integer >= 0",
                               _number(0, 10**9, True))
    dataset_fingerprint: str = declare("", "SHA-256 over the dataset's tasks", "",
                                       "a string", lambda v, p: isinstance(v, str))
    training: dict | None = declare(None, "the training settings it was trained with", "",
                                    "a mapping or null",
                                    lambda v, p: v is None or isinstance(v, dict))

    REQUIRED = ("axis", "mode", "sample_time", "n_samples", "mass", "delay_samples",
                "n_l_r", "n_l_f")

    @classmethod
    def from_json(cls, doc) -> ModelConfig:
        """The config section of a model.json (fields it does not know are ignored:
        ``students`` and ``student_specs`` are the model's); a required field missing or
        any field out of its range is a ValueError naming it."""
        if not isinstance(doc, dict):
            raise ValueError(f"config: a mapping, got {type(doc).__name__}")
        for name in cls.REQUIRED:
            if name not in doc:
                raise ValueError(f"config.{name}: missing")
        names = {f.name for f in fields(cls)}
        try:
            config = cls(**{k: v for k, v in doc.items() if k in names})
            check_declared(config)
        except ValueError as exc:
            raise ValueError(f"config: {exc}") from None
        return config

    def as_json(self) -> dict:
        return asdict(self)
