"""What every benchmark shares: timing statistics, the JSON + table report, and a ROS
domain of its own for the nodes it starts."""
from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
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


def report(name: str, results: dict, rows: list[tuple[str, str, str, str]]) -> None:
    """Print JSON and a table (quantity, measured, target, verdict); save the JSON."""
    doc = {"benchmark": name, "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0],
                       "platform": platform.platform()}, "results": results}
    text = json.dumps(doc, indent=2)
    print(text)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{name}.json").write_text(text + "\n")
    widths = [max(len(r[i]) for r in rows + [("quantity", "measured", "target", "ok")])
              for i in range(4)]
    print()
    for row in [("quantity", "measured", "target", "ok")] + rows:
        print("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)))
