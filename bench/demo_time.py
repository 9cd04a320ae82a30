"""`make demo` timed on a fresh clone, in one run (issue 22, item 7).

    python bench/demo_time.py [--preset default] [--no-setup]

A fresh clone of this repository's HEAD in a temporary folder, set up as CI sets it up
(``scripts/setup.sh`` in a bare environment: its venv, the pinned requirements, colcon
build), then its demo run on the idle machine, then again with one busy process per core
(a Python loop at nice 0, as other work on the machine would be). Reports the set-up
time, each step of the demo (timed at its ``[demo ...] k/4`` lines) and the totals.
Targets: set-up + idle demo within 15 min; the busy demo within 2x of the idle one."""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchlib import report

ROOT = Path(__file__).resolve().parents[1]
BUSY = "while True: pass"
STEP = re.compile(r"^\[demo [0-9:]+\] (\d)/4 (.*)$")
BARE_ENV = {"HOME": os.environ.get("HOME", "/root"), "PATH": "/usr/local/bin:/usr/bin:/bin"}


def set_up(clone: Path) -> float:
    """``scripts/setup.sh`` in the clone, as CI runs it; its wall time [s]."""
    t0 = time.monotonic()
    res = subprocess.run(["bash", "scripts/setup.sh"], cwd=clone, env=BARE_ENV,
                         capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"bench/demo_time.py: setup failed:\n{res.stdout[-3000:]}"
                         f"{res.stderr[-3000:]}")
    return time.monotonic() - t0


def timed_demo(clone: Path, preset: str, run: str) -> dict:
    """The demo in the clone; the wall time of each step and in all [s]."""
    cmd = (f"source env.sh && exec ros2 run tail_ilc_bringup demo --preset {preset} "
           f"--run {run}")
    t0 = time.monotonic()
    proc = subprocess.Popen(["bash", "-c", cmd], cwd=clone, env=BARE_ENV, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    marks, tail = [], []
    for line in proc.stdout:
        tail = [*tail[-40:], line]
        match = STEP.match(line.strip())
        if match:
            marks.append((match.group(2), time.monotonic() - t0))
            print(f"  {run}: {marks[-1][1]:7.1f} s  {line.strip()}", flush=True)
    if proc.wait() != 0:
        raise SystemExit(f"bench/demo_time.py: the demo failed ({proc.returncode}):\n"
                         + "".join(tail))
    total = time.monotonic() - t0
    ends = [t for _, t in marks[1:]] + [total]
    return {"total_s": total, "steps_s": {name.split(" (")[0]: end - start for (name, start),
                                          end in zip(marks, ends, strict=True)}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--preset", default="default")
    parser.add_argument("--no-setup", action="store_true",
                        help="run the demo in this tree instead of a fresh clone")
    args = parser.parse_args()
    cores = len(os.sched_getaffinity(0))
    results: dict = {"preset": args.preset, "cores": cores}
    with tempfile.TemporaryDirectory(prefix="demo_time_") as tmp:
        clone = ROOT
        if not args.no_setup:
            clone = Path(tmp) / "clone"
            subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
            results["setup_s"] = set_up(clone)
            print(f"set-up: {results['setup_s']:.0f} s", flush=True)
        results["idle"] = timed_demo(clone, args.preset, "bench-idle")
        busy = [subprocess.Popen([sys.executable, "-c", BUSY]) for _ in range(cores)]
        try:
            results["busy"] = timed_demo(clone, args.preset, "bench-busy")
        finally:
            for proc in busy:
                proc.kill()
                proc.wait()
    setup = results.get("setup_s", 0.0)
    first = setup + results["idle"]["total_s"]
    results["setup_and_idle_min"] = first / 60
    results["busy_over_idle"] = results["busy"]["total_s"] / results["idle"]["total_s"]
    rows = [("set-up (fresh clone, scripts/setup.sh)", f"{setup / 60:.1f} min", "", "")]
    for case in ("idle", "busy"):
        label = "idle" if case == "idle" else f"{cores} busy processes (one per core)"
        for step, seconds in results[case]["steps_s"].items():
            rows.append((f"  {case}: {step}", f"{seconds / 60:.1f} min", "", ""))
        rows.append((f"demo --preset {args.preset}, {label}",
                     f"{results[case]['total_s'] / 60:.1f} min", "", ""))
    rows.append(("set-up + idle demo", f"{first / 60:.1f} min", "<= 15 min",
                 "yes" if first <= 900 else "NO"))
    rows.append(("busy demo / idle demo", f"{results['busy_over_idle']:.2f}x", "<= 2x",
                 "yes" if results["busy_over_idle"] <= 2 else "NO"))
    report("demo_time", results, rows)


if __name__ == "__main__":
    main()
