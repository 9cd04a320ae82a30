"""The tracking benchmark of issue 11: every policy through the sim against the ILC
re-learned on each trajectory, on (a) the test set, (b) trajectories drawn at random
inside the class bounds (off the grid), (c) trajectories of other durations, (d) the y
axis. Median and 90th percentile of the peak error in the scanning window per policy;
target: the default policy's median within 1.5x of the re-learned ILC's on each, and
below 1/100 of mass feedforward's; basis_ff trained in under 10 s and predicting a
20833-sample signal in under 5 ms.

    python bench/tracking.py [--preset default] [--sim-params FILE]   (runs the study)
    python bench/tracking.py --run-dir reports/<run>                  (reads a run)

The numbers are the study's (``make demo``): this runs it, through the ROS graph, in a
run of its own, or reads one, and reports the same numbers.json the report is made of.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from benchlib import report

from tail_ilc_bringup.tracking import SETS, TARGETS

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--preset", default="default")
    p.add_argument("--sim-params", default=None)
    p.add_argument("--run-dir", default=None, help="a finished study run to read")
    args = p.parse_args()
    if args.run_dir:
        run_dir = Path(args.run_dir)
    else:
        run = time.strftime("bench-tracking-%Y%m%dT%H%M%SZ", time.gmtime())
        cmd = ["ros2", "run", "tail_ilc_bringup", "demo", "--preset", args.preset, "--run", run]
        if args.sim_params:
            cmd += ["--sim-params", args.sim_params]
        if subprocess.run(cmd, cwd=ROOT).returncode != 0:
            print("bench/tracking: the study failed", file=sys.stderr)
            return 1
        run_dir = ROOT / "reports" / run
    numbers = json.loads((run_dir / "numbers.json").read_text())
    metrics = numbers["table_ii"]
    rows, results = [], {"run": str(run_dir), "sets": {}}
    for key, stats in numbers["tracking"].items():
        title = SETS[key][0]
        verdict = stats["default"]
        ilc = stats["policies"]["ilc"]
        results["sets"][key] = stats
        rows.append((f"{title}: ILC re-learned, median / p90", f"{ilc['median_m'] * 1e9:.2f} / "
                     f"{ilc['p90_m'] * 1e9:.2f} nm", "", ""))
        for policy in (verdict["policy"], "mass+tail_ilc", "mass+nn_ilc", "mass"):
            r = stats["policies"].get(policy)
            if r is None:
                continue
            is_default = policy == verdict["policy"]
            target = (f"<= {TARGETS['to_ilc']}x ILC, < {TARGETS['to_mass']}x mass"
                      if is_default else "")
            ok = ("yes" if verdict["met"] else "NO") if is_default else ""
            rows.append((f"  {policy}{' (default)' if is_default else ''}: median / p90",
                         f"{r['median_m'] * 1e9:.2f} / {r['p90_m'] * 1e9:.2f} nm "
                         f"({r['to_ilc']:.2f}x ILC, {r['to_mass']:.4f}x mass, n {r['n']})",
                         target, ok))
    t_train = metrics["T_train_s"]["basis_ff"]
    t_predict = metrics["T_predict"]["mass+basis_ff"]["full_signal_s"]
    results.update(T_train_basis_ff_s=t_train, T_predict_mass_basis_ff_s=t_predict,
                   basis_ff=metrics["students"].get("basis_ff"))
    rows += [(f"T_train basis_ff ({metrics['students']['basis_ff']['fit_samples']} samples)",
              f"{t_train:.2f} s", "< 10 s (paper scale: bench/feedforward.py)",
              "yes" if t_train < 10 else "NO"),
             ("T_predict mass+basis_ff, full signal", f"{t_predict * 1e3:.2f} ms", "< 5 ms",
              "yes" if t_predict < 5e-3 else "NO")]
    report("tracking", results, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
