"""tail_ilc_ff core: DPCA against numpy's SVD, the students on small planar datasets, the
default policy, references of other lengths, novelty, model files (atomic, refused when
corrupt, never replacing what is not a model)."""
import json
import os

import numpy as np
import pytest
from small_class import PARAMS

from expert_dataset.loader import load_expert_dataset
from tail_ilc_core.trajectory import MotionProfile
from tail_ilc_ff.errors import ModelError
from tail_ilc_ff.models.model_set import load_models
from tail_ilc_ff.students.dpca import DPCA
from tail_ilc_ff.training.training import eta
from trajectory_server.generate import generate_trajectory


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


def load_model(path, axis="x"):
    return load_models(path).for_axis(axis)


def task_refs(moves: dict, duration: float = 2.5) -> dict:
    """{axis: signals (1, n)} of moves {axis: (start [m], MotionProfile)}; x and y rest at 0
    where not named."""
    out = {}
    for axis in ("x", "y"):
        start, profile = moves.get(axis, (0.0, MotionProfile(0.0, 0, 0, 0, 0)))
        t = generate_trajectory(profile, axis=axis, start_position=start, start_time=0.1,
                                duration=duration)
        out[axis] = {k: v[None] for k, v in t.signals().items()}
    return out


def test_students_on_small_planar_datasets(small_model, small_datasets):
    model = load_model(small_model)
    test = load_expert_dataset(small_datasets[1])
    m = json.loads((small_model / "x" / "metrics.json").read_text())
    for key in ("T_train_s", "T_predict", "e_train_N", "e_test_N"):
        assert set(m[key]) >= {"tail_ilc", "tail_ilc_lin", "lti_ilc", "nn_ilc", "basis_ff",
                               "nn_planar", "seq_ilc"}
    refs, F = test.task_signals(), test.stack("learned", "x")
    errors = {s: eta(F, model.predict(s, refs)) for s in model.students}
    # the planar net, which sees both axes and the position, beats the single-axis one;
    # the sequence model (a few epochs here) learns something; basis_ff beats every other
    assert errors["basis_ff"] < min(v for k, v in errors.items() if k != "basis_ff") / 1.5
    assert errors["nn_planar"] < errors["nn_ilc"]
    assert errors["seq_ilc"] < eta(F, np.zeros_like(F))
    e = m["e_test"]["basis_ff"]  # eta (eq. 16), per-sample rms and mean square of one error
    assert e["rms_N"] == pytest.approx(np.sqrt(e["mean_square_N2"]))
    assert e["eta_N"] == pytest.approx(e["rms_N"] * np.sqrt(20833), rel=0.2)
    assert (small_model / "x" / "training_curves.png").stat().st_size > 10_000
    assert (small_model / "x" / "reconstruction.png").exists()


def test_basis_ff_learns_the_wrench_error_and_is_the_default(small_model, small_datasets):
    """basis_ff reads nothing of the plant: it finds the wavevectors of E(x, y) in the
    expert's signals, those of the magnet array turned with it by its misalignment;
    chosen on the held-out training tasks no student saw, it is the default, and on the
    test tasks well below mass feedforward (48 training tasks cannot pin the coils'
    tolerances down: the study's 309 do); what it learned of E_xx is the plant's to a
    fraction of it."""
    from tail_ilc_bringup.figures import wrench_error_maps

    models = load_models(small_model)
    model = models.for_axis("x")
    m = model.metrics
    basis = model.students["basis_ff"]
    k = 2 * np.pi / PARAMS.magnet_pitch
    c, s = np.cos(PARAMS.array_rotation), np.sin(PARAMS.array_rotation)
    for n_x, n_y in ((1, 1), (1, -1)):   # the fundamentals, in the array's frame
        true = k * np.array([n_x * c - n_y * s, n_x * s + n_y * c])
        found = min(min(np.hypot(*(w - true)), np.hypot(*(w + true))) for w in basis.waves)
        assert found < 5e-3 * k, (n_x, n_y, basis.waves)
    assert model.default_policy == "mass+basis_ff" == m["default_policy"]["policy"]
    assert m["default_policy"]["chosen_on"] == "held_out"
    held = set(m["choice_ids"])
    assert held and not held & set(m["val_ids"])   # chosen on tasks no student chose on
    test = m["peak_tracking_test_median_m"]
    assert test["mass+basis_ff"] < test["mass"] / 5, test
    maps = wrench_error_maps(PARAMS, {"x": basis}, n=101)
    assert maps["E_xx"]["rms_residual"] < 0.5 * maps["E_xx"]["rms_true"], maps["E_xx"]
    assert {"magnet lattice", "coil grid", "coil tolerances"} <= set(
        maps["E_xx"]["rms_by_effect"])


def test_other_lengths(small_model):
    """Sample-wise and filter students serve any length, and a shorter or longer task
    gets what the same move gets inside a class-length one; TAIL-ILC serves a shorter
    one held at rest and refuses a longer one naming its trained length."""
    model = load_model(small_model)
    moves = {"x": (-0.1, MotionProfile(0.21, 0.33, 8.0, 300.0, 3e4)),
             "y": (0.05, MotionProfile(0.0, 0, 0, 0, 0))}
    refs = {name: task_refs(moves, d) for name, d in (("class", 2.5), ("short", 1.2),
                                                      ("long", 3.7))}
    n_short = refs["short"]["x"]["position"].shape[1]
    for policy in ("mass", "mass+basis_ff", "mass+lti_ilc", "mass+nn_ilc", "mass+nn_planar",
                   "mass+seq_ilc", "mass+tail_ilc"):
        full = model.predict(policy, refs["class"])[0]
        short = model.predict(policy, refs["short"])[0]
        assert short.shape == (n_short,)
        # the same move: the same force while moving (away from the ends' filter edges)
        inner = slice(200, n_short - 2000)
        tol = 1e-3 if policy == "mass+seq_ilc" else 1e-6  # float32 convolutions, resampled
        assert np.allclose(short[inner], full[inner], atol=tol * np.abs(full).max()), policy
    assert model.predict("mass+basis_ff", refs["long"]).shape == (1, int(3.7 / 120e-6))
    with pytest.raises(ModelError, match="trained length 20833"):
        model.predict("mass+tail_ilc", refs["long"])


def test_novelty_sees_speed_and_place_and_spares_the_class(small_model, small_datasets):
    """In-class test tasks are in distribution (no more than 1 in 20 flagged); a move
    faster or harsher than anything trained is flagged, for any length alike."""
    model = load_model(small_model)
    test = load_expert_dataset(small_datasets[1])
    inside = model.novelty_score(test.task_signals())
    assert np.mean(inside > 1.0) <= 1 / 20 + 1e-9, inside
    fast = task_refs({"y": (-0.2, MotionProfile(0.4, 1.6, 30.0, 3000.0, 3e5))})
    harsh = task_refs({"x": (0.0, MotionProfile(0.2, 0.5, 40.0, 4000.0, 5e5))})
    assert model.novelty_score(fast)[0] > 1.0 and model.novelty_score(harsh)[0] > 1.0
    assert model.novelty_score(task_refs({"y": (-0.2, MotionProfile(0.4, 1.6, 30.0, 3000.0,
                                                                     3e5))}, 4.0))[0] == \
        pytest.approx(model.novelty_score(fast)[0], rel=0.2)


def test_paper_class_model_flags_reversed_and_planar_moves(tmp_path):
    """Trained on the paper's class (moves from 0 in +x, and in +y, one axis at a time),
    a reversed move and a diagonal one are unlike anything trained: flagged."""
    from small_class import build_paper

    from tail_ilc_ff.training.train_cli import main as train_main

    x, y = build_paper(tmp_path, "x"), build_paper(tmp_path, "y")
    out = tmp_path / "paper"
    assert train_main(["--dataset", str(x[0]), "--dataset", str(y[0]), "--test-dataset",
                       str(x[1]), "--test-dataset", str(y[1]), "--output", str(out),
                       "--students", "basis_ff,lti_ilc", "--no-progress"]) == 0
    model = load_model(out)
    assert load_models(out).axes == ["x", "y"]
    test = load_expert_dataset(x[1])
    assert np.mean(model.novelty_score(test.task_signals()) > 1.0) <= 1 / 6 + 1e-9
    p = MotionProfile(0.2, 0.3, 7.5, 300.0, 3e4)
    reversed_ = task_refs({"x": (0.2, MotionProfile(-0.2, *p.as_tuple()[1:]))})
    diagonal = task_refs({"x": (0.0, p), "y": (0.0, p)})
    assert model.novelty_score(task_refs({"x": (0.0, p)}))[0] <= 1.0
    assert model.novelty_score(reversed_)[0] > 1.0
    assert model.novelty_score(diagonal)[0] > 1.0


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
    from tail_ilc_ff.models.model_set import save_models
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

    from tail_ilc_ff.students.mlp import TrainConfig
    from tail_ilc_ff.students.tail_ilc import TailIlc, TailSettings

    data = load_expert_dataset(small_datasets[0])
    R, F = data.stack("position", "x"), data.stack("learned", "x")
    dpca_r, dpca_f = DPCA(R.T), DPCA(F.T)

    def fit(seed):
        torch.rand(int(torch.randint(1, 100, ()).item()))  # move the global RNG on
        student = TailIlc(dpca_r, 4, dpca_f, 4, TailSettings(hidden=(32, 32)))
        student.fit(R, F, TrainConfig(epochs=20, batch_size=4, learning_rate=1e-3, seed=seed))
        return student.predict_signals(R)

    a, b, c = fit(0), fit(0), fit(1)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_early_stopping_keeps_the_best_held_out_epoch():
    """Targets that are noise, unrelated to the inputs: the net overfits, its held-out
    loss rises, training stops ``patience`` epochs after the best one and the net keeps
    that epoch's weights (its held-out loss is the lowest logged); patience 0 trains
    every epoch and keeps the last."""
    import torch

    from tail_ilc_ff.students.mlp import TrainConfig, mlp, train

    rng = np.random.default_rng(3)
    X, Y = rng.standard_normal((64, 4)), rng.standard_normal((64, 2))
    Xv, Yv = rng.standard_normal((64, 4)), rng.standard_normal((64, 2))

    def held_out_loss(net):
        with torch.no_grad():
            out = net(torch.as_tensor(Xv, dtype=torch.float32))
            return float(torch.mean((out - torch.as_tensor(Yv, dtype=torch.float32)) ** 2))

    net = mlp(4, (64, 64), 2)
    log = train(net, X, Y, TrainConfig(400, 16, 1e-2, 0, patience=20), Xv, Yv, eval_every=5)
    assert log.stopped_early and len(log.train_loss) < 400
    assert len(log.train_loss) - 1 - log.best_epoch >= 20
    assert held_out_loss(net) == pytest.approx(np.nanmin(log.val_loss), rel=1e-6)
    assert log.val_loss[log.best_epoch] == np.nanmin(log.val_loss)

    full = mlp(4, (64, 64), 2)
    log = train(full, X, Y, TrainConfig(60, 16, 1e-2, 0), Xv, Yv, eval_every=5)
    assert not log.stopped_early and log.best_epoch is None and len(log.train_loss) == 60
    assert held_out_loss(full) == pytest.approx(log.val_loss[-1], rel=1e-6)


def test_planar_features_are_kept_for_the_other_axis_while_their_references_live():
    """The models of x and y of one request filter its references once; once the
    request's references are gone, so are their features (a server at rest keeps none)."""
    import gc
    import weakref

    from tail_ilc_core.trajectory import DERIVATIVES, PLANAR_AXES
    from tail_ilc_ff.students.planar_features import FeatureSettings, PlanarFeatures
    rng = np.random.default_rng(5)
    x_model, y_model = (PlanarFeatures(FeatureSettings(1.2e-4, 1, 300.0, 4, 256))
                        for _ in range(2))
    refs = {a: {k: rng.standard_normal((1, 3000)) for k in DERIVATIVES} for a in PLANAR_AXES}
    first = x_model.signals(refs)
    assert y_model.signals(refs)[0] is first[0]           # computed once for the request
    other = {a: {k: v.copy() for k, v in s.items()} for a, s in refs.items()}
    assert x_model.signals(other)[0] is not first[0]      # equal values, another request
    assert np.allclose(x_model.signals(other)[0], first[0])
    kept = weakref.ref(PlanarFeatures._last[1][0])
    del first, other
    gc.collect()
    assert kept() is None and PlanarFeatures._last[1] is None


def test_seq_ilc_network_channels_last_is_its_1d_convolutions():
    """seq_ilc's net runs its Conv1d layers as channels-last 2-D convolutions (oneDNN's
    fast path): the same function and gradients as the layers applied as they are."""
    import torch

    from tail_ilc_ff.students.planar_nets import tcn

    torch.manual_seed(0)
    net = tcn(n_in=7, channels=6, kernel=5, levels=3)
    x = torch.randn(3, 7, 200, requires_grad=True)
    fast, ref = net(x), net.reference(x)
    assert fast.shape == (3, 1, 200)
    torch.testing.assert_close(fast, ref, rtol=1e-5, atol=1e-6)
    (g_fast,) = torch.autograd.grad(fast.square().sum(), x)
    (g_ref,) = torch.autograd.grad(ref.square().sum(), x)
    torch.testing.assert_close(g_fast, g_ref, rtol=1e-4, atol=1e-6)


def test_novelty_flags_a_scan_where_no_training_task_went(small_datasets):
    """The coverage view: training tasks that scanned only in x < 0 leave a scan in
    x > 0.1 outside every covered cell (novelty > 1), and their own scans inside."""
    from tail_ilc_ff.models.novelty import NoveltyModel

    train = load_expert_dataset(small_datasets[0])
    refs = train.task_signals()
    left = [i for i in range(len(train.records))
            if np.max(refs["x"]["position"][i]) < 0.0]
    assert len(left) >= 3
    model = NoveltyModel.fit({a: {k: v[left] for k, v in s.items()} for a, s in refs.items()})
    own = model.views({a: {k: v[left] for k, v in s.items()} for a, s in refs.items()})
    assert np.all(own["coverage"] == 0.0)
    far = task_refs({"x": (0.12, MotionProfile(0.1, 0.3, 8.0, 300.0, 3e4)),
                     "y": (0.2, MotionProfile(0.0, 0, 0, 0, 0))})
    assert model.views(far)["coverage"][0] > 1.0
    assert model.score(far)[0] > 1.0


def test_a_default_far_from_the_expert_is_said_in_one_line(small_model):
    """quality(): more than warn_factor x the expert's converged error on the choice
    tasks is a warning (train prints it, the report opens with it, the server adds it to
    its answers and to /diagnostics); within it, none."""
    from tail_ilc_ff.training.training import quality

    bad = quality("mass+basis_ff", 40e-9, 1.3e-9, "held_out", 3.0)
    assert bad["warning"].startswith("WARNING: the default mass+basis_ff tracks 30.8x")
    assert "held-out training tasks" in bad["warning"] and "more than 3x" in bad["warning"]
    assert quality("mass+basis_ff", 3.0e-9, 1.3e-9, "held_out", 3.0)["warning"] == ""
    assert quality("mass", 1e-9, 0.0, "train", 3.0)["to_expert"] is None
    models = load_models(small_model)
    recorded = models.for_axis("x").metrics["quality"]
    assert recorded["policy"] == models.for_axis("x").default_policy
    assert models.quality_warning == recorded["warning"]
    models.for_axis("y").metrics["quality"] = bad
    assert models.quality_warning == (recorded["warning"] or bad["warning"])


def test_the_exposure_is_the_slit_over_the_scan_speed_per_window():
    """MA and MSD of the true error: each scanning window with its own exposure, the
    slit's width over that window's scan speed; an exposure never straddles two."""
    from tail_ilc_core.metrics import exposure_metrics, exposure_samples

    ts, n = 1e-3, 2000
    speed = np.zeros(n)
    speed[100:600], speed[1000:1800] = 0.5, 0.1
    windows = np.array([[0.1, 0.6], [1.0, 1.8]])
    counts = exposure_samples(windows, speed, ts, 0.008)
    assert list(counts) == [16, 80]                    # 8 mm at 0.5 m/s, at 0.1 m/s
    masks = [np.zeros(n, bool), np.zeros(n, bool)]
    masks[0][100:600], masks[1][1000:1800] = True, True
    e = np.zeros(n)
    e[300:316] = 1e-9                                   # one exposure of the fast scan
    both = masks[0] | masks[1]
    m = exposure_metrics(e, both, counts, masks)
    assert m.moving_average_peak == pytest.approx(1e-9)   # an exposure on the pulse
    assert m.moving_std_peak == pytest.approx(0.5e-9)     # one half on it
    slow = exposure_metrics(e, both, np.array([80, 80]), masks)
    assert slow.moving_average_peak == pytest.approx(16e-9 / 80)
    step = np.where(np.arange(n) < 1400, 1e-9, -1e-9)  # a step inside the slow scan
    assert exposure_metrics(step, both, counts, masks).moving_std_peak == pytest.approx(1e-9)
