"""Benchmark of tail_ilc_ff at the paper's scale, from the expert datasets.

    python bench/feedforward.py [--epochs 5000] [--nn-epochs 60]   (or `make bench`)

Needs datasets/expert-train (`make datasets`: the planar class's 618 training tasks, the
paper's count). Measures, for the x axis: T_train of TAIL-ILC at n_l = 618 (the
paper's), 5000 epochs, 3 x 800 (target < 5 min; the paper took 20 min) with the fraction
of this machine's fp32 matmul throughput it reaches; T_train of NN-ILC (target < 10 min;
paper 2.5 h); T_train of basis_ff, the default (target < 60 s) with the pitch and
wavevectors it found; T_predict of the full signal for every policy (target < 5 ms);
the /tail_ilc_ff/get_feedforward round trip of a planar task (x and y, 20833 samples)
served by the x model's policy on x, median and p99 over 500 calls; server memory.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import torch
from benchlib import node_memory_mb, report, ros_session, summary_ms, timings

from expert_dataset.loader import load_expert_dataset
from mmpa_model.parameters import load_parameters
from tail_ilc_common.conversions import trajectory_to_msg
from tail_ilc_common.node_process import NodeProcess
from tail_ilc_common.service_call import call_service, shared_service_qos
from tail_ilc_core.trajectory import MotionProfile
from tail_ilc_ff.models.model_set import save_models
from tail_ilc_ff.training.train_cli import default_config_path, model_config
from tail_ilc_ff.training.training import prediction_times, train_students
from tail_ilc_ff.training.training_config import TrainingConfig
from tail_ilc_msgs.srv import GetFeedforward
from trajectory_server.generate import generate_trajectory

ROOT = Path(__file__).resolve().parents[1]


def matmul_gflops(n: int = 2048, repeat: int = 10) -> float:
    a, b = torch.randn(n, n), torch.randn(n, n)
    a @ b
    t0 = time.perf_counter()
    for _ in range(repeat):
        a @ b
    return 2 * n**3 * repeat / (time.perf_counter() - t0) / 1e9


def mlp_train_flops(n_in: int, hidden, n_out: int, samples: int, epochs: int) -> float:
    """Forward + backward ~ 3 x 2 x weights FLOPs per sample and epoch."""
    widths = [n_in, *hidden, n_out]
    weights = sum(a * b for a, b in zip(widths[:-1], widths[1:], strict=True))
    return 6.0 * weights * samples * epochs


def bench_service(model_dir: Path, policy: str, calls: int = 500) -> dict:
    with ros_session("bench_ff") as node:
        server = NodeProcess("tail_ilc_ff", "server", ["--ros-args", "-p", f"model:={model_dir}",
                                                       "-p", "publish_feedforward:=false"],
                             Path(tempfile.mkdtemp()) / "ff.log")
        ref = trajectory_to_msg(generate_trajectory(MotionProfile(0.2, 0.3, 7.5, 375.0, 3.5e4),
                                                    start_position=-0.1, start_time=0.1,
                                                    duration=2.5))
        try:
            client = node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward",
                                        qos_profile=shared_service_qos())
            if not client.wait_for_service(timeout_sec=60):
                raise RuntimeError("server did not come up:\n" + server.output())
            req = GetFeedforward.Request(reference=ref, policy=policy)

            def once():
                res = call_service(node, client, req, timeout=20)
                assert res.success, res.message

            rss0 = node_memory_mb(server)
            rtt = timings(once, repeat=calls, warmup=10)
            rss1 = node_memory_mb(server)
        finally:
            code = server.stop()
    assert code == 0, server.output()
    return {"round_trip": summary_ms(rtt), "server_peak_rss_mb_start": rss0,
            "server_peak_rss_mb_end": rss1}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--epochs", type=int, default=5000)
    parser.add_argument("--nn-epochs", type=int, default=60)
    parser.add_argument("--n-l", type=int, default=618)
    parser.add_argument("--students", default="tail_ilc,lti_ilc,basis_ff,nn_ilc",
                        help="which to train and time (results/feedforward.json for all "
                        "four, results/feedforward-<students>.json for fewer)")
    args = parser.parse_args()
    which = tuple(args.students.split(","))
    train = load_expert_dataset(ROOT / "datasets/expert-train")
    cfg = TrainingConfig.from_yaml(default_config_path(), {
        "tail_ilc.epochs": args.epochs, "nn_ilc.epochs": args.nn_epochs}, n_l=args.n_l,
        validation_fraction=0.0)
    base = model_config(train, "x", load_parameters(), "datasets/expert-train")
    gflops = matmul_gflops()
    model, rep = train_students(train, cfg, base, which=which)
    n_l, t_train = rep["n_l_r"], rep["t_train_s"]
    served = "mass+tail_ilc" if "tail_ilc" in which else f"mass+{which[0]}"
    model.config = replace(model.config, default_policy=served)
    with tempfile.TemporaryDirectory() as tmp:
        save_models(Path(tmp) / "m", {"x": model})
        service = bench_service(Path(tmp) / "m", served)
    predict = prediction_times(model, train)
    results = {"students": list(which), "n_l": n_l, "n_l_f": rep["n_l_f"],
               "epochs": cfg.tail_ilc.epochs, "nn_epochs": cfg.nn_ilc.epochs,
               "train_trajectories": len(train.records), "T_predict": predict,
               "served_policy": served, **service,
               **{f"T_train_{k}_s": v for k, v in t_train.items()}}
    rows = []
    if "tail_ilc" in which:
        t_tail = t_train["tail_ilc"]
        tail_flops = mlp_train_flops(n_l, cfg.tail_ilc.hidden, rep["n_l_f"], len(train.records),
                                     cfg.tail_ilc.epochs)
        results.update(tail_train_tflop=tail_flops / 1e12,
                       tail_train_gflops_per_s=tail_flops / t_tail / 1e9,
                       matmul_2048_gflops_per_s=gflops,
                       fraction_of_matmul_throughput=tail_flops / t_tail / 1e9 / gflops)
        rows += [
            (f"T_train TAIL-ILC (n_l {n_l}, {cfg.tail_ilc.epochs} epochs, 3x800)",
             f"{t_tail:.0f} s", "< 300 s", "yes" if t_tail < 300 else "NO"),
            ("  its throughput / 2048^2 matmul", f"{results['tail_train_gflops_per_s']:.0f} / "
             f"{gflops:.0f} GFLOP/s ({100 * results['fraction_of_matmul_throughput']:.0f} %)",
             "", ""),
            ("  its lower bound at 100 % of that matmul throughput",
             f"{tail_flops / 1e9 / gflops:.0f} s ({tail_flops / 1e12:.0f} TFLOP)", "", "")]
    if "nn_ilc" in which:
        rows.append((f"T_train NN-ILC ({cfg.nn_ilc.epochs} epochs, batch {cfg.nn_ilc.batch})",
                     f"{t_train['nn_ilc']:.0f} s", "< 600 s",
                     "yes" if t_train["nn_ilc"] < 600 else "NO"))
    if "basis_ff" in which:
        basis = rep["basis_ff"]
        results["basis_ff"] = basis
        pitch = f"{basis['pitch_m'] * 1e3:.3f} mm" if basis["pitch_m"] else "none"
        rows.append((f"T_train basis_ff (pitch found: {pitch}, {len(basis['waves'])} "
                     f"wavevectors, {basis['fit_samples']} samples)",
                     f"{t_train['basis_ff']:.1f} s", "< 60 s",
                     "yes" if t_train["basis_ff"] < 60 else "NO"))
    for name, t in predict.items():
        ms = t["full_signal_s"] * 1e3
        rows.append((f"T_predict full signal, {name}", f"{ms:.2f} ms", "< 5 ms",
                     "yes" if ms < 5 else "NO"))
    rtt = service["round_trip"]
    rows += [(f"get_feedforward round trip median ({served})", f"{rtt['median_ms']:.1f} ms",
              "", ""),
             ("get_feedforward round trip p99 (500)", f"{rtt['p99_ms']:.1f} ms", "< 15 ms",
              "yes" if rtt["p99_ms"] < 15 else "NO"),
             ("server peak memory before / after 500 calls",
              f"{service['server_peak_rss_mb_start']:.0f} / "
              f"{service['server_peak_rss_mb_end']:.0f} MB", "", "")]
    full = set(which) == {"tail_ilc", "lti_ilc", "basis_ff", "nn_ilc"}
    report("feedforward" if full else f"feedforward-{'-'.join(which)}", results, rows)


if __name__ == "__main__":
    main()
