"""The study end to end (preset smoke): every step through the ROS graph, the report
with its figures and numbers, the bag, and no process left behind."""
import json
import os
import subprocess

import pytest

from expert_dataset.loader import load_expert_dataset
from tail_ilc_bags.bag_reader import read_topics

pytestmark = pytest.mark.graph


def test_demo_smoke_preset_writes_the_report(tmp_path):
    env = {**os.environ, "TAIL_ILC_BAGS": str(tmp_path / "bags")}
    res = subprocess.run(["ros2", "run", "tail_ilc_bringup", "demo", "--preset", "smoke",
                          "--run", "pytest-smoke", "--lab-day"], cwd=tmp_path,
                         capture_output=True,
                         text=True, timeout=600, env=env)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    run = tmp_path / "reports" / "pytest-smoke"
    report = (run / "report.md").read_text()
    assert "Table II" in report and "| e_test |" in report
    for fig in ("figure5.png", "test_distribution.png", "ilc_convergence.png",
                "reconstruction.png", "novelty.png", "wrench_error.png", "coverage.png"):
        assert (run / fig).stat().st_size > 5000, fig
    numbers = json.loads((run / "numbers.json").read_text())
    ratios = numbers["test_ratios"]
    assert ratios["ilc"]["to_ilc"] == 1.0
    assert ratios["mass+basis_ff"]["median_m"] < ratios["mass"]["median_m"] / 5
    assert max(numbers["novelty_out_of_class"].values()) > 1.0
    # every evaluated set of the preset: the server's default beats mass feedforward in
    # the sim, and the lithographer's numbers are there beside the peak
    tracking = numbers["tracking"]
    assert set(tracking) == {"test", "sequence", "durations"}
    for key, stats in tracking.items():
        verdict = stats["default"]
        assert verdict["policy"] == "mass+basis_ff", (key, verdict)
        assert verdict["to_mass"] < 0.2, (key, verdict)
        row = stats["policies"]["mass+basis_ff"]
        assert 0 < row["ma_median_m"] <= row["true_median_m"] and row["msd_median_m"] > 0
        assert row["ma_z_median_m"] > 0 and row["msd_rz_median_m"] > 0   # focus, overlay
        assert {"ma_to_ilc", "msd_to_ilc"} <= set(verdict)
    # 40 training tasks: the field is learned where they went, not to the study's level
    assert numbers["wrench_error"]["E_xx"]["rms_residual"] < \
        0.8 * numbers["wrench_error"]["E_xx"]["rms_true"]
    assert "(d) step-and-scan sequences" in report and "| MA [nm] |" in report
    assert "| MA z [nm] |" in report and "## The error budget per effect" in report
    assert "| mass feedforward, coil tolerances alone |" in report
    assert numbers["quality"]["to_expert"] > 0
    assert "What the paper's e values measure" in report and "plant: " in report
    # --lab-day: the day's section, its plot, and a warning once the plant changed
    assert "## A day in the lab" in report and "trials spent adapting" in report
    assert (run / "lab_day" / "lab_day.png").stat().st_size > 5000
    day = json.loads((run / "lab_day" / "lab_day.json").read_text())
    assert day["warning_after_tasks"] is not None and day["adapt"]["trials"] <= 4 * 3
    assert day["adapt"]["refit"]["accepted"], day["adapt"]["refit"]["message"]
    bags = tmp_path / "bags" / "pytest-smoke"
    served = read_topics(bags / "tail_ilc_ff")["/tail_ilc_ff/served"].count
    assert served >= 4 * 8  # every test task: the default and 7 applied policies
    # The graph's recorder may miss the first answers (discovery); the server's own bag
    # may not.
    assert 0.8 * served <= read_topics(bags / "graph")["/tail_ilc_ff/served"].count <= served
    # The models were trained from the expert run's bag, which holds the whole dataset.
    for axis in ("x", "y"):
        config = json.loads((run / "model" / axis / "model.json").read_text())["config"]
        assert str(bags / "expert-train") in config["dataset"].split(",")
        assert config["dataset_ids"] == len(load_expert_dataset(run / "datasets" / "train").ids)
        assert config["axis"] == axis
        # the preset's early stopping reached train: TAIL-ILC watched its held-out loss
        # and ran no more than 30 epochs, its kept epoch among them
        tail = json.loads((run / "model" / axis / "metrics.json").read_text())[
            "students"]["tail_ilc"]
        assert 0 <= tail["best_epoch"] < tail["epochs_run"] <= 30, tail
        assert tail["stopped_early"] == (tail["epochs_run"] < 30), tail
    for name in ("train", "test", "sequence", "durations"):
        data = load_expert_dataset(run / "datasets" / name)
        topics = read_topics(bags / f"expert-{name}")
        assert topics["/ilc_expert/dataset"].count == len(data.records)
        assert topics["/ilc_expert/trial_metrics"].count == sum(r.trials for r in data.records)
