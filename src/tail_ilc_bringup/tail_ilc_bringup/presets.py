"""The study's presets (``config/demo.yaml``) as typed, frozen dataclasses, read once:
a key a preset does not know, one it lacks and a value of another kind are refused,
naming the preset and the key."""
from __future__ import annotations

from dataclasses import MISSING, dataclass, fields
from pathlib import Path

import yaml


@dataclass(frozen=True)
class DatasetSpec:
    """An expert dataset the study builds: a set of the class on an axis."""

    key: str                 # train, test, single, ..., test-y
    set: str
    axis: str                # "" = the class's (a planar class: every axis of a task)
    selection: tuple[str, ...]  # build_dataset arguments that pick the members

    @classmethod
    def from_yaml(cls, key: str, d, where: str) -> DatasetSpec:
        if not isinstance(d, dict) or "set" not in d or set(d) - {"set", "axis", "count",
                                                                  "stride"}:
            raise ValueError(f"{where}.datasets.{key}: {d!r}, must be {{set, [axis], "
                             "[count], [stride]}")
        return cls(key, str(d["set"]), str(d.get("axis", "")), tuple(
            a for k in ("count", "stride") if k in d for a in (f"--{k}", str(d[k]))))


@dataclass(frozen=True)
class Timeouts:
    """The demo's own waits [s], the same for every preset."""

    service: float      # one service answer (trajectory, feedforward, trial)
    node_start: float   # a node's service appearing after `ros2 run`
    subscriber: float   # the recorder subscribing to a topic


@dataclass(frozen=True)
class DemoPreset:
    name: str
    class_file: str                 # the trajectory class (config/ of trajectory_server)
    plant: str                      # "" = mmpa_model's config/mmpa.yaml, or a file of config/
    datasets: tuple[DatasetSpec, ...]
    train: tuple[str, ...]          # dataset keys the students train on
    test: tuple[str, ...]           # and report on
    evaluate: dict[str, str]        # the report's tables: dataset key -> title
    tail_epochs: int
    tail_patience: int              # TAIL-ILC's early stopping on held-out tasks; 0 = off
    nn_epochs: int
    net_epochs: int                 # nn_planar, seq_ilc and field_net
    sims: int
    evaluate_train: int             # training tasks evaluated through the sim per policy
    lab_day: dict | None = None     # --lab-day: changes to config/lab_day.yaml

    def dataset(self, key: str) -> DatasetSpec:
        return next(d for d in self.datasets if d.key == key)

    def describe(self) -> str:
        """One line for the report: class, datasets, epochs, sims."""
        def selection(d: DatasetSpec) -> str:
            picks = dict(zip(d.selection[::2], d.selection[1::2], strict=True))
            return ((f", {picks['--count']}" if "--count" in picks else "")
                    + (f", every {_ordinal(int(picks['--stride']))}" if "--stride" in picks
                       else ""))
        sets = ", ".join(f"{d.key} ({d.set}{' on ' + d.axis if d.axis else ''}{selection(d)})"
                         for d in self.datasets)
        tail = (f"at most {self.tail_epochs} epochs (paper 5000), stopped "
                f"{self.tail_patience} after its best held-out loss" if self.tail_patience
                else f"{self.tail_epochs} epochs (paper 5000)")
        return (f"class {self.class_file}; datasets {sets}; TAIL-ILC {tail}, "
                f"NN-ILC {self.nn_epochs} epochs, nn_planar, "
                f"seq_ilc and field_net {self.net_epochs} epochs, {self.sims} sims")


def _typed(where: str, values: dict, cls, skip=()) -> dict:
    """``values`` checked against the fields of ``cls``: none unknown, none missing
    (fields with a default may be left out), each of the field's kind."""
    kinds = {"int": int, "float": (int, float), "str": str, "dict[str, str]": dict,
             "dict | None": (dict, type(None)), "tuple[str, ...]": list}
    known = {f.name: f for f in fields(cls) if f.name not in skip}
    unknown = sorted(set(values) - set(known))
    missing = sorted(n for n, f in known.items() if n not in values and f.default is MISSING)
    if unknown or missing:
        raise ValueError(f"{where}: unknown keys {unknown}, missing {missing}")
    for name, value in values.items():
        kind = kinds.get(str(known[name].type))
        if kind is not None and (isinstance(value, bool) or not isinstance(value, kind)):
            raise ValueError(f"{where}.{name}: {value!r} is not a {known[name].type}")
    return values


def load_presets(path: str | Path) -> tuple[Timeouts, dict[str, DemoPreset]]:
    """(the timeouts, name -> preset) of a demo.yaml."""
    doc = yaml.safe_load(Path(path).read_text())
    if not isinstance(doc, dict) or not isinstance(doc.get("timeouts"), dict):
        raise ValueError(f"{path}: a mapping with `timeouts` and the presets expected")
    timeouts = Timeouts(**_typed(f"{path}: timeouts", doc.pop("timeouts"), Timeouts))
    presets = {}
    for name, raw in doc.items():
        where = f"{path}: {name}"
        if not isinstance(raw, dict):
            raise ValueError(f"{where}: a mapping expected")
        values = dict(raw)
        values["class_file"] = values.pop("class", None)
        _typed(where, values, DemoPreset, skip=("name",))
        values["datasets"] = tuple(DatasetSpec.from_yaml(k, d, where)
                                   for k, d in values["datasets"].items())
        keys = {d.key for d in values["datasets"]}
        for field_name in ("train", "test", "evaluate"):
            unknown = sorted(set(values[field_name]) - keys)
            if unknown:
                raise ValueError(f"{where}.{field_name}: no dataset {unknown}")
            if field_name != "evaluate":
                values[field_name] = tuple(values[field_name])
        presets[name] = DemoPreset(name=name, **values)
    return timeouts, presets


def _ordinal(n: int) -> str:
    """2nd, 3rd, 4th, 11th, 21st."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"
