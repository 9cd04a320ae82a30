"""The in-service benchmark: a day in the lab (``ros2 run tail_ilc_bringup lab_day``,
config/lab_day.yaml) on a trained model and the dataset it was trained from.

Trials to 1.1x the noise floor cold vs warm-started (median over the held-out tasks, on
the plant as trained and on the changed one after adapting); the default's median on 40
new tasks before and after 10 warm-started tasks join the dataset (same noise); after
the plant change (true mass +6 %, every wrench-error term's amplitude x 1.3 and phase
+0.3 rad): tasks served until the warning, trials spent adapting, and the default's
median over 40 new tasks after adapting against the ILC re-learned on each on the
changed plant. Targets: warm at most 2 trials; after adapting within 1.5x of the
re-learned ILC with at most 30 learning trials.

    python bench/in_service.py --run-dir reports/<a demo run>   (its model and training set)
    python bench/in_service.py --model DIR --dataset DIR [--plant FILE]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from benchlib import report

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run-dir", default=None, help="a finished `make demo` run (model, "
                   "datasets/train, plant.yaml); default the newest under reports/")
    p.add_argument("--model", default=None)
    p.add_argument("--dataset", default=None)
    p.add_argument("--plant", default=None)
    args = p.parse_args()
    if args.model and args.dataset:
        model, dataset, plant = args.model, args.dataset, args.plant
    else:
        runs = [Path(args.run_dir)] if args.run_dir else sorted(
            (d for d in (ROOT / "reports").glob("*") if (d / "model" / "models.json").exists()
             and (d / "datasets" / "train").exists()), key=lambda d: d.stat().st_mtime)
        if not runs:
            print("in_service: no finished demo run under reports/ (make demo), or name "
                  "--model and --dataset", file=sys.stderr)
            return 2
        run = runs[-1]
        model, dataset = str(run / "model"), str(run / "datasets" / "train")
        plant = args.plant or (str(run / "plant.yaml") if (run / "plant.yaml").exists()
                               else None)
    output = ROOT / "reports" / time.strftime("bench-in_service-%Y%m%dT%H%M%SZ", time.gmtime())
    cmd = ["ros2", "run", "tail_ilc_bringup", "lab_day", "--model", model, "--dataset",
           dataset, "--output", str(output)] + (["--plant", plant] if plant else [])
    if subprocess.run(cmd, cwd=ROOT).returncode != 0:
        return 1
    out = json.loads((output / "lab_day.json").read_text())
    wc, wcc, grown, after = (out["warm_cold"], out["warm_cold_changed"], out["grown"],
                             out["after"])
    results = {"model": model, "dataset": dataset, "plant": plant, "output": str(output),
               **{k: out[k] for k in ("warm_cold", "warm_cold_changed", "grown",
                                      "warning_after_tasks", "adapt", "after", "seconds")}}
    for part in ("warm_cold", "warm_cold_changed"):
        results[part] = {k: v for k, v in results[part].items() if k != "tasks"}

    def verdict(ok: bool) -> str:
        return "met" if ok else "NOT met"

    rows = [
        ("trials to 1.1x floor, cold / warm", f"{wc['cold_median']} / {wc['warm_median']}",
         "warm <= 2", verdict(wc["warm_median"] is not None and wc["warm_median"] <= 2)),
        ("same, changed plant after adapting", f"{wcc['cold_median']} / {wcc['warm_median']}",
         "warm <= 2", verdict(wcc["warm_median"] is not None and wcc["warm_median"] <= 2)),
        ("default on 40 new tasks, before / after 10 added",
         f"{grown['before_median_m'] * 1e9:.3f} / {grown['after_median_m'] * 1e9:.3f} nm",
         "-", "-"),
        ("tasks served until the warning", str(out["warning_after_tasks"]), "-",
         verdict(out["warning_after_tasks"] is not None)),
        ("trials spent adapting", str(out["adapt"]["trials"]), "<= 30",
         verdict(out["adapt"]["trials"] <= 30)),
        ("default after adapting / ILC re-learned",
         f"{after['default_median_m'] * 1e9:.2f} / {after['ilc_median_m'] * 1e9:.2f} nm = "
         f"{after['ratio']:.2f}x", "<= 1.5x", verdict(after["ratio"] <= 1.5)),
    ]
    report("in_service", results, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
