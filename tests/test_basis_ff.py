"""basis_ff learns what the data holds: wavevectors in any direction and of any period
(no lattice, no pitch given), a smooth field with no period, nothing where there is
nothing; and on a plant it was not written for (another magnet pitch whose terms run off
x, y and the diagonals, a rotated array, another coil grid) it finds the plant's
strongest wavevectors and tracks far below mass feedforward."""
import numpy as np
import pytest
from small_class import PARAMS, PLANAR, build_planar

from expert_dataset.loader import load_expert_dataset
from tail_ilc_ff.students.basis_ff import BasisFF, BasisSettings
from tail_ilc_ff.students.planar_features import FeatureSettings, channel
from tail_ilc_ff.students.wave_search import Samples, peaks, periodogram, refine
from tail_ilc_ff.training.train_cli import default_config_path, model_config
from tail_ilc_ff.training.training import tracking_errors, train_students
from tail_ilc_ff.training.training_config import TrainingConfig

OTHER = PARAMS.replace(
    magnet_pitch=0.0183, mass_error=-0.045, damping=(5.0, 3.5, 2.0, 0.02, 0.02, 0.02),
    array_rotation=-0.002, array_offset=(0.0004, 0.0001), coil_pitch=0.0271,
    coil_gain_tolerance=0.0, coil_position_tolerance=0.0,
    wrench_error_terms=(0, 0, 2, 1, 0.005, 0.3,    # Fx -> Fx, (2 x + y)
                        0, 0, 1, -3, 0.0015, 1.1,  # Fx -> Fx, (x - 3 y)
                        1, 1, 1, 2, 0.004, -0.8,   # Fy -> Fy, (x + 2 y)
                        0, 1, 1, 1, 0.002, 0.5,    # Fy -> Fx, x + y
                        1, 2, 3, 1, 0.003, 2.0,    # levitation -> Fy
                        0, 2, 2, -1, 0.001, -1.3))  # levitation -> Fx


def _true_wave(params, n_x, n_y):
    k = 2 * np.pi / params.magnet_pitch
    c, s = np.cos(params.array_rotation), np.sin(params.array_rotation)
    return k * np.array([n_x * c - n_y * s, n_x * s + n_y * c])


def _distance(waves, k) -> float:
    return min(min(np.hypot(*(w - k)), np.hypot(*(w + k))) for w in waves)


@pytest.fixture(scope="module")
def other_plant_datasets(tmp_path_factory):
    train, test = build_planar(tmp_path_factory.mktemp("other_plant"), OTHER, n_train=96)
    return load_expert_dataset(train), load_expert_dataset(test)


def test_basis_ff_on_another_plant(other_plant_datasets):
    train, test = other_plant_datasets
    cfg = TrainingConfig.from_yaml(default_config_path())
    models = {}
    for axis in ("x", "y"):
        models[axis], report = train_students(train, cfg, model_config(train, axis, OTHER, "t"),
                                              which=("basis_ff",))
    # the strongest term of each axis, (2 x + y) on x and (x + 2 y) on y, in the array's
    # turned frame: found to 0.1 % of |k| though no direction or pitch was given
    for axis, (n_x, n_y) in (("x", (2, 1)), ("y", (1, 2))):
        k = _true_wave(OTHER, n_x, n_y)
        assert _distance(models[axis].students["basis_ff"].waves, k) < 1e-3 * np.hypot(*k)
    peaks_m = tracking_errors(models, test, test.ids, ["mass", "mass+basis_ff"], OTHER, 0)
    basis_peak, mass = (np.median(peaks_m[k]) for k in ("mass+basis_ff", "mass"))
    assert basis_peak < mass / 20, (basis_peak, mass)


def _planar_refs(n_tasks: int):
    tasks = [PLANAR.task(m) for m in PLANAR.members("train")[:n_tasks]]
    return {a: {k: np.stack([next(t for t in task if t.axis == a).signals()[k]
                             for task in tasks]) for k in tasks[0][0].signals()}
            for a in ("x", "y")}


def test_the_held_out_choice_keeps_what_the_data_holds_and_nothing_else():
    """A correction c v + dM a + noise has no position dependence: basis_ff keeps no
    wavevector and fits c and dM; modulate it by cos(k . q) with k at 23 degrees and a
    period of 19 mm, and by a harmonic of it, and it finds both wavevectors to 0.05 %;
    add a smooth bump of the position over the stroke and it takes a spline for it."""
    rng = np.random.default_rng(3)
    features, settings = FeatureSettings(120e-6, 1, 300.0, 4), BasisSettings(rounds=2)
    refs = _planar_refs(60)
    base, x, y = BasisFF(features, settings).features.signals(refs)
    plain = 2.0 * base[..., channel(0, "velocity")] + 0.24 * base[..., channel(0, "acceleration")]
    noise = 1e-3 * rng.standard_normal(plain.shape)
    half = 40
    part = lambda d, rows: {a: {k: v[rows] for k, v in s.items()} for a, s in d.items()}  # noqa: E731
    angle, period = np.radians(23.0), 0.019
    k = 2 * np.pi / period * np.array([np.cos(angle), np.sin(angle)])
    acc = base[..., channel(0, "acceleration")]
    wave = acc * (8.0 * 0.004 * np.cos(k[0] * x + k[1] * y + 0.4)
                  + 8.0 * 0.0015 * np.cos(2 * (k[0] * x + k[1] * y) + 1.0))
    bump = 8.0 * 0.002 * acc * np.exp(-((x - 0.05) ** 2 + (y + 0.08) ** 2) / (2 * 0.08**2))
    for target, expect in ((plain, "nothing"), (plain + wave, "waves"),
                           (plain + wave + bump, "spline")):
        f = target + noise
        fitted = BasisFF(features, settings).fit(part(refs, slice(None, half)), f[:half],
                                       (part(refs, slice(half, None)), f[half:]))
        if expect == "nothing":
            assert len(fitted.waves) == 0 and fitted.design.grid is None, fitted.report
            assert fitted.coefficients[[channel(0, "velocity"), channel(0, "acceleration")]] \
                == pytest.approx([2.0, 0.24], rel=1e-3)
        else:
            for kk in (k, 2 * k):
                assert _distance(fitted.waves, kk) < 5e-4 * np.hypot(*kk), fitted.report
        if expect == "spline":
            assert fitted.design.grid is not None, fitted.report["spline"]
        assert np.sqrt(np.mean((fitted.predict(refs) - target) ** 2)) < 3e-3
    assert fitted.n_samples is None


def test_a_product_of_two_waves_and_a_wave_whose_amplitude_changes_over_the_stroke():
    """A static field of two waves, one of them with an amplitude that changes linearly
    over the stroke by +-2 % (a lattice's E(q) times a force that changes over it; to
    first order a slope is a shift of the wavevector, so it is fitted once the
    wavevectors are), and their product's term at k_1 + k_2, 20x weaker than either:
    basis_ff finds all three
    wavevectors (the weak one among the sums of those found first) and serves the field
    to a few % of the weak term."""
    rng = np.random.default_rng(11)
    features, settings = FeatureSettings(120e-6, 1, 300.0, 4), BasisSettings(rounds=2)
    refs = _planar_refs(60)
    base, x, y = BasisFF(features, settings).features.signals(refs)
    k1 = 2 * np.pi / 0.021 * np.array([np.cos(0.3), np.sin(0.3)])
    k2 = 2 * np.pi / 0.034 * np.array([np.cos(1.9), np.sin(1.9)])

    def field(px, py):
        a1 = 0.05 * (1 + 0.1 * px)                       # [N], +-2 % over the stroke
        return (a1 * np.cos(k1[0] * px + k1[1] * py + 0.2)
                + 0.03 * np.cos(k2[0] * px + k2[1] * py - 0.7)
                + 0.0015 * np.cos((k1[0] + k2[0]) * px + (k1[1] + k2[1]) * py + 1.3))

    target = (0.24 * base[..., channel(0, "acceleration")]
              + field(x, y) - field(x[:, :1], y[:, :1]))
    f = target + 1e-3 * rng.standard_normal(target.shape)
    part = lambda d, rows: {a: {k: v[rows] for k, v in s.items()} for a, s in d.items()}  # noqa: E731
    fitted = BasisFF(features, settings).fit(part(refs, slice(None, 40)), f[:40],
                                             (part(refs, slice(40, None)), f[40:]))
    assert fitted.design.sloped
    for kk in (k1, k2, k1 + k2):
        assert _distance(fitted.waves, kk) < 5e-4 * np.hypot(*kk), fitted.report["waves"]
    assert np.sqrt(np.mean((fitted.predict(refs) - target) ** 2)) < 0.05 * 0.0015


def test_the_periodogram_finds_a_wavevector_in_any_direction():
    """The 2-D periodogram of a residual modulated by cos(k . q) peaks within one bin of
    k; Gauss-Newton takes it to the wavevector to 1e-4."""
    rng = np.random.default_rng(1)
    n = 60_000
    x, y = rng.uniform(-0.2, 0.2, n), rng.uniform(-0.2, 0.2, n)
    mods = rng.standard_normal((n, 4))
    k = 2 * np.pi / 0.013 * np.array([np.cos(1.1), np.sin(1.1)])
    r = mods[:, 1] * np.cos(k[0] * x + k[1] * y + 0.3) + 0.05 * rng.standard_normal(n)
    samples = Samples(r, mods, x, y, np.zeros(n), np.zeros(n), np.arange(n) // 1000)
    kx, ky, power = periodogram(samples, 0.001)
    step = kx[1] - kx[0]
    found = peaks(kx, ky, power, 1, (10.0, 3000.0))[0]
    assert _distance([np.array(found)], k) < 2 * step
    refined = refine(samples, found, (0.0, 0.0), max_step=step)
    assert _distance([np.array(refined.k)], k) < 1e-4 * np.hypot(*k)
    assert refined.gain > 0.9


@pytest.mark.parametrize("sloped", [False, True])
def test_the_served_feedforward_is_its_columns_times_their_coefficients(sloped):
    """What predict serves (one fused pass, the waves' cos and sin rotated between exact
    anchors) equals the design's dense and sparse columns times the coefficients, to
    float32's rounding, on a planar task with waves of 3 mm to 0.2 m in any direction and
    the finest spline, with and without the static waves' slopes; a position that jumps
    (a phase step too large to rotate) too."""
    from tail_ilc_ff.students.design_gram import sparse_times
    from tail_ilc_ff.students.planar_features import FieldDesign
    from tail_ilc_ff.students.spline_field import SplineGrid
    rng = np.random.default_rng(5)
    features = BasisFF(FeatureSettings(120e-6, 1, 300.0, 4)).features
    base, x, y = features.signals(_planar_refs(2))
    x[1, 9000:] += 0.004                   # a jump of 4 mm: phase steps of up to 8 rad
    periods, angles = rng.uniform(0.003, 0.2, 24), rng.uniform(0, np.pi, 24)
    waves = 2 * np.pi / periods[:, None] * np.stack([np.cos(angles), np.sin(angles)], 1)
    grid = SplineGrid.covering((x.min(), x.max(), y.min(), y.max()), 0.025)
    design = FieldDesign(features.n_base, 2, waves, grid, (0.01, -0.02), 0.15, sloped)
    theta = rng.standard_normal(design.n_columns) * 0.01
    theta[:features.n_base] = 0.0      # (the base channels' part is exact in both)
    served = design.combine(base, x, y, theta)
    w0, n_dense = design.n_base + design.n_dynamic, design.n_dense
    for t in range(2):
        rows = (base[t], x[t], y[t], np.full(x.shape[1], x[t, 0]), np.full(x.shape[1], y[t, 0]))
        dense = design.dense(*rows)
        cols, vals = design.sparse(*rows)
        columns = dense @ theta[:n_dense] + sparse_times(cols, vals, theta[n_dense:])
        waves = np.sqrt(np.mean((dense[:, w0:] @ theta[w0:n_dense]) ** 2))
        assert waves > 0.01                # (the waves' fields are not nothing)
        assert np.max(np.abs(served[t] - columns)) < 5e-5 * waves
