"""Benchmark of the expert: trials to convergence and wall time per task, and the
whole planar class (every axis of each task learned at once) through the ROS graph with
1 and with 2 sim nodes.

    python bench/expert.py [--count 440]     (after `source env.sh`; or `make bench`)

Target: the class in under 10 minutes on this 2-core machine with 2 sim nodes. The
ratio of the two runs is the parallel speed-up; the two datasets must be identical (the
noise of a trial is seeded by its task and index, not by the sim that runs it). Each run
records its bag as every build does (the whole class well under 1 GB).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from benchlib import report

from expert_dataset.loader import load_expert_dataset
from tail_ilc_common.node_process import NodeProcess, use_private_domain


def build(n_sims: int, count: int, workdir: Path) -> tuple[dict, np.ndarray]:
    """One build of the class on n_sims sims: its numbers and its learned signals."""
    logs = workdir / f"logs-{n_sims}"
    logs.mkdir(parents=True)
    nodes = [NodeProcess("trajectory_server", "server",
                         ["--ros-args", "-p", "publish_setpoints:=false"], logs / "ts.log")]
    names = ["mmpa_sim"] + [f"mmpa_sim_{i + 1}" for i in range(1, n_sims)]
    for name in names:
        nodes.append(NodeProcess("mmpa_sim", "sim", ["--ros-args", "-r", f"__node:={name}"],
                                 logs / f"{name}.log"))
    out = workdir / f"dataset-{n_sims}"
    bag = workdir / f"bag-{n_sims}"
    try:
        time.sleep(3.0)  # let the nodes start; build_dataset waits for them anyway
        t0 = time.perf_counter()
        res = subprocess.run(["ros2", "run", "ilc_expert", "build_dataset", "--no-progress",
                              "--set", "all", *(["--count", str(count)] if count else []),
                              "--output", str(out),
                              "--sims", ",".join(names), "--record", str(bag)],
                             capture_output=True, text=True)
        wall = time.perf_counter() - t0
    finally:
        for node in nodes:
            node.stop()
    if res.returncode != 0:
        raise RuntimeError(res.stdout + res.stderr)
    data = load_expert_dataset(out)
    trials = np.array([r.trials for r in data.records])
    peaks = np.array([r.final_peak_error for r in data.records])
    mass = np.array([r.peak_history[0] for r in data.records])
    times = [json.loads(line)["time"] for line in (out / "log.jsonl").read_text().splitlines()]
    bag_bytes = sum(f.stat().st_size for f in bag.glob("*.mcap"))
    stats = {"sims": n_sims, "trajectories": len(data.records), "wall_s": wall,
            "bag_mb": bag_bytes / 1e6, "bag_mb_per_trajectory": bag_bytes / 1e6 / len(data.records),
            "per_trajectory_s": wall / len(data.records),
            "trials_mean": float(trials.mean()), "trials_max": int(trials.max()),
            "final_peak_error_median_m": float(np.median(peaks)),
            "final_peak_error_max_m": float(peaks.max()),
            "mass_ff_peak_error_median_m": float(np.median(mass)),
            "learning_span_s": max(times) - min(times)}
    return stats, np.stack([data.stack("learned", a) for a in data.axes])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--count", type=int, default=0, help="tasks of set 'all' (0: all)")
    args = parser.parse_args()
    domain, lock = use_private_domain()
    with tempfile.TemporaryDirectory() as tmp:
        one, learned_one = build(1, args.count, Path(tmp))
        two, learned_two = build(2, args.count, Path(tmp))
    lock.close()
    # The trials' noise is seeded per (trajectory, trial): the two builds must agree.
    identical = bool(np.array_equal(learned_one, learned_two))
    results = {"one_sim": one, "two_sims": two, "speed_up": one["wall_s"] / two["wall_s"],
               "datasets_identical": identical}
    n = two["trajectories"]
    whole = args.count == 0
    rows = [
        ("trials to convergence (mean / max)", f"{two['trials_mean']:.1f} / {two['trials_max']}",
         "", ""),
        ("final peak CV error (median / max)", f"{two['final_peak_error_median_m'] * 1e9:.2f} / "
         f"{two['final_peak_error_max_m'] * 1e9:.2f} nm", "", ""),
        ("mass feedforward peak CV error (median)",
         f"{two['mass_ff_peak_error_median_m'] * 1e9:.0f} nm", "", ""),
        (f"{n} tasks, 1 sim", f"{one['wall_s']:.0f} s "
         f"({one['per_trajectory_s'] * 1e3:.0f} ms each)", "", ""),
        (f"{n} tasks, 2 sims", f"{two['wall_s']:.0f} s "
         f"({two['per_trajectory_s'] * 1e3:.0f} ms each)",
         "< 600 s" if whole else "", ("yes" if two["wall_s"] < 600 else "NO") if whole
         else ""),
        ("speed-up 2 sims / 1 sim", f"{results['speed_up']:.2f}x", "", ""),
        ("learned signals of the 1-sim and 2-sim builds", "identical" if identical else
         "DIFFERENT", "identical", "yes" if identical else "NO"),
        (f"bag of the {n}-task run (metrics of every trial, best trial's signals)",
         f"{two['bag_mb']:.0f} MB ({two['bag_mb_per_trajectory']:.2f} MB each)",
         "< 1000 MB" if whole else "", ("yes" if two["bag_mb"] < 1000 else "NO")
         if whole else ""),
    ]
    report("expert", results, rows)


if __name__ == "__main__":
    main()
