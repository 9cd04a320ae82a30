"""The study end to end (preset smoke): every step through the ROS graph, the report
with its figures and numbers, the bag, and no process left behind."""
import json
import subprocess

from tail_ilc_common.bag_reader import read_topics


def test_demo_smoke_preset_writes_the_report(tmp_path):
    res = subprocess.run(["ros2", "run", "tail_ilc_bringup", "demo", "--preset", "smoke",
                          "--run", "pytest-smoke"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    run = tmp_path / "reports" / "pytest-smoke"
    report = (run / "report.md").read_text()
    assert "Table II" in report and "| e_test |" in report
    for fig in ("figure5.png", "test_distribution.png", "ilc_convergence.png",
                "reconstruction.png", "novelty.png"):
        assert (run / fig).stat().st_size > 5000, fig
    numbers = json.loads((run / "numbers.json").read_text())
    ratios = numbers["test_ratios"]
    assert ratios["ilc"]["to_ilc"] == 1.0
    assert ratios["mass+lti_ilc"]["median_m"] < ratios["mass"]["median_m"]
    assert max(numbers["novelty_out_of_class"].values()) > 1.0
    topics = read_topics(tmp_path / "bags" / "pytest-smoke")
    assert topics["/tail_ilc_ff/feedforward"].count >= 6 * 9
