"""basis_ff on a plant it was not written for: another magnet pitch, commutation
amplitude, mass error and damping, on the y axis. It reads nothing of the plant; it finds
the pitch in the expert's signals and tracks as well as the ILC re-learned on unseen
trajectories, far below mass feedforward."""
import numpy as np
import pytest
from small_class import CLASS, PARAMS, build

from ilc_expert.dataset import load_expert_dataset
from tail_ilc_ff.basis_ff import BasisFF, BasisSettings
from tail_ilc_ff.position_basis import search_pitch
from tail_ilc_ff.train_cli import default_config_path, model_config
from tail_ilc_ff.training import TrainingConfig, tracking_errors, train_students

OTHER = PARAMS.replace(magnet_pitch=0.0137, commutation_eps=0.009, mass_error=-0.045,
                       damping=(5.0, 3.5, 2.0, 0.02, 0.02, 0.02))


@pytest.fixture(scope="module")
def other_plant_datasets(tmp_path_factory):
    root = tmp_path_factory.mktemp("other_plant")
    train = [m.id for m in CLASS.members("train")[5::19]][:30]
    test = [m.id for m in CLASS.members("test")[2::7]][:6]
    return (load_expert_dataset(build(root, "train", train, OTHER, "y")),
            load_expert_dataset(build(root, "test", test, OTHER, "y")))


def test_basis_ff_on_another_plant_and_axis(other_plant_datasets):
    train, test = other_plant_datasets
    cfg = TrainingConfig.from_yaml(default_config_path())
    model, report = train_students(train, cfg, model_config(train, "y", OTHER, "test"),
                                   which=("basis_ff",))
    basis = model.students["basis_ff"]
    assert basis.pitch_m == pytest.approx(OTHER.magnet_pitch, rel=1e-3), report["basis_ff"]
    assert basis.harmonics >= 1
    peaks = tracking_errors(model, test, len(test.records), 0, OTHER)
    basis_peak, ilc, mass = (np.median(peaks[k]) for k in ("mass+basis_ff", "ilc", "mass"))
    assert basis_peak < 1.5 * ilc, (basis_peak, ilc)
    assert basis_peak < mass / 100, (basis_peak, mass)


def test_the_held_out_choice_keeps_position_terms_only_where_they_are():
    """A correction c v + dM a + noise has no position dependence: basis_ff keeps none
    (H = 0) and fits c and dM; add eps cos(2 pi x / 21 mm) to it and it finds the 21 mm
    and keeps it."""
    rng = np.random.default_rng(3)
    settings = BasisSettings(120e-6, 1, 300.0, 4)
    trajs = [CLASS.trajectory(m) for m in CLASS.members("train")[::41]]
    sig = {k: np.stack([getattr(t, k) for t in trajs]) for k in
           ("position", "velocity", "acceleration", "jerk", "snap")}
    base, x = BasisFF(settings).features(sig)
    plain = 2.0 * base[..., 0] + 0.24 * base[..., 1]        # c = 2 N s/m, dM = 0.24 kg
    noise = 1e-3 * rng.standard_normal(plain.shape)
    half = len(trajs) // 2
    part = lambda d, rows: {k: v[rows] for k, v in d.items()}  # noqa: E731
    for target, pitch in ((plain, None), (plain * (1 - 0.006 * np.cos(2 * np.pi * x / 0.021
                                                                       + 0.4)), 0.021)):
        y = target + noise
        fitted = BasisFF(settings).fit(part(sig, slice(half, None)), y[half:],
                                       (part(sig, slice(None, half)), y[:half]))
        if pitch is None:
            assert fitted.harmonics == 0 and fitted.pitch_m is None, fitted.report
            assert fitted.coefficients[:2] == pytest.approx([2.0, 0.24], rel=1e-3)
        else:
            assert fitted.pitch_m == pytest.approx(pitch, rel=1e-3), fitted.report
        assert np.sqrt(np.mean((fitted.predict(sig) - target) ** 2)) < 2e-4
    assert fitted.n_samples is None
    found = search_pitch(base[half:].reshape(-1, 4), y[half:].reshape(-1),
                         x[half:].reshape(-1), (0.004, 0.2))
    assert found[0].pitch_m == pytest.approx(0.021, rel=1e-3) and found[0].gain > 0.5
