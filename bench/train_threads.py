"""Training threads on free and on busy cores, in one run (issue 22, item 7).

    python bench/train_threads.py [--epochs 20]

TAIL-ILC's network (137 -> 3 x 800 -> 137, minibatches of 128, Adam) trained for
``--epochs`` on 618 random tasks with one thread per core and with one thread, on the
idle machine and with one busy process per core, and the thread count ``train`` chooses
(tail_ilc_common.threads.free_cores) in each case. Reports seconds per epoch. On the idle
machine also seq_ilc's network (the default's 16 channels, kernel 5, 6 levels, batches of
16 windows of 1024): a training step with its Conv1d layers as they are and as it runs
them (channels-last 2-D convolutions, planar_nets.conv_channels_last), both thread
counts."""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np
import torch
from benchlib import report

from tail_ilc_common.threads import free_cores
from tail_ilc_ff.students.mlp import TrainConfig, mlp, train
from tail_ilc_ff.students.planar_nets import tcn

BUSY = "while True: pass"


def epoch_seconds(threads: int, epochs: int) -> float:
    rng = np.random.default_rng(0)
    X = rng.standard_normal((618, 137)).astype(np.float32)
    Y = (X @ rng.standard_normal((137, 137)) * 1e-3).astype(np.float32)
    torch.set_num_threads(threads)
    train(mlp(137, (800, 800, 800), 137), X, Y, TrainConfig(epochs=2))  # warm up
    t0 = time.perf_counter()
    train(mlp(137, (800, 800, 800), 137), X, Y, TrainConfig(epochs=epochs))
    return (time.perf_counter() - t0) / epochs


def tcn_step_ms(threads: int, channels_last: bool, steps: int = 20) -> float:
    """ms per Adam step of seq_ilc's network on 16 random windows of 1024 samples."""
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    net = tcn(32, 16, 5, 6)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, fused=True)
    x, y = torch.randn(16, 32, 1024), torch.randn(16, 1024)
    forward = net if channels_last else net.reference

    def step():
        opt.zero_grad(set_to_none=True)
        loss = torch.mean((forward(x)[:, 0] - y) ** 2)
        loss.backward()
        opt.step()
    for _ in range(3):
        step()
    t0 = time.perf_counter()
    for _ in range(steps):
        step()
    return (time.perf_counter() - t0) / steps * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--epochs", type=int, default=20)
    args = parser.parse_args()
    cores = len(os.sched_getaffinity(0))
    results = {"cores": cores}
    for case in ("idle", "busy"):
        busy = ([subprocess.Popen([sys.executable, "-c", BUSY]) for _ in range(cores)]
                if case == "busy" else [])
        try:
            time.sleep(1.0 if busy else 0.0)
            chosen, _ = free_cores()
            results[case] = {"chosen_threads": chosen,
                             "per_core_s": epoch_seconds(cores, args.epochs),
                             "one_s": epoch_seconds(1, args.epochs)}
            if case == "idle":
                results["tcn_step_ms"] = {
                    f"{path}_{n}": tcn_step_ms(n, path == "channels_last")
                    for n in sorted({1, cores}) for path in ("conv1d", "channels_last")}
        finally:
            for proc in busy:
                proc.kill()
                proc.wait()
    rows = []
    for case in ("idle", "busy"):
        r = results[case]
        best = "one" if r["one_s"] < r["per_core_s"] else "per_core"
        chosen = "one" if r["chosen_threads"] == 1 else "per_core"
        rows.append((f"{case}: s/epoch with {cores} threads / 1 thread; train chooses",
                     f"{r['per_core_s']:.3f} / {r['one_s']:.3f} s; {r['chosen_threads']}",
                     "the faster", "yes" if chosen == best or cores == 1 else "NO"))
    tcn_ms = results["tcn_step_ms"]
    for n in sorted({1, cores}):
        ratio = tcn_ms[f"conv1d_{n}"] / tcn_ms[f"channels_last_{n}"]
        rows.append((f"seq_ilc net step, {n} thread(s): Conv1d / channels-last",
                     f"{tcn_ms[f'conv1d_{n}']:.0f} / {tcn_ms[f'channels_last_{n}']:.0f} ms "
                     f"= {ratio:.2f}x", "> 1x", "yes" if ratio > 1 else "NO"))
    report("train_threads", results, rows)


if __name__ == "__main__":
    main()
