"""``ros2 run tail_ilc_ff request`` as a user runs it, against the real nodes: no policy
named gives the whole feedforward training measured best, for a move of another length
in x, and for a diagonal move in x and y at once (one feedforward per axis, one trial)."""
import re
import subprocess

import pytest


@pytest.fixture
def graph(ros2_run, ros_node, small_model):
    from tail_ilc_msgs.srv import GenerateTrajectory, GetFeedforward, RunTrial
    procs = [ros2_run("trajectory_server", "server"), ros2_run("mmpa_sim", "sim"),
             ros2_run("tail_ilc_ff", "server", "--ros-args", "-p", f"model:={small_model}")]
    for srv, name in ((GenerateTrajectory, "/trajectory_server/generate"),
                      (RunTrial, "/mmpa_sim/run_trial"),
                      (GetFeedforward, "/tail_ilc_ff/get_feedforward")):
        client = ros_node.create_client(srv, name)
        assert client.wait_for_service(timeout_sec=60), [p.output() for p in procs]
    return procs


def request(*args):
    res = subprocess.run(["ros2", "run", "tail_ilc_ff", "request", *args],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    return res.stdout


def peaks(out: str) -> dict[str, float]:
    return {axis: float(value) for axis, value in
            re.findall(r"trial \((\w+)\): peak error in the scan window (\S+) m", out)}


def test_default_request_of_any_length_and_a_diagonal_move(graph, tmp_path):
    out = request("--displacement", "0.22", "--max-velocity", "0.33", "--run")
    assert "feedforward mass+basis_ff (x)" in out, out
    default = peaks(out)["x"]
    mass = peaks(request("--displacement", "0.22", "--max-velocity", "0.33", "--run",
                         "--policy", "mass"))["x"]
    assert default < mass / 50, (default, mass)
    # a 0.8 m move: longer than any trained trial; served, flagged as unlike the class
    far = request("--displacement", "0.8", "--max-velocity", "0.3", "--run")
    assert "OUT OF distribution" in far and peaks(far)["x"] < 1e-8, far
    # x and y at once
    csv = tmp_path / "diag.csv"
    diag = request("--displacement", "0.18", "--max-velocity", "0.25", "--axis", "x,y",
                   "--run", "--csv", str(csv))
    assert "feedforward mass+basis_ff (x)" in diag and "feedforward mass+basis_ff (y)" in diag
    both = peaks(diag)
    assert set(both) == {"x", "y"} and max(both.values()) < mass / 50, diag
    header = csv.read_text().splitlines()[0]
    assert header == ("time_s,position_x_m,feedforward_x_N,error_x_m,position_y_m,"
                      "feedforward_y_N,error_y_m")
