"""Benchmark of the MMPA closed-loop simulator and of /mmpa_sim/run_trial.

    python bench/sim.py      (after `source env.sh`; or `make bench`)

Targets: one 6-DOF 2.5 s trial (20833 samples) under 25 ms on one core, i.e. 100x
faster than real time; the default plant (every effect of true_wrench.py and the modes'
input at the mover's state every sample) at most 1.5x a trial of the plant of one magnet
lattice (bench/plants/magnet_lattice.yaml), both timed in this run, interleaved; beside
them a plant with the commutation ripple alone (two terms); the batch-of-64 throughput;
the service round trip; peak memory of the node.
"""
from __future__ import annotations

import resource
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from benchlib import node_memory_mb, report, ros_session, summary_ms, timings

from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.feedforward import mass_feedforward
from mmpa_model.parameters import load_parameters
from tail_ilc_common.conversions import to_float64_array, trajectory_to_msg
from tail_ilc_common.node_process import NodeProcess
from tail_ilc_common.service_call import call_service
from tail_ilc_core.trajectory import MotionProfile
from tail_ilc_msgs.msg import FeedforwardSignal
from tail_ilc_msgs.srv import RunTrial
from trajectory_server.generate import generate_trajectory

TRAJ = generate_trajectory(MotionProfile(0.2, 0.3, 7.5, 250.0, 2e4), start_time=0.1)
LATTICE_PLANT = Path(__file__).resolve().parent / "plants" / "magnet_lattice.yaml"  # one lattice


def cpu_per_trial_ms(run, threads: int, trials: int = 20, gap_s: float = 0.03) -> float:
    """Process CPU time per single trial with ``threads`` kernel threads, trials spaced by
    ``gap_s`` as service calls are: with an OpenMP pool, idle threads spin and count."""
    numba.set_num_threads(threads)
    run()
    c0 = time.process_time()
    for _ in range(trials):
        run()
        time.sleep(gap_s)
    return 1e3 * (time.process_time() - c0) / trials


def bench_core(params) -> dict:
    sim = ClosedLoopSimulator(params)
    r = np.zeros((6, TRAJ.n_samples))
    r[0] = TRAJ.position
    f = np.zeros_like(r)
    f[0] = mass_feedforward(params, 0, TRAJ.acceleration, TRAJ.jerk, TRAJ.snap)
    ripple = ClosedLoopSimulator(params.replace(commutation_eps=0.005,
                                                wrench_error_terms=(0.0,) * 6))
    lattice = ClosedLoopSimulator(load_parameters(LATTICE_PLANT))
    numba.set_num_threads(1)
    both = {"terms": [], "ripple": [], "lattice": []}
    for _ in range(5):  # interleaved, so that the machine's load is the same for all
        both["terms"] += timings(lambda: sim.run(r, f, 0), repeat=4)
        both["ripple"] += timings(lambda: ripple.run(r, f, 0), repeat=4)
        both["lattice"] += timings(lambda: lattice.run(r, f, 0), repeat=4)
    terms_cost = float(np.median(both["terms"]) / np.median(both["ripple"]))
    stage_cost = float(np.median(both["terms"]) / np.median(both["lattice"]))
    cpu_all = cpu_per_trial_ms(lambda: sim.run(r, f, 0), numba.config.NUMBA_NUM_THREADS)
    cpu_one = cpu_per_trial_ms(lambda: sim.run(r, f, 0), 1)
    one = timings(lambda: sim.run(r, f, 0), repeat=20)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    batch = np.repeat(r[None], 64, axis=0)
    ff = np.repeat(f[None], 64, axis=0)
    sim.run_batch(batch[:2], ff[:2], [0, 1])
    t0 = time.perf_counter()
    sim.run_batch(batch, ff, range(64))
    wall = time.perf_counter() - t0
    return {"one_trial": summary_ms(one), "real_time_factor": 2.5 / min(one),
            "wrench_error_terms": len(params.magnet_terms()) + len(params.coil_terms()),
            "one_trial_ripple_only": summary_ms(both["ripple"]),
            "one_trial_default_terms": summary_ms(both["terms"]),
            "one_trial_magnet_lattice_only": summary_ms(both["lattice"]),
            "terms_over_ripple": terms_cost,
            "stage_over_magnet_lattice": stage_cost,
            "batch64_s": wall, "batch64_trials_per_s": 64 / wall,
            "batch_threads": numba.config.NUMBA_NUM_THREADS,
            "cpu_per_single_trial_ms": {"all_threads": cpu_all, "one_thread": cpu_one},
            "bench_process_peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def bench_service(params, calls: int = 100) -> dict:
    with ros_session("bench_sim") as node:
        server = NodeProcess("mmpa_sim", "sim", [], Path(tempfile.mkdtemp()) / "sim.log")
        try:
            client = node.create_client(RunTrial, "/mmpa_sim/run_trial")
            if not client.wait_for_service(timeout_sec=60):
                raise RuntimeError("sim did not come up:\n" + server.output())
            force = mass_feedforward(params, 0, TRAJ.acceleration, TRAJ.jerk, TRAJ.snap)
            request = RunTrial.Request(references=[trajectory_to_msg(TRAJ)], feedforward=[
                FeedforwardSignal(axis="x", sample_time=TRAJ.sample_time,
                                  force=to_float64_array(force))])

            def once():
                response = call_service(node, client, request, timeout=30.0)
                assert response.success, response.message

            rtt = timings(once, repeat=calls, warmup=3)
            rss = node_memory_mb(server)
        finally:
            code = server.stop()
    assert code == 0, server.output()
    return {"run_trial_round_trip": summary_ms(rtt), "sim_node_peak_rss_mb": rss}


def main() -> None:
    params = load_parameters()
    results = {**bench_core(params), **bench_service(params)}
    one, rtt = results["one_trial"], results["run_trial_round_trip"]
    rows = [
        ("one 6-DOF 20833-sample trial (median of 20, 1 thread)", f"{one['median_ms']:.1f} ms",
         "< 25 ms", "yes" if one["median_ms"] < 25 else "NO"),
        ("real-time factor (2.5 s / best trial)", f"{results['real_time_factor']:.0f}x",
         ">= 100x", "yes" if results["real_time_factor"] >= 100 else "NO"),
        ("trial of the default plant / of one magnet lattice (interleaved, 1 thread)",
         f"{results['one_trial_default_terms']['median_ms']:.1f} / "
         f"{results['one_trial_magnet_lattice_only']['median_ms']:.1f} ms = "
         f"{results['stage_over_magnet_lattice']:.2f}x", "<= 1.5x",
         "yes" if results["stage_over_magnet_lattice"] <= 1.5 else "NO"),
        (f"  / with the commutation ripple alone ({results['wrench_error_terms']} terms "
         "against 2)", f"{results['one_trial_ripple_only']['median_ms']:.1f} ms: "
         f"{results['terms_over_ripple']:.2f}x", "", ""),
        (f"CPU per single trial, {results['batch_threads']} / 1 kernel threads (node: 1)",
         f"{results['cpu_per_single_trial_ms']['all_threads']:.1f} / "
         f"{results['cpu_per_single_trial_ms']['one_thread']:.1f} ms", "", ""),
        (f"batch of 64 trials ({results['batch_threads']} threads)",
         f"{results['batch64_trials_per_s']:.0f} trials/s", "", ""),
        ("/mmpa_sim/run_trial round trip median", f"{rtt['median_ms']:.1f} ms", "", ""),
        ("/mmpa_sim/run_trial round trip p99", f"{rtt['p99_ms']:.1f} ms", "", ""),
        ("sim node peak memory", f"{results['sim_node_peak_rss_mb']:.0f} MB", "", ""),
    ]
    report("sim", results, rows)


if __name__ == "__main__":
    main()
