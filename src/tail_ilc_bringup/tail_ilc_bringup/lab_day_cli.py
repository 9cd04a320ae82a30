"""``ros2 run tail_ilc_bringup lab_day --model DIR --dataset DIR [--plant FILE]
[--output DIR]``: a day in the lab (lab_day.py, config/lab_day.yaml) on a trained model
and the expert dataset it was trained from; writes ``lab_day.json`` (every number of
bench/in_service.py), ``lab_day.png`` (the served error over the task sequence, the
events marked) and ``lab_day.md`` (its table) into ``--output``. The dataset is linked
into ``--output``, never changed."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from ilc_expert.settings import ilc_manifest, ilc_settings
from mmpa_model.parameters import load_parameters
from tail_ilc_bringup.lab_day import Lab, changed_plant, copy_dataset, warm_and_cold
from tail_ilc_core.config import config_file, load_defaults
from tail_ilc_ff.models.model_set import load_models
from trajectory_server.planar_class import PlanarClass


def lab_tasks(class_path: Path, stroke, count: int, seed: int) -> list:
    """``count`` new tasks of the class, drawn with ``seed`` (set 'lab')."""
    config = yaml.safe_load(class_path.read_text())
    config["evaluation_sets"] = {"lab": {"count": count, "seed": seed}}
    klass = PlanarClass(config, stroke, str(class_path))
    return [klass.task(m) for m in klass.members("lab")]


def say(msg: str) -> None:
    print(f"[lab_day] {msg}", flush=True)


def run_lab_day(model_dir: Path, dataset: Path, plant_file: str | None, output: Path,
                cfg: dict, class_path: Path) -> dict:
    """The day of config/lab_day.yaml; its numbers (also written to lab_day.json)."""
    t0 = time.perf_counter()
    expert = load_defaults(config_file("ilc_expert", "expert.yaml", __file__))
    server = load_defaults(config_file("tail_ilc_ff", "server.yaml", __file__))
    design = load_parameters(expert["mmpa_config"] or None)
    plant = load_parameters(plant_file) if plant_file else design
    sizes = [cfg[k] for k in ("served", "compare", "warm_cold", "until_warning",
                              "adapt_pool", "after")]
    tasks = lab_tasks(class_path, plant.stroke, sum(sizes), int(cfg["tasks_seed"]))
    cuts = np.cumsum([0, *sizes])
    served, compare, held, waiting, pool, after = (tasks[a:b] for a, b in
                                                    zip(cuts[:-1], cuts[1:], strict=True))
    say(f"{len(tasks)} new tasks; reading {dataset} (its tasks' Grams)")
    lab = Lab(load_models(model_dir).models, copy_dataset(dataset, output / "dataset"),
              plant, design, ilc_settings(expert), expert["mode"],
              ilc_manifest(expert, design), server)
    out: dict = {"config": cfg, "plant_id": plant.fingerprint}
    seed = 100_000

    for i, task in enumerate(served):                       # 1. serve, learn some, refit
        lab.serve_and_run(task, "served", seed + i)
    for i, task in enumerate(served[:cfg["learned"]]):
        lab.append(task, lab.learn(task, cfg["learn_trials"], True, seed + 1000 + 20 * i),
                   "learn")
    say(f"served {len(served)}, learned {cfg['learned']} warm-started")
    before = [lab.trial(t, lab.serve(t)[0], seed + 5000 + i) for i, t in enumerate(compare)]
    out["refit_learned"] = lab.refit()
    after_refit = [lab.trial(t, lab.serve(t)[0], seed + 5000 + i) for i, t in enumerate(compare)]
    out["grown"] = {"tasks": len(compare), "before_median_m": float(np.median(before)),
                    "after_median_m": float(np.median(after_refit))}
    say(f"refit: {out['refit_learned']['message']}")
    out["warm_cold"] = warm_and_cold(lab, held, cfg, seed + 10_000)  # 3. trials to the floor
    say(f"trials to {cfg['floor_factor']} x floor: cold {out['warm_cold']['cold_median']}, "
        f"warm {out['warm_cold']['warm_median']}")

    lab.change_plant(changed_plant(plant, cfg["change"]))   # 4. the plant changes
    until = None
    for i, task in enumerate(waiting):
        lab.serve_and_run(task, "changed", seed + 20_000 + i)
        if lab.monitor.warning:
            until = i + 1
            lab.events.append((len(lab.log), "warning"))
            break
    out["warning_after_tasks"] = until
    say(f"plant changed: warning after {until} served tasks")

    since, trials = time.time(), 0                          # 5. adapt
    lab.events.append((len(lab.log), "adapt"))
    adapt = lab.informative(pool, cfg["adapt_tasks"])
    for i, task in enumerate(adapt):
        result = lab.learn(task, cfg["adapt_trials"], True, seed + 30_000 + 20 * i)
        trials += result.trials
        lab.append(task, result, "adapt")
    out["adapt"] = {"tasks": len(adapt), "trials": trials, "refit": lab.refit(since)}
    say(f"adapted with {trials} trials: {out['adapt']['refit']['message']}")

    served_after, relearned = [], []                        # 6. serve again, against ILC
    for i, task in enumerate(after):
        served_after.append(lab.serve_and_run(task, "adapted", seed + 40_000 + i))
        relearned.append(lab.learn(task, cfg["learn_trials"], False,
                                   seed + 50_000 + 20 * i).best_peak)
    out["after"] = {"tasks": len(after), "default_median_m": float(np.median(served_after)),
                    "ilc_median_m": float(np.median(relearned))}
    out["after"]["ratio"] = out["after"]["default_median_m"] / out["after"]["ilc_median_m"]
    out["warm_cold_changed"] = warm_and_cold(lab, held[:len(held) // 2], cfg, seed + 60_000)
    out.update(log=lab.log, events=lab.events, seconds=time.perf_counter() - t0)
    (output / "lab_day.json").write_text(json.dumps(out, indent=2))
    (output / "lab_day.md").write_text(markdown(out) + "\n\n![lab day](lab_day.png)\n")
    from tail_ilc_bringup.figures import lab_day_plot
    lab_day_plot(output / "lab_day.png", lab.log, lab.events, lab.monitor.factor)
    return out


def nm(value) -> str:
    return "-" if value is None else f"{value * 1e9:.2f} nm"


def markdown(out: dict) -> str:
    """The day's numbers as the report's section (and bench/in_service.py's table)."""
    wc, wcc, grown, after = (out["warm_cold"], out["warm_cold_changed"], out["grown"],
                             out["after"])
    rows = [
        ("trials to the floor, cold / warm (median of "
         f"{len(wc['tasks'])} held-out tasks)", f"{wc['cold_median']} / {wc['warm_median']}"),
        (f"same, on the changed plant after adapting ({len(wcc['tasks'])} tasks)",
         f"{wcc['cold_median']} / {wcc['warm_median']}"),
        (f"default on {grown['tasks']} new tasks, before / after {out['config']['learned']} "
         "warm-started tasks were added", f"{nm(grown['before_median_m'])} / "
         f"{nm(grown['after_median_m'])}"),
        ("refit after they were added", out["refit_learned"]["message"]),
        ("plant changed: tasks served until the warning", str(out["warning_after_tasks"])),
        ("trials spent adapting", f"{out['adapt']['trials']} ({out['adapt']['tasks']} tasks)"),
        ("refit after adapting", out["adapt"]["refit"]["message"]),
        (f"default after adapting vs ILC re-learned on the changed plant (median of "
         f"{after['tasks']} new tasks)", f"{nm(after['default_median_m'])} vs "
         f"{nm(after['ilc_median_m'])}: {after['ratio']:.2f}x"),
    ]
    return "\n".join(["| a day in the lab | |", "|---|---|",
                      *(f"| {a} | {b} |" for a, b in rows)])


def parse_args(argv):
    p = argparse.ArgumentParser(prog="ros2 run tail_ilc_bringup lab_day", description=__doc__)
    p.add_argument("--model", required=True, help="model directory (ros2 run tail_ilc_ff train)")
    p.add_argument("--dataset", required=True,
                   help="the expert dataset directory the model was trained from")
    p.add_argument("--plant", default=None, help="the plant (a ROS params file for mmpa_sim; "
                   "default the expert's design model, mmpa_model's config/mmpa.yaml)")
    p.add_argument("--class", dest="klass", default="planar_class.yaml",
                   help="task class of trajectory_server's config/ (default planar_class.yaml)")
    p.add_argument("--config", default=None, help="default config/lab_day.yaml")
    p.add_argument("--output", default=None, help="default reports/lab_day-<UTC time>")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    cfg = yaml.safe_load(Path(args.config or config_file(
        "tail_ilc_bringup", "lab_day.yaml", __file__)).read_text())
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    output = Path(args.output or f"reports/lab_day-{stamp}")
    output.mkdir(parents=True, exist_ok=True)
    try:
        out = run_lab_day(Path(args.model), Path(args.dataset), args.plant, output, cfg,
                          config_file("trajectory_server", args.klass, __file__))
    except (OSError, ValueError, KeyError) as exc:
        print(f"lab_day: {exc}", file=sys.stderr)
        return 1
    say(f"default after adapting {out['after']['default_median_m'] * 1e9:.2f} nm vs ILC "
        f"{out['after']['ilc_median_m'] * 1e9:.2f} nm ({out['after']['ratio']:.2f}x); "
        f"{output}/lab_day.json, lab_day.png ({out['seconds']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
