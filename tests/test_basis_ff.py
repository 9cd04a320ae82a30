"""basis_ff on a plant it was not written for: another magnet pitch, an array aligned
with x and y instead of rotated 45 degrees, other harmonics, couplings and levitation
leaks, another mass error and damping. It reads nothing of the plant; it finds the pitch
and the wavevectors in the expert's signals and tracks as well as the ILC re-learned on
unseen tasks, far below mass feedforward."""
import numpy as np
import pytest
from small_class import PARAMS, PLANAR, build_planar

from ilc_expert.dataset_loader import load_expert_dataset
from tail_ilc_ff.basis_ff import BasisFF, BasisSettings
from tail_ilc_ff.position_basis import search_pitch
from tail_ilc_ff.train_cli import default_config_path, model_config
from tail_ilc_ff.training import tracking_errors, train_students
from tail_ilc_ff.training_config import TrainingConfig

OTHER = PARAMS.replace(
    magnet_pitch=0.0183, mass_error=-0.045, damping=(5.0, 3.5, 2.0, 0.02, 0.02, 0.02),
    wrench_error_terms=(0, 0, 1, 0, 0.005, 0.3,    # Fx -> Fx, x
                        0, 0, 3, 0, 0.0015, 1.1,   # its third harmonic
                        1, 1, 0, 1, 0.004, -0.8,   # Fy -> Fy, y
                        0, 1, 1, 1, 0.002, 0.5,    # Fy -> Fx, x + y
                        1, 2, 0, 1, 0.003, 2.0,    # levitation -> Fy
                        0, 2, 2, 0, 0.001, -1.3))  # levitation -> Fx, second harmonic


@pytest.fixture(scope="module")
def other_plant_datasets(tmp_path_factory):
    train, test = build_planar(tmp_path_factory.mktemp("other_plant"), OTHER)
    return load_expert_dataset(train), load_expert_dataset(test)


@pytest.mark.slow
def test_basis_ff_on_another_plant(other_plant_datasets):
    train, test = other_plant_datasets
    cfg = TrainingConfig.from_yaml(default_config_path())
    models = {}
    for axis in ("x", "y"):
        models[axis], report = train_students(train, cfg, model_config(train, axis, OTHER, "t"),
                                              which=("basis_ff",))
        basis = models[axis].students["basis_ff"]
        assert basis.pitch_m == pytest.approx(OTHER.magnet_pitch, rel=1e-4), report["basis_ff"]
    assert {(1, 0)} <= set(models["x"].students["basis_ff"].waves)
    assert {(0, 1)} <= set(models["y"].students["basis_ff"].waves)
    peaks = tracking_errors(models, test, test.ids, ["mass", "mass+basis_ff"], OTHER, 0)
    basis_peak, ilc, mass = (np.median(peaks[k]) for k in ("mass+basis_ff", "ilc", "mass"))
    assert basis_peak < 1.5 * ilc, (basis_peak, ilc)
    assert basis_peak < mass / 100, (basis_peak, mass)


@pytest.mark.slow
def test_the_held_out_choice_keeps_position_terms_only_where_they_are():
    """A correction c v + dM a + noise has no position dependence: basis_ff keeps no
    wavevector and fits c and dM; modulate it by cos(2 pi x / 21 mm) and a harmonic in
    (2 x + y) and it finds the 21 mm and both wavevectors."""
    rng = np.random.default_rng(3)
    settings = BasisSettings(120e-6, 1, 300.0, 4)
    tasks = [PLANAR.task(m) for m in PLANAR.members("train")[:40]]
    refs = {a: {k: np.stack([next(t for t in task if t.axis == a).signals()[k]
                             for task in tasks]) for k in tasks[0][0].signals()}
            for a in ("x", "y")}
    base, x, y = BasisFF(settings).features.signals(refs)
    plain = 2.0 * base[..., 0] + 0.24 * base[..., 1]        # c = 2 N s/m, dM = 0.24 kg
    noise = 1e-3 * rng.standard_normal(plain.shape)
    half = len(tasks) // 2
    part = lambda d, rows: {a: {k: v[rows] for k, v in s.items()} for a, s in d.items()}  # noqa: E731
    k = 2 * np.pi / 0.021
    modulated = plain * (1 - 0.006 * np.cos(k * x + 0.4) - 0.003 * np.cos(k * (2 * x + y) + 1))
    for target, pitch in ((plain, None), (modulated, 0.021)):
        f = target + noise
        fitted = BasisFF(settings).fit(part(refs, slice(half, None)), f[half:],
                                       (part(refs, slice(None, half)), f[:half]))
        if pitch is None:
            assert fitted.waves == [] and fitted.pitch_m is None, fitted.report
            assert fitted.coefficients[:2] == pytest.approx([2.0, 0.24], rel=1e-3)
        else:
            assert fitted.pitch_m == pytest.approx(pitch, rel=5e-4), fitted.report
            assert {(1, 0), (2, 1)} <= set(fitted.waves), fitted.report
        assert np.sqrt(np.mean((fitted.predict(refs) - target) ** 2)) < 2e-4
    assert fitted.n_samples is None
    moving = np.abs(base[half:, :, 0]) > 1e-9
    found = search_pitch(base[half:][moving][:, :2], f[half:][moving], x[half:][moving],
                         (0.004, 0.2))
    assert found[0].pitch_m == pytest.approx(0.021, rel=1e-3) and found[0].gain > 0.2
