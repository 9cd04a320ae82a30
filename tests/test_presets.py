"""The study's presets are typed and read once: every shipped preset loads, and a
preset with a key too many, a key too few, a value of another kind or a dataset it does
not build is refused, naming the preset and the key."""
import pytest
import yaml
from conftest import ROOT

from tail_ilc_bringup.presets import DemoPreset, load_presets

DEMO = ROOT / "src/tail_ilc_bringup/config/demo.yaml"


def test_every_shipped_preset_loads():
    timeouts, presets = load_presets(DEMO)
    assert {"default", "paper", "smoke"} <= set(presets)
    assert timeouts.node_start > 0
    for name, preset in presets.items():
        assert isinstance(preset, DemoPreset) and preset.name == name
        assert preset.dataset(preset.train[0]).key == preset.train[0]
        assert set(preset.evaluate) <= {d.key for d in preset.datasets}


@pytest.mark.parametrize("change, message", [
    (lambda p: p.update(epochs=5), "smoke: unknown keys ['epochs']"),
    (lambda p: p.pop("sims"), "missing ['sims']"),
    (lambda p: p.update(sims="two"), "smoke.sims: 'two' is not a int"),
    (lambda p: p.update(train=["nope"]), "smoke.train: no dataset ['nope']"),
    (lambda p: p["datasets"].update(x={"axis": "y"}), "smoke.datasets.x"),
])
def test_a_wrong_preset_is_refused_by_name(tmp_path, change, message):
    doc = yaml.safe_load(DEMO.read_text())
    change(doc["smoke"])
    path = tmp_path / "demo.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ValueError) as exc:
        load_presets(path)
    assert message in str(exc.value)
