"""ilc_expert core against the simulator core (no ROS): convergence, the noise floor,
the certificate, a forced run past the first unmodelled mode, the two modes."""
import math
import threading

import numpy as np
import pytest
from conftest import ROOT

from ilc_expert.certificate import convergence_certificate, convergence_curves
from ilc_expert.frequency_ilc import FrequencyILC, ILCSettings
from ilc_expert.learning import CertificateError, Learner
from ilc_expert.offline import core_trial_runner
from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.parameters import load_parameters
from tail_ilc_core.metrics import error_metrics
from trajectory_server.trajectory_class import TrajectoryClass

PARAMS = load_parameters(ROOT / "src/mmpa_model/config/mmpa.yaml")
SIM = ClosedLoopSimulator(PARAMS)
PAST_THE_MODE = ILCSettings.defaults(q_cutoff_hz=1000.0)  # first mode at 720 Hz


@pytest.fixture(scope="module")
def traj():
    tc = TrajectoryClass.from_yaml(ROOT / "src/trajectory_server/config/trajectory_class.yaml")
    return tc.trajectory("train-0321")


def runner(traj, seeds=1000):
    return core_trial_runner(SIM, traj, seeds)


def noise_floor(traj, seeds=range(5)) -> float:
    window = traj.constant_velocity_mask()
    peaks = [error_metrics(SIM.run(np.zeros((6, traj.n_samples)), None, s).error[0],
                           window).peak_error_constant_velocity for s in seeds]
    return float(np.mean(peaks))


def test_ilc_converges_monotonically_10x_below_mass_ff_near_the_noise_floor(traj):
    result = Learner(PARAMS, {0: traj}).learn(runner(traj), max_trials=15, tolerance=1e-10)
    peaks = [h[0] for h in result.history]
    mass_only = peaks[0]  # trial 0 of correction mode is mass feedforward alone
    assert peaks[1] < peaks[0] and peaks[2] < peaks[1], peaks
    assert result.best_peak < mass_only / 10
    floor = noise_floor(traj)
    assert result.best_peak < 3 * floor, (result.best_peak, floor)
    assert result.converged and result.trials < 15
    assert result.best_trial == int(np.argmin(peaks))
    assert np.array_equal(result.applied[0], Learner(PARAMS, {0: traj}).base[0]
                          + result.learned[0])


def test_total_mode_learns_the_whole_feedforward(traj):
    learner = Learner(PARAMS, {0: traj}, mode="total")
    assert np.all(learner.base[0] == 0.0)
    result = learner.learn(runner(traj), max_trials=15, tolerance=1e-10)
    assert result.best_peak < 3 * noise_floor(traj)
    # The learned signal is essentially the mass feedforward plus the correction.
    mass = Learner(PARAMS, {0: traj}).base[0]
    assert np.corrcoef(result.learned[0], mass)[0, 1] > 0.99


def test_certificate_below_one_by_default_above_past_the_mode_and_refused(traj):
    good = convergence_certificate(PARAMS, 0, ILCSettings.defaults())
    assert good.converges and good.value < 0.2
    assert 600 < good.first_unity_hz < PARAMS.mode_frequencies[0]
    bad = convergence_certificate(PARAMS, 0, PAST_THE_MODE)
    assert bad.value > 1 and abs(bad.frequency_hz - PARAMS.mode_frequencies[0]) < 50
    curves = convergence_curves(PARAMS, 0, ILCSettings.defaults())
    assert np.all(curves["QJL"] <= good.value + 1e-12)
    with pytest.raises(CertificateError, match="max\\|Q\\(1-JL\\)\\| >= 1"):
        Learner(PARAMS, {0: traj}, PAST_THE_MODE)


def test_forced_run_past_the_mode_diverges(traj):
    learner = Learner(PARAMS, {0: traj}, PAST_THE_MODE, force=True)
    result = learner.learn(runner(traj), max_trials=12, tolerance=0.0, patience=100)
    peaks = [h[0] for h in result.history]
    best = min(peaks)
    assert peaks[-1] > 20 * best, peaks   # the error grows trial after trial
    assert np.argmin(peaks) < len(peaks) - 4


def test_filters_do_not_wrap_around(traj):
    ilc = FrequencyILC(PARAMS, 0, traj.n_samples)
    # A signal that ends on a step held to the end: after Q nothing leaks to the start
    # of the trial (no circular wrap-around), and the held value is kept.
    step = np.where(np.arange(traj.n_samples) > 20000, 1.0, 0.0)
    out = ilc.update(step, np.zeros(traj.n_samples))
    assert np.max(np.abs(out[:15000])) < 1e-9
    assert out[-1] == pytest.approx(1.0, rel=1e-6)


@pytest.mark.parametrize("kwargs,match", [
    ({"max_trials": 0, "tolerance": 1e-10}, "max_trials"),
    ({"max_trials": 3, "tolerance": math.nan}, "tolerance"),
    ({"max_trials": 3, "tolerance": -1.0}, "tolerance"),
])
def test_bad_learning_arguments(traj, kwargs, match):
    with pytest.raises(ValueError, match=match):
        Learner(PARAMS, {0: traj}).learn(runner(traj), **kwargs)


def test_bad_settings_and_modes(traj):
    with pytest.raises(ValueError, match="q_cutoff_hz"):
        Learner(PARAMS, {0: traj}, ILCSettings.defaults(q_cutoff_hz=5000.0))
    with pytest.raises(ValueError, match="mode"):
        Learner(PARAMS, {0: traj}, mode="half")
    with pytest.raises(ValueError, match="references"):
        Learner(PARAMS, {})


def test_trial_seeds_depend_on_the_task_and_the_trial_only():
    """What makes a dataset independent of which sim ran which trajectory."""
    from ilc_expert.sim_client import SimTrialRunner
    from tail_ilc_core.seeds import derived_seed
    from tail_ilc_msgs.msg import Trajectory

    def seeds(traj_id, base=0, client=None):
        runner = SimTrialRunner(client, [Trajectory(id=traj_id)], "ilc", 1.0, noise_seed=base)
        return [runner.trial_seed(k) for k in range(6)]

    assert seeds("train-0001") == seeds("train-0001", client=object())  # any sim
    assert len(set(seeds("train-0001"))) == 6                           # per trial
    assert not set(seeds("train-0001")) & set(seeds("train-0002"))      # per trajectory
    assert not set(seeds("train-0001")) & set(seeds("train-0001", base=1))
    assert seeds("train-0001", base=-1) == [-1] * 6                     # the sim chooses
    assert all(0 <= s < 2**63 for s in seeds("train-0001", base=2**62))
    with pytest.raises(ValueError, match=">= 0"):
        derived_seed(-2, "x")


def test_the_learned_signal_has_no_edge_transients(traj):
    """Padding the learning step with its edge value held one noise sample over the pad
    and Q added it to both ends of f at every trial (f*[0] = -0.31 N on test-0000, 14 mN
    rms in the first 50 ms against 1 mN inside). Now the ends are as quiet as the rest
    phase inside the trial, about the level they hold (at the end, the cable slab's pull
    at the new position)."""
    result = Learner(PARAMS, {0: traj}).learn(runner(traj, 77), max_trials=10,
                                              tolerance=1e-10)
    f = result.learned[0]
    n50 = int(round(0.05 / PARAMS.sample_time))
    rest = f[n50:int(round(traj.start_time / PARAMS.sample_time))]  # at rest, inside
    inside = float(np.sqrt(np.mean(rest**2)))
    for end in (f[:n50], f[-n50:]):
        end = end - np.median(end)
        assert np.sqrt(np.mean(end**2)) < 1.5 * inside, (np.sqrt(np.mean(end**2)), inside)
        assert np.max(np.abs(end)) < 6 * inside


class _Pool:
    """Sims for a GoalQueue: ``free`` of them lendable, ``up`` whether any answers."""

    def __init__(self, free: int, up: bool = True):
        self.free, self.up = free, up

    def try_acquire(self):
        if self.free and self.up:
            self.free -= 1
            return "sim"
        return None

    def usable(self):
        return self.up


def test_goal_queue_starts_goals_in_order_as_sims_free_and_ends_cancelled_and_stranded():
    from ilc_expert.goal_queue import GoalQueue
    pool, started, cancelled = _Pool(free=1), [], set()
    queue = GoalQueue(pool, lambda goal, sim: started.append((goal, sim)), max_running=6,
                      max_waiting=3, is_cancelled=lambda goal: goal in cancelled)
    for goal in "abcd":
        queue.submit(goal)
    assert started == [("a", "sim")] and len(queue) == 3 and not queue.reserve()
    cancelled.add("c")
    queue.dispatch(sim_wait=0.0)  # a sim answers (busy): nobody is given up
    assert started[1:] == [("c", None)] and list(w.goal for w in queue.waiting) == ["b", "d"]
    pool.free += 1
    queue.finished()  # "a" ended and released its sim: "b" is next
    assert started[2:] == [("b", "sim")]
    pool.up = False
    queue.dispatch(sim_wait=3600.0)
    assert len(queue) == 1  # not yet given up
    queue.dispatch(sim_wait=0.0)
    assert started[3:] == [("d", None)] and len(queue) == 0 and queue.reserve()


def test_goal_queue_runs_at_most_max_running_goals():
    from ilc_expert.goal_queue import GoalQueue
    started = []
    queue = GoalQueue(_Pool(free=10), lambda goal, sim: started.append(goal), max_running=2,
                      max_waiting=10)
    for goal in range(5):
        queue.submit(goal)
    assert started == [0, 1] and len(queue) == 3
    queue.finished()
    assert started == [0, 1, 2]


def test_goal_queue_places_are_taken_at_acceptance_by_callbacks_running_at_once():
    """Goal callbacks run side by side: of 32 threads asking for 5 places, exactly 5 get
    one, however they interleave; a submit fills its place, and a place whose goal never
    comes is given back after RESERVATION_S."""
    from concurrent.futures import ThreadPoolExecutor

    from ilc_expert import goal_queue
    queue = goal_queue.GoalQueue(_Pool(free=0), lambda goal, sim: None, max_running=6,
                                 max_waiting=5)
    barrier = threading.Barrier(32)

    def accept(_i):
        barrier.wait()
        return queue.reserve()

    with ThreadPoolExecutor(32) as pool:
        assert sum(pool.map(accept, range(32))) == 5
    assert not queue.reserve() and len(queue) == 0
    for goal in "abc":
        queue.submit(goal)
    assert len(queue) == 3 and not queue.reserve()
    queue.reserved = type(queue.reserved)(t - goal_queue.RESERVATION_S - 1
                                          for t in queue.reserved)  # never came
    assert queue.reserve() and queue.reserve() and not queue.reserve()


def test_the_zero_phase_filter_keeps_the_grids_of_a_few_lengths_only():
    """A server asked for references of every length keeps no grid per length: the
    last GRIDS_KEPT, and each filtered signal is what a fresh filter gives."""
    from tail_ilc_core.signals import q_filter
    q = q_filter(300.0, 4, 1.2e-4, pad=256)
    rng = np.random.default_rng(3)
    for n in range(1000, 1000 + 3 * q.GRIDS_KEPT):
        x = rng.standard_normal(n)
        assert np.allclose(q(x), q_filter(300.0, 4, 1.2e-4, pad=256)(x))
        assert len(q._grids) <= q.GRIDS_KEPT
    assert list(q._grids)[-1] == 1000 + 3 * q.GRIDS_KEPT - 1


def test_the_recursive_q_is_the_fft_q():
    """Q by forward-backward recursion (what the students' features use) is the FFT's Q
    (the expert's) to 1e-12 of the signal: random rows and steps, float32 or float64
    rows, orders 1 to 12, short and long pads, one sample; a cutoff above Nyquist is
    refused naming it."""
    from tail_ilc_core.recursive_q import RecursiveQ
    from tail_ilc_core.signals import q_filter
    rng = np.random.default_rng(4)
    for n, pad in ((3000, 1024), (777, 512), (1, 64)):
        x = np.cumsum(rng.standard_normal((5, n)), axis=1)
        x[1] = np.where(np.arange(n) > n // 2, 2.0, -1.0)          # a step
        for rows, order in ((x, 4), (x.astype(np.float32), 4), (x, 1), (x, 3)):
            fft = q_filter(300.0, order, 1.2e-4, pad=pad)(rows.astype(float))
            rec = RecursiveQ(300.0, order, 1.2e-4, pad=pad)(rows)
            assert np.max(np.abs(rec - fft)) < 1e-12 * max(np.max(np.abs(fft)), 1.0), order
    # high orders' slowest poles take ~34 samples per e-fold (N = 12): both need more pad
    x = np.cumsum(rng.standard_normal((3, 2000)), axis=1)
    for order in (8, 12):
        fft, rec = (f(300.0, order, 1.2e-4, pad=4096)(x) for f in (q_filter, RecursiveQ))
        assert np.max(np.abs(rec - fft)) < 1e-12 * np.max(np.abs(fft)), order
    assert RecursiveQ(300.0, 2, 1.2e-4)(np.zeros((0, 10))).shape == (0, 10)
    with pytest.raises(ValueError, match="cutoff_hz: 5000.0 Hz, outside"):
        RecursiveQ(5000.0, 4, 1.2e-4)


def test_the_zero_phase_filter_leaves_signals_at_rest_zero_and_untransformed(monkeypatch):
    """Rows that are zero throughout (the axes a request leaves at rest) come out exactly
    zero without an FFT; the others exactly as when filtered alone."""
    import tail_ilc_core.signals as signals
    q = signals.q_filter(300.0, 4, 1.2e-4, pad=256)
    rng = np.random.default_rng(5)
    x = np.zeros((2, 4, 1500))
    x[0, 1], x[1, 3] = rng.standard_normal(1500), 1.0 + rng.standard_normal(1500)
    transformed = []
    rfft = signals.rfft
    monkeypatch.setattr(signals, "rfft", lambda a, **kw: (transformed.append(a.shape[:-1]),
                                                          rfft(a, **kw))[1])
    y = q(x)
    assert transformed == [(2,)]                 # the two moving rows, in one transform
    assert not np.any(y[0, [0, 2, 3]]) and not np.any(y[1, :3])
    assert np.array_equal(y[0, 1], q(x[0, 1])) and np.array_equal(y[1, 3], q(x[1, 3]))
    calls = len(transformed)
    assert np.array_equal(q(np.zeros((3, 1500))), np.zeros((3, 1500)))
    assert len(transformed) == calls


def test_a_goal_that_waited_behind_a_busy_sim_gets_sim_wait_after_the_sim_is_gone():
    from ilc_expert.goal_queue import GoalQueue
    pool, started = _Pool(free=0), []
    queue = GoalQueue(pool, lambda goal, sim: started.append((goal, sim)), max_running=6,
                      max_waiting=8)
    queue.submit("late")
    queue.waiting[0].since -= 100.0  # waited 100 s behind a busy sim
    pool.up = False                  # the sim is gone now
    queue.dispatch(sim_wait=10.0)
    assert not started               # 10 s from now, not from when it came
    queue.unusable_since -= 11.0
    queue.dispatch(sim_wait=10.0)
    assert started == [("late", None)]
