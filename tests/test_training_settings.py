"""A student's settings are declared once: the value ``train --set`` accepts is the value
the loader accepts in a model's spec, and a flat old name is refused with the new one."""
from __future__ import annotations

from dataclasses import asdict, fields

import pytest

from tail_ilc_core.declared import declared
from tail_ilc_ff.students.registry import REGISTRY
from tail_ilc_ff.students.student_api import checked_spec
from tail_ilc_ff.training.training_config import TrainingConfig

KINDS = [k for k in REGISTRY.values() if k.settings is not None]


def _other_values(settings: type) -> dict:
    """Per field, a value other than its default that its declaration allows (bigger
    numbers first: the old schemas refused values train took, lti_ilc's ridge 2.0)."""
    out = {}
    for f in fields(settings):
        decl, default = declared(settings)[f.name], f.default
        if isinstance(default, bool) or isinstance(default, tuple):
            continue
        for value in (default * 10, default * 2 + 1, default + 1, default / 2):
            value = type(default)(value)
            try:
                if value != default and decl.ok(value, None):
                    out[f.name] = value
                    break
            except (TypeError, ValueError):
                continue
    return out


@pytest.mark.parametrize("kind", KINDS, ids=[k.name for k in KINDS])
def test_every_value_train_accepts_is_one_a_model_loads_with(kind):
    section = kind.settings_section
    values = _other_values(kind.settings)
    assert values, f"{kind.name}: no setting to vary"
    for name, value in values.items():
        cfg = TrainingConfig.from_yaml(settings={f"{section}.{name}": value})
        stored = asdict(getattr(cfg, section))
        assert stored[name] == value
        spec = checked_spec(kind.name, {"settings": stored}, {}, kind.settings)
        assert getattr(spec["settings"], name) == value


@pytest.mark.parametrize("kind", KINDS, ids=[k.name for k in KINDS])
def test_a_spec_out_of_the_declared_range_is_refused_at_load_by_name(kind):
    name = next(f.name for f in fields(kind.settings) if isinstance(f.default, int)
                and not isinstance(f.default, bool))
    stored = {**asdict(kind.settings()), name: -1}
    with pytest.raises(ValueError, match=rf"student_specs\.{kind.name}\.settings\.{name}"):
        checked_spec(kind.name, {"settings": stored}, {}, kind.settings)
    missing = asdict(kind.settings())
    missing.pop(name)
    with pytest.raises(ValueError, match=f"missing {name}"):
        checked_spec(kind.name, {"settings": missing}, {}, kind.settings)


def test_an_old_flat_name_is_refused_with_its_new_name():
    with pytest.raises(ValueError, match=r"lti_ridge: unknown .* lti_ilc\.ridge"):
        TrainingConfig.from_yaml(settings={"lti_ridge": 2.0})
    with pytest.raises(ValueError, match=r"seq_ilc\.levels"):
        TrainingConfig.from_yaml(settings={"seq_levels": 3})
    with pytest.raises(ValueError, match=r"basis_ff\.bogus: unknown setting; known: "):
        TrainingConfig.from_yaml(settings={"basis_ff.bogus": 3})
    with pytest.raises(ValueError, match=r"tail_ilc\.epochs='many': must be a int"):
        TrainingConfig.from_yaml(settings={"tail_ilc.epochs": "many"})
    with pytest.raises(ValueError, match=r"basis_ff: the settings of a student, a mapping"):
        TrainingConfig.from_yaml(settings={"basis_ff": 3})
    assert TrainingConfig.from_yaml(settings={"basis_ff": {"max_waves": 9}}).basis_ff.max_waves \
        == 9


def test_a_model_trained_with_a_setting_the_old_schema_refused_loads(small_datasets,
                                                                    tmp_path):
    """lti_ilc's ridge 2.0 (the old spec schema allowed [0, 1]): trained, saved, loaded."""
    from tail_ilc_ff.models.model_set import load_models
    from tail_ilc_ff.training.train_cli import main as train_main

    out = tmp_path / "m"
    assert train_main(["--dataset", str(small_datasets[0]), "--output", str(out),
                       "--students", "lti_ilc", "--set", "lti_ilc.ridge=2.0",
                       "--no-progress"]) == 0
    student = load_models(out).models["x"].students["lti_ilc"]
    assert student.settings.ridge == 2.0 and student.ridge == 2.0
