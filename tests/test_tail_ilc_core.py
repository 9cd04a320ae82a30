"""tail_ilc_ff core: DPCA against numpy's SVD, the students on a small class, the default
policy, references of other lengths, novelty, model files (atomic, refused when corrupt,
never replacing what is not a model)."""
import json
import os

import numpy as np
import pytest
from small_class import CLASS

from ilc_expert.dataset import load_expert_dataset
from tail_ilc_ff.dpca import DPCA
from tail_ilc_ff.model import ModelError
from tail_ilc_ff.model_set import load_models
from tail_ilc_ff.training import eta, signals_of


def test_dpca_is_the_svd_and_reconstructs_exactly_at_full_rank():
    rng = np.random.default_rng(0)
    H = rng.normal(size=(2000, 12)) @ np.diag(np.logspace(0, -3, 12))
    dpca = DPCA(H)
    U, s, _ = np.linalg.svd(H, full_matrices=False)
    assert np.allclose(dpca.singular_values, s, rtol=1e-9)
    assert np.allclose(np.abs(dpca.basis.T @ U), np.eye(12), atol=1e-6)  # same basis
    X = H.T
    assert np.allclose(dpca.decode(dpca.encode(X, 12)), X, atol=1e-10)
    curve = dpca.reconstruction_curve(X)
    scale = np.mean(np.linalg.norm(X, axis=1))  # the curve is exact to ~sqrt(eps) of this
    assert curve[-1] < 1e-6 * scale and np.all(np.diff(curve) <= 1e-9 * scale)
    assert curve[0] == pytest.approx(scale)
    # T_E = Sigma^-1 V^T H^T and T_D = H V Sigma^-1, the paper's formulas.
    lam, V = np.linalg.eigh(H.T @ H)
    V = V[:, ::-1][:, :5]
    sig = np.sqrt(lam[::-1][:5])
    assert np.allclose(np.abs(np.diag(dpca.encoder(5) @ (H @ V / sig))), 1.0, atol=1e-8)


def load_model(path):
    return load_models(path).for_axis("x")


def test_students_on_a_small_class(small_model, small_datasets):
    model = load_model(small_model)
    train, test = (load_expert_dataset(p) for p in small_datasets)
    m = json.loads((small_model / "x" / "metrics.json").read_text())
    # TAIL-ILC beats mass feedforward on training trajectories, through the simulator.
    track = m["peak_tracking_train_m"]
    assert track["mass+tail_ilc"] < track["mass"] / 3
    # The LTI variant beats the paper's TAIL-ILC on held-out trajectories, by far; the
    # latent-linear one is reported beside it (on 36 trajectories it does not win).
    sig, F = signals_of(test, slice(None)), test.stack("learned")
    e_tail = eta(F, model.predict("tail_ilc", sig))
    assert eta(F, model.predict("lti_ilc", sig)) < e_tail / 2
    assert np.isfinite(eta(F, model.predict("tail_ilc_lin", sig)))
    assert m["peak_tracking_test_m"]["mass+lti_ilc"] < m["peak_tracking_test_m"]["mass"] / 3
    for key in ("T_train_s", "T_predict", "e_train_N", "e_test_N"):
        assert set(m[key]) >= {"tail_ilc", "tail_ilc_lin", "lti_ilc", "nn_ilc", "basis_ff",
                               "nn_ilc_pos"}
    e = m["e_test"]["basis_ff"]  # eta (eq. 16), per-sample rms and mean square of one error
    assert e["rms_N"] == pytest.approx(np.sqrt(e["mean_square_N2"]))
    assert e["eta_N"] == pytest.approx(e["rms_N"] * np.sqrt(20833), rel=0.2)
    assert (small_model / "x" / "training_curves.png").stat().st_size > 10_000
    assert (small_model / "x" / "reconstruction.png").exists()


def test_basis_ff_finds_the_commutation_pitch_and_is_the_default(small_model, small_datasets):
    """basis_ff reads nothing of the plant: it finds the magnet pitch in the expert's
    signals; on held-out trajectories it is the best applied policy, within 1.5x of the
    ILC re-learned on them and 100x below mass feedforward."""
    from small_class import PARAMS
    model = load_model(small_model)
    m = model.metrics
    assert model.students["basis_ff"].pitch_m == pytest.approx(PARAMS.magnet_pitch, rel=1e-3)
    assert model.default_policy == "mass+basis_ff" == m["default_policy"]["policy"]
    test = m["peak_tracking_test_median_m"]
    assert test["mass+basis_ff"] < 1.5 * test["ilc"], test
    assert test["mass+basis_ff"] < test["mass"] / 100, test
    assert m["e_test_N"]["basis_ff"] < m["e_test_N"]["tail_ilc"] / 10


def test_other_lengths(small_model, small_datasets):
    """Sample-wise and filter students serve any length, and a shorter or longer
    reference gets what the same move gets inside a class-length one; TAIL-ILC serves a
    shorter one held at rest and refuses a longer one naming its trained length."""
    from tail_ilc_common.trajectory import MotionProfile
    from trajectory_server.generate import generate_trajectory

    model = load_model(small_model)
    prof = MotionProfile(0.21, 0.33, 8.0, 300.0, 3e4)
    signals = {}
    for name, duration in (("class", 2.5), ("short", 0.0), ("long", 3.7)):
        t = generate_trajectory(prof, start_time=0.1, duration=duration)
        signals[name] = {k: getattr(t, k)[None] for k in
                         ("position", "velocity", "acceleration", "jerk", "snap")}
    n_short = signals["short"]["position"].shape[1]
    assert n_short < 20833
    for policy in ("mass", "mass+basis_ff", "mass+lti_ilc", "mass+nn_ilc", "mass+nn_ilc_pos",
                   "mass+tail_ilc"):
        full = model.predict(policy, signals["class"])[0]
        short = model.predict(policy, signals["short"])[0]
        assert short.shape == (n_short,)
        # the same move: the same force while moving (away from the ends' filter edges)
        inner = slice(200, n_short - 2000)
        assert np.allclose(short[inner], full[inner], atol=1e-6 * np.abs(full).max()), policy
    assert model.predict("mass+basis_ff", signals["long"]).shape == (1, int(3.7 / 120e-6))
    with pytest.raises(ModelError, match="trained length 20833"):
        model.predict("mass+tail_ilc", signals["long"])


def test_novelty_is_higher_outside_the_class(small_model, small_datasets):
    from tail_ilc_common.trajectory import MotionProfile
    from trajectory_server.generate import generate_trajectory

    model = load_model(small_model)
    train, test = (load_expert_dataset(p) for p in small_datasets)
    inside = model.novelty_score(signals_of(test, slice(None)))
    assert np.mean(model.novelty_score(signals_of(train, slice(None))) <= 1.0) > 0.9

    def novelty(profile, start, duration=2.5):
        t = generate_trajectory(MotionProfile(*profile), start_time=start, duration=duration)
        return model.novelty_score({k: getattr(t, k) for k in
                                    ("position", "velocity", "acceleration", "jerk",
                                     "snap")})[0]

    late = novelty((0.2, 0.3, 7.5, 250.0, 2e4), 1.0)      # a class move, started late
    small = novelty((0.02, 0.05, 1.0, 40.0, 2e3), 0.5)    # far below the grid
    harsh = novelty((0.2, 0.3, 30.0, 2000.0, 2e5), 0.1)   # much harder acceleration
    far = novelty((0.8, 0.3, 7.5, 250.0, 2e4), 0.1, 0.0)  # 0.8 m, a longer trial
    assert late > 1.0 and late > 5 * np.median(inside)
    assert small > 1.0 and small > np.median(inside)
    assert harsh > 1.0 and far > 1.0
    # the shortest trial of a move is as novel as the move in a class-length one
    assert novelty((0.2, 0.3, 7.5, 250.0, 2e4), 0.1, 0.0) == pytest.approx(
        novelty((0.2, 0.3, 7.5, 250.0, 2e4), 0.1, 2.5))
    assert CLASS.members("test")


def test_corrupt_and_foreign_models_are_refused(small_model, tmp_path):
    import shutil
    bad = tmp_path / "bad"
    shutil.copytree(small_model / "x", bad)
    data = bytearray((bad / "tensors.pt").read_bytes())
    data[len(data) // 2] ^= 0xFF
    (bad / "tensors.pt").write_bytes(bytes(data))
    with pytest.raises(ModelError, match="checksum"):
        load_model(bad)
    doc = json.loads((small_model / "x" / "model.json").read_text())
    doc["format"] = "something_else"
    shutil.copytree(small_model / "x", tmp_path / "foreign")
    (tmp_path / "foreign" / "model.json").write_text(json.dumps(doc))
    with pytest.raises(ModelError, match="format"):
        load_model(tmp_path / "foreign")
    with pytest.raises(ModelError, match="model.json"):
        load_model(tmp_path / "missing")
    # a missing path, a file, a FIFO and a foreign directory get one answer: the server
    # says it to whoever sets model:=, who must not learn what exists on the host
    (tmp_path / "file").write_text("x")
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "locked").mkdir(mode=0)
    probes = ["missing", "file", "fifo", "mine", "locked", "file/below"]
    (tmp_path / "mine").mkdir()
    answers = set()
    for name in probes:
        with pytest.raises(ModelError) as caught:
            load_models(tmp_path / name)
        answers.add(str(caught.value).replace(str(tmp_path / name), "<path>"))
    assert answers == {"<path>: not a model directory (no readable models.json or "
                       "model.json)"}
    # train --output never replaces what is not a model
    from tail_ilc_ff.model_set import save_models
    (tmp_path / "mine" / "thesis.tex").write_text("years of work")
    with pytest.raises(ModelError, match="not a model directory"):
        save_models(tmp_path / "mine", load_models(small_model).models)
    assert (tmp_path / "mine" / "thesis.tex").read_text() == "years of work"
    model = load_model(small_model)
    with pytest.raises(ModelError, match="policy: unknown"):
        model.predict("magic", {})


def test_training_is_deterministic_for_a_seed(small_datasets):
    """The same seed gives the same nets (whatever torch's global RNG did before), another
    seed other nets."""
    import torch

    from tail_ilc_ff.mlp import TrainConfig
    from tail_ilc_ff.tail_ilc import TailIlc

    data = load_expert_dataset(small_datasets[0])
    R, F = data.stack("position"), data.stack("learned")
    dpca_r, dpca_f = DPCA(R.T), DPCA(F.T)

    def fit(seed):
        torch.rand(int(torch.randint(1, 100, ()).item()))  # move the global RNG on
        student = TailIlc(dpca_r, 4, dpca_f, 4, (32, 32))
        student.fit(R, F, TrainConfig(epochs=20, batch_size=4, learning_rate=1e-3, seed=seed))
        return student.predict_signals(R)

    a, b, c = fit(0), fit(0), fit(1)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
