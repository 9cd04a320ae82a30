"""What every benchmark shares: timing statistics, the JSON + table report, and a ROS
domain of its own for the nodes it starts."""
from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from contextlib import contextmanager
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def percentile(values: list[float], q: float) -> float:
    """The q-th percentile (0..100), linear interpolation."""
    ordered = sorted(values)
    pos = (len(ordered) - 1) * q / 100.0
    lo, hi = int(pos), min(int(pos) + 1, len(ordered) - 1)
    return ordered[lo] + (ordered[hi] - ordered[lo]) * (pos - lo)


def timings(fn, repeat: int, warmup: int = 2) -> list[float]:
    """Wall times [s] of ``repeat`` calls of ``fn`` after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def summary_ms(values: list[float]) -> dict[str, float]:
    return {"median_ms": 1e3 * statistics.median(values), "p99_ms": 1e3 * percentile(values, 99),
            "min_ms": 1e3 * min(values), "n": len(values)}


def cpu_model() -> str:
    """CPU model name, family and model number from /proc/cpuinfo (family 23 model 1 is
    AMD Zen 1: 256-bit AVX2 runs as two 128-bit halves, 16 fp32 FLOP/cycle/core)."""
    info: dict[str, str] = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            info.setdefault(key.strip(), value.strip())
    except OSError:
        return platform.processor()
    return (f"{info.get('model name', '?')} (family {info.get('cpu family', '?')}, "
            f"model {info.get('model', '?')})")


def report(name: str, results: dict, rows: list[tuple[str, str, str, str]]) -> None:
    """Print JSON and a table (quantity, measured, target, verdict); save the JSON."""
    doc = {"benchmark": name, "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0],
                       "platform": platform.platform(), "cpu": cpu_model()},
           "results": results, "table": [list(row) for row in rows]}
    text = json.dumps(doc, indent=2)
    print(text)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{name}.json").write_text(text + "\n")
    widths = [max(len(r[i]) for r in rows + [("quantity", "measured", "target", "ok")])
              for i in range(4)]
    print()
    for row in [("quantity", "measured", "target", "ok")] + rows:
        print("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)))


@contextmanager
def ros_session(name: str):
    """A free ROS domain for this benchmark (set in the environment, so the nodes it
    starts inherit it) and an rclpy node in it; torn down and released afterwards."""
    import rclpy

    from tail_ilc_common.node_process import use_private_domain

    domain, lock = use_private_domain()
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node(name, context=context)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        lock.close()


def node_memory_mb(proc, field: str = "VmHWM") -> float:
    """A memory figure of a node started with ``ros2 run`` (VmHWM peak, VmRSS now) [MB]."""
    for line in Path(f"/proc/{proc.node_pid()}/status").read_text().splitlines():
        if line.startswith(f"{field}:"):
            return int(line.split()[1]) / 1024
    return float("nan")
