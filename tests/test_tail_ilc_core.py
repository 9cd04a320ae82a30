"""tail_ilc_ff core: DPCA against numpy's SVD, the students on a small class, novelty,
model files (atomic, refused when corrupt)."""
import json

import numpy as np
import pytest
from small_class import CLASS
from tail_ilc_ff.dpca import DPCA
from tail_ilc_ff.model import ModelError, load_model
from tail_ilc_ff.training import eta, signals_of

from tail_ilc_common.dataset import load_expert_dataset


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


def test_students_on_a_small_class(small_model, small_datasets):
    model = load_model(small_model)
    train, test = (load_expert_dataset(p) for p in small_datasets)
    m = json.loads((small_model / "metrics.json").read_text())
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
        assert set(m[key]) >= {"tail_ilc", "tail_ilc_lin", "lti_ilc", "nn_ilc"}
    assert (small_model / "training_curves.png").stat().st_size > 10_000
    assert (small_model / "reconstruction.png").exists()


def test_novelty_is_higher_outside_the_class(small_model, small_datasets):
    from tail_ilc_common.trajectory import MotionProfile
    from trajectory_server.generate import generate_trajectory

    model = load_model(small_model)
    train, test = (load_expert_dataset(p) for p in small_datasets)
    inside = model.novelty_score(signals_of(test, slice(None)))
    assert np.mean(model.novelty_score(signals_of(train, slice(None))) <= 1.0) > 0.9

    def novelty(profile, start):
        t = generate_trajectory(MotionProfile(*profile), start_time=start)
        return model.novelty_score({"position": t.position, "velocity": t.velocity})[0]

    late = novelty((0.2, 0.3, 7.5, 250.0, 2e4), 1.0)      # a class move, started late
    small = novelty((0.02, 0.05, 1.0, 40.0, 2e3), 0.5)    # far below the grid
    assert late > 1.0 and late > 5 * np.median(inside)
    assert small > 1.0 and small > np.median(inside)
    assert CLASS.members("test")


def test_corrupt_and_foreign_models_are_refused(small_model, tmp_path):
    import shutil
    bad = tmp_path / "bad"
    shutil.copytree(small_model, bad)
    data = bytearray((bad / "tensors.pt").read_bytes())
    data[len(data) // 2] ^= 0xFF
    (bad / "tensors.pt").write_bytes(bytes(data))
    with pytest.raises(ModelError, match="checksum"):
        load_model(bad)
    doc = json.loads((small_model / "model.json").read_text())
    doc["format"] = "something_else"
    shutil.copytree(small_model, tmp_path / "foreign")
    (tmp_path / "foreign" / "model.json").write_text(json.dumps(doc))
    with pytest.raises(ModelError, match="format"):
        load_model(tmp_path / "foreign")
    with pytest.raises(ModelError, match="model.json"):
        load_model(tmp_path / "missing")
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
        return student.predict(R)

    a, b, c = fit(0), fit(0), fit(1)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
