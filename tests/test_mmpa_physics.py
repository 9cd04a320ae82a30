"""mmpa_model: the physics of the plant and loop, the trial simulator (no ROS)."""
import re

import numpy as np
import pytest
from conftest import ROOT

from mmpa_model import frequency_response
from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.controller import design_controller
from mmpa_model.effects import EFFECTS, only, without
from mmpa_model.feedforward import mass_feedforward
from mmpa_model.frequency_response import nominal_frf, plant_margins, true_frf, true_margins
from mmpa_model.parameters import load_parameters
from mmpa_model.plant import actuation_coupling, true_plant
from mmpa_model.stability import UnstableLoopError
from mmpa_model.true_wrench import TrueWrench
from mmpa_model.wrench_error import TermLattice
from mmpa_sim.error_budget import peak_cv_error
from tail_ilc_core.metrics import error_metrics
from trajectory_server.trajectory_class import TrajectoryClass

PARAMS = load_parameters(ROOT / "src/mmpa_model/config/mmpa.yaml")


@pytest.fixture(scope="module")
def traj():
    tc = TrajectoryClass.from_yaml(ROOT / "src/trajectory_server/config/trajectory_class.yaml")
    return tc.trajectory("train-0100")


def x_trial(params, traj, feedforward=True, seed=0):
    sim = ClosedLoopSimulator(params)
    r = np.zeros((6, traj.n_samples))
    r[0] = traj.position
    f = np.zeros_like(r)
    if feedforward:
        f[0] = mass_feedforward(params, 0, traj.acceleration, traj.jerk, traj.snap)
    signals = sim.run(r, f, seed)
    return signals, error_metrics(signals.error[0], traj.constant_velocity_mask())


def test_rigid_body_is_a_double_integrator_at_low_frequency():
    freqs = np.linspace(5.0, 30.0, 26)
    frf = true_frf(PARAMS, freqs)
    m_true = PARAMS.true_inertia()
    w = 2 * np.pi * freqs
    for dof in (0, 1, 5):  # in-plane DOFs: no levitation stiffness
        ratio = frf["P"][:, dof, dof] * (-(w**2) * m_true[dof])
        assert np.allclose(np.abs(ratio), 1.0, atol=0.01), (dof, np.abs(ratio))
    nominal = nominal_frf(PARAMS, freqs).P[0] * (-(w**2) * PARAMS.nominal_inertia()[0])
    assert np.allclose(np.abs(nominal), 1.0, atol=2e-3)
    # The levitated z is unstable open loop: a real pole in the right half plane.
    poles = np.linalg.eigvals(true_plant(PARAMS).A)
    assert np.max(poles.real) > 2 * np.pi * 3
    assert actuation_coupling(PARAMS)[4, 0] == PARAMS.force_to_torque_lever


@pytest.mark.parametrize("dof,modes", [(0, (0, 1)), (2, (0,)), (5, (1,))])
def test_modes_appear_at_their_frequencies_in_the_true_frf(dof, modes):
    for j in modes:
        f_mode = PARAMS.mode_frequencies[j]
        freqs = np.linspace(0.8 * f_mode, 1.2 * f_mode, 4001)
        # |P| times w^2: flat for the rigid body, a resonance peak at the mode.
        shaped = np.abs(true_frf(PARAMS, freqs)["P"][:, dof, dof]) * freqs**2
        f_peak = freqs[np.argmax(shaped)]
        assert abs(f_peak - f_mode) < 0.01 * f_mode, (f_mode, f_peak)
        assert shaped.max() > 1.5 * np.median(shaped)  # a resonance, not a ripple


def test_closed_loop_stable_with_margins_and_bad_designs_refused(tmp_path, monkeypatch):
    monkeypatch.setenv("TAIL_ILC_CACHE", str(tmp_path))
    margins = plant_margins(PARAMS)  # computed, and kept in the disk cache
    for m in margins["nominal"][:2]:
        assert m.crossover_hz == pytest.approx(100.0, rel=0.01)
        assert m.phase_margin_deg > 35 and m.modulus_margin > 0.5
    for m in margins["true"]:
        assert m.phase_margin_deg > 30 and m.modulus_margin > 0.5

    def computed(params):
        raise AssertionError("computed again")
    monkeypatch.setattr(frequency_response, "nominal_margins", computed)
    assert plant_margins(PARAMS) == margins  # read back, equal to the last digit
    (cached,) = tmp_path.glob("loop_margins-*.json")
    cached.write_text('{"nominal": [], "true": []}')  # not six loops' margins: computed
    with pytest.raises(AssertionError, match="computed again"):
        plant_margins(PARAMS)
    with pytest.raises(UnstableLoopError, match="unstable"):
        ClosedLoopSimulator(PARAMS.replace(crossover=(600.0,) * 6))
    with pytest.raises(UnstableLoopError):  # z closed below its levitation pole
        ClosedLoopSimulator(PARAMS.replace(crossover=(100.0, 100.0, 3.0, 80.0, 80.0, 80.0)))
    with pytest.raises(ValueError, match="mass"):
        PARAMS.replace(mass=-1.0)
    with pytest.raises(ValueError, match="mode_input"):
        PARAMS.replace(mode_input=(0.1,) * 5)


def test_noise_rms_as_set_and_seeded():
    sim = ClosedLoopSimulator(PARAMS)
    noise = sim.noise(200_000, 7)
    assert np.std(noise, axis=1) == pytest.approx(np.array(PARAMS.noise_rms), rel=0.01)
    a = sim.run(np.zeros((6, 20833)), None, 3)
    b = sim.run(np.zeros((6, 20833)), None, 3)
    c = sim.run(np.zeros((6, 20833)), None, 4)
    assert np.array_equal(a.error, b.error) and not np.array_equal(a.error, c.error)
    # Above the bandwidth S ~ 1, so the measured error of a still stage is the noise.
    assert np.std(a.error[0]) == pytest.approx(PARAMS.noise_rms[0], rel=0.1)


def test_mass_feedforward_gains_10x_and_leaves_what_ilc_must_learn(traj):
    none = peak_cv_error(PARAMS, traj, feedforward=False)
    mass = peak_cv_error(PARAMS, traj, feedforward=True)
    assert none > 10 * mass
    # Without the gap between the true plant and the nominal one (modes, commutation,
    # mass error, damping, coupling), mass feedforward leaves only the noise.
    ideal = peak_cv_error(without(PARAMS, EFFECTS), traj, feedforward=True)
    assert mass > 50 * ideal
    assert ideal < 5 * PARAMS.noise_rms[0]
    # Each part of the gap matters on its own: alone on the nominal plant, each leaves
    # more than the noise floor in x (the lever: in ry).
    for name in EFFECTS:
        if name != "force-to-torque lever":
            alone = peak_cv_error(only(PARAMS, name), traj, feedforward=True)
            assert alone > 1.05 * ideal, name
    coupled, _ = x_trial(PARAMS, traj)
    decoupled, _ = x_trial(without(PARAMS, ["force-to-torque lever"]), traj)
    ry = 4
    assert np.max(np.abs(coupled.error[ry])) > 10 * np.max(np.abs(decoupled.error[ry]))


def test_every_effect_acts_in_the_loop_at_the_true_state(traj):
    """The kernel against a plain-Python loop of the documented equations: w = u_{k-d} +
    M(q_k) (u_{k-d} + m g e_z) + F_cable(q_k, v_k), x_{k+1} = A x_k + B(q_k) w_k, with
    M = E + G I + Lambda (true_wrench.py) and the modes' input (plant.py) at the state's
    true position and velocity, from the rest state at an offset start; each effect
    changes the trial."""
    from mmpa_model.plant import input_matrix_at
    from mmpa_model.true_wrench import TrueWrench

    params = PARAMS.replace(commutation_eps=0.01)
    sim = ClosedLoopSimulator(params)
    n = 3000
    r = np.zeros((6, n))
    r[0] = traj.position[800:800 + n] - traj.position[800] - 0.13
    r[1] = 0.07 + 0.5 * r[0]
    f = np.zeros_like(r)
    f[0] = 5.0 * np.sin(np.linspace(0, 20, n))
    f[1] = 3.0 * np.cos(np.linspace(0, 13, n))
    noise = sim.noise(n, 11)
    got = sim.run(r, f, 11)
    A, B, C = sim.plant.A, sim.plant.B, sim.plant.C
    ctrl = design_controller(params)
    wrench = TrueWrench(params)
    x, xc, u_prev = sim.rest_state(r[:, 0])
    lev = params.levitation_wrench()
    err = np.zeros((6, n))
    for k in range(n):
        e = r[:, k] - (C @ x + noise[:, k])
        u = np.array([ctrl.C[i] @ xc[i] + ctrl.D[i] * e[i] for i in range(6)]) + f[:, k]
        xc = np.array([ctrl.A[i] @ xc[i] + ctrl.B[i] * e[i] for i in range(6)])
        M = wrench.matrix(x[0], x[1])
        w = u_prev + M @ (u_prev + lev) + wrench.cable(x[0], x[1], x[6], x[7])
        x = A @ x + input_matrix_at(B, params, x[0], x[1]) @ w
        u_prev = u
        err[:, k] = e
    assert np.allclose(got.error, err, rtol=0, atol=1e-14)
    assert np.allclose(got.true_error, got.error + noise)
    for name in EFFECTS:
        changed = ClosedLoopSimulator(without(params, [name])).run(r, f, 11)
        assert np.max(np.abs(changed.error - got.error)) > 1e-12, name


def test_a_trial_starts_at_rest_anywhere_in_the_stroke():
    """Held at an offset start (the levitation force leaking into x and y through E
    there, carried by the integrators), a noise-free trial stays at rest to 1e-12 m; a
    trial that moves from there is as good as one from 0."""
    quiet = ClosedLoopSimulator(PARAMS.replace(noise_rms=(0.0,) * 6))
    for start in ((0.17, -0.12), (-0.24, 0.24), (0.0, 0.0)):
        r = np.zeros((6, 4000))
        r[0], r[1] = start
        assert np.max(np.abs(quiet.run(r).error)) < 1e-12, start


def test_wrench_error_terms_are_validated_by_name():
    terms = PARAMS.wrench_error_terms
    assert len(PARAMS.magnet_terms()) == len(terms) // 6
    with pytest.raises(ValueError, match="6 per term"):
        PARAMS.replace(wrench_error_terms=terms[:-1])
    for bad, field in (((0, 7, 1, 0, 0.001, 0.0), "in_dof"), ((0, 0, 1.5, 0, 0.001, 0), "n_x"),
                       ((0, 0, 1, 0, float("nan"), 0), "amplitude")):
        with pytest.raises(ValueError, match=f"term 0 .*{field}"):
            PARAMS.replace(wrench_error_terms=bad)
    with pytest.raises(ValueError, match="sum to"):
        PARAMS.replace(wrench_error_terms=(0, 0, 1, 0, 0.25, 0))
    # commutation_eps is the shorthand of two terms
    a = PARAMS.replace(commutation_eps=0.004, wrench_error_terms=(0.0,) * 6)
    b = PARAMS.replace(commutation_eps=0.0,
                       wrench_error_terms=(0, 0, 1, 0, 0.004, 0, 1, 1, 0, 1, 0.004, 0))
    r = np.zeros((6, 3000))
    r[0] = np.linspace(0, 0.05, 3000)
    assert np.array_equal(ClosedLoopSimulator(a).run(r, None, 2).error,
                          ClosedLoopSimulator(b).run(r, None, 2).error)
    with pytest.raises(ValueError, match="stroke"):
        PARAMS.replace(stroke=(0.25, -0.25, -0.25, 0.25))
    assert PARAMS.outside_stroke(np.array([0.1, 0.3]), np.zeros(2)).startswith("x = 0.3 m")


def test_batches_match_single_trials_and_divergence_stops(traj):
    sim = ClosedLoopSimulator(PARAMS)
    r = np.zeros((3, 6, traj.n_samples))
    r[:, 0] = traj.position
    r[2, 0] *= 0.5
    batch = sim.run_batch(r, None, [1, 2, 3])
    for b in range(3):
        assert np.array_equal(batch[b].error, sim.run(r[b], None, b + 1).error)
    wild = np.zeros((6, traj.n_samples))
    wild[0, 5000:] = 1e5  # 100 kN step: the mover runs away
    out = sim.run(r[0], wild, 0)
    assert out.diverged_at is not None and 5000 <= out.diverged_at < traj.n_samples


def test_compute_threads_limit_the_kernel_pool_and_are_validated():
    """The sim node's compute_threads reach numba's pool (its OpenMP threads spin after a
    trial and doubled a trial's CPU time); torch is not imported for it."""
    import subprocess
    import sys

    code = ("import sys, numba; from mmpa_model.closed_loop import ClosedLoopSimulator; "
            "from tail_ilc_common.threads import limit_compute_threads; "
            "limit_compute_threads(1); print(numba.get_num_threads(), 'torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["1", "False"]
    from mmpa_model.sim_node_settings import SimNodeSettings
    from tail_ilc_core.declared import check_declared
    assert SimNodeSettings().compute_threads == 1
    with pytest.raises(ValueError, match="compute_threads"):
        check_declared(SimNodeSettings(compute_threads=-1))
    with pytest.raises(ValueError, match="compute_threads"):   # a node setting, not the plant's
        PARAMS.replace(compute_threads=1)


def test_controller_is_python_control_and_the_notch_buys_margin_at_the_mode():
    """The controller is the Tustin PID + lowpass of python-control, |L| = 1 at the
    crossover; the 720 Hz mode leaves little gain margin in x (|L| 0.86), a notch there
    (configured, off by default) lifts it above 15 dB for a few degrees of phase."""
    import control as ct

    from mmpa_model.controller import controller_tf, delay, evaluate, nominal_plant_discrete
    from mmpa_model.frequency_response import margin_grid, mode_gain, true_loops

    K = design_controller(PARAMS).loops[0]
    assert isinstance(K, ct.TransferFunction) and K.dt == PARAMS.sample_time
    loop = nominal_plant_discrete(PARAMS, 0) * delay(PARAMS) * K
    assert abs(complex(evaluate(loop, PARAMS.crossover[0], PARAMS.sample_time))) == \
        pytest.approx(1.0, rel=1e-9)
    freqs = margin_grid(PARAMS)
    plain = mode_gain(true_loops(PARAMS, freqs)[0], freqs, 720.0)
    notched = PARAMS.replace(notch=True)
    with_notch = mode_gain(true_loops(notched, freqs)[0], freqs, 720.0)
    assert 0.7 < plain < 1.0 and with_notch < plain / 5
    m0, m1 = true_margins(PARAMS)[0], true_margins(notched)[0]
    assert m0.phase_margin_deg - 6 < m1.phase_margin_deg < m0.phase_margin_deg
    assert len(controller_tf(notched, 0).den[0][0]) == len(K.den[0][0]) + 2
    # the notched controller closes the loop and simulates
    sim = ClosedLoopSimulator(notched)
    assert sim.controller.A.shape == (6, 5, 5)
    assert np.all(np.isfinite(sim.run(np.zeros((6, 2000)), None, 1).error))


def test_the_coil_array_shares_the_wrench_and_its_table_is_its_sum():
    """On a perfect grid the coils' shares add up to 1 wherever the mover is, for any
    pitch and footprint; the per-cell polynomials the kernel reads equal the sum over the
    coils; a coil's errors are its own, whatever the stroke; G has no period."""
    from mmpa_model.coil_array import CoilArray, CoilTable, table_field

    rng = np.random.default_rng(3)
    x, y = rng.uniform(-0.25, 0.25, 400), rng.uniform(-0.25, 0.25, 400)
    for pitch, footprint in ((0.03, (0.24, 0.24)), (0.037, (0.24, 0.21)), (0.011, (0.2, 0.3))):
        grid = CoilArray.of(pitch, footprint, PARAMS.stroke, 0.0, 0.0, 1)
        ones = CoilArray(grid.pitch, grid.footprint, grid.i0, grid.j0, np.ones_like(grid.gain),
                         grid.dx, grid.dy)
        assert np.allclose(ones.field(x, y)[0], 1.0, atol=1e-12), pitch
        coils = CoilArray.of(pitch, footprint, PARAMS.stroke, 0.004, 1e-4, 5)
        table = CoilTable.of(coils)
        exact = np.stack(coils.field(x, y), axis=1)
        fast = np.array([table_field(a, b, *table.arrays()) for a, b in zip(x, y, strict=True)])
        assert np.allclose(fast, exact, rtol=0, atol=1e-15), pitch
    small = CoilArray.of(0.03, (0.24, 0.24), (-0.1, 0.1, -0.1, 0.1), 0.004, 1e-4, 5)
    big = CoilArray.of(0.03, (0.24, 0.24), (-0.3, 0.2, -0.1, 0.4), 0.004, 1e-4, 5)
    di, dj = small.i0 - big.i0, small.j0 - big.j0
    n_i, n_j = small.gain.shape
    assert np.array_equal(small.gain, big.gain[di:di + n_i, dj:dj + n_j])
    coils = TrueWrench(PARAMS).coils
    line = np.linspace(-0.2, 0.2, 4001)
    g = coils.field(line, 0.05)[0]
    assert 0.2 * PARAMS.coil_gain_tolerance / 8 < np.std(g) < 5 * PARAMS.coil_gain_tolerance / 8
    shifted = coils.field(line + PARAMS.coil_pitch, 0.05)[0]
    assert np.std(shifted - g) > 0.2 * np.std(g)      # not periodic in the coil pitch


def test_the_stage_effects_are_validated_by_name():
    for name, bad, limit in (
            ("coil_pitch", 0.3, "below the plate"), ("coil_pitch", 0.001, ">= 0.002"),
            ("coil_gain_tolerance", -0.01, "in [0, 0.05]"),
            ("coil_position_tolerance", 0.01, "in [0, 0.001]"),
            ("cable_stiffness", (1.0,), "2 values"), ("cable_drag", (-1.0, 0.0), "2 values"),
            ("array_offset", (0.5, 0.0), "+-0.1"), ("array_rotation", 0.2, "0.1 rad"),
            ("mode_input_gradient", (1.0, 2.0), "2 values per mode"),
            ("coil_seed", -1, "0..2^32")):
        with pytest.raises(ValueError, match=f"parameter {name} = .*{re.escape(limit)}"):
            PARAMS.replace(**{name: bad})
    with pytest.raises(ValueError, match="coil_error_terms, term 0 .*n_y"):
        PARAMS.replace(coil_error_terms=(0, 0, 1, 0.5, 0.001, 0.0))
    with pytest.raises(ValueError, match="coil_error_terms: the amplitudes sum"):
        PARAMS.replace(coil_error_terms=(0, 0, 1, 0, 0.3, 0.0))
    with pytest.raises(ValueError, match="coil_pitch .*coils under the stroke"):
        PARAMS.replace(stroke=(-9.0, 9.0, -9.0, 9.0))


def test_the_misaligned_array_turns_its_lattice_and_its_force():
    """The magnet terms at q_a = R(-theta) (q - o); the force turned by theta."""
    from mmpa_model.wrench_error import wrench_error_matrix

    theta, offset = 0.02, (0.003, -0.001)
    params = PARAMS.replace(array_rotation=theta, array_offset=offset)
    wrench = TrueWrench(params.replace(coil_gain_tolerance=0.0, coil_position_tolerance=0.0))
    x, y = np.array([0.1, -0.2, 0.03]), np.array([0.05, 0.2, -0.17])
    xa = np.cos(theta) * (x - offset[0]) + np.sin(theta) * (y - offset[1])
    ya = -np.sin(theta) * (x - offset[0]) + np.cos(theta) * (y - offset[1])
    aligned = TermLattice(params.magnet_terms(), params.magnet_pitch)
    coil = TermLattice(params.coil_terms(), params.coil_pitch)
    expected = wrench_error_matrix([aligned], xa, ya) + wrench_error_matrix([coil], x, y)
    expected[0, 0] += np.cos(theta) - 1
    expected[1, 1] += np.cos(theta) - 1
    expected[0, 1] -= np.sin(theta)
    expected[1, 0] += np.sin(theta)
    assert np.allclose(wrench.matrix(x, y), expected, atol=1e-15)
