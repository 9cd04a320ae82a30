"""``ros2 run tail_ilc_ff request`` as a user runs it, against the real nodes: no policy
named gives the whole feedforward training measured best, for a move of another length
from an offset start, for a planar task (x and y at once, each its own profile and
start: one request, one feedforward per axis, one trial) and for a sequence."""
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
            re.findall(r"trial \((\w+)\): peak error in the scan windows (\S+) m", out)}


def test_default_request_of_any_length_a_planar_task_and_a_sequence(graph, tmp_path):
    out = request("--displacement", "0.22", "--max-velocity", "0.33", "--start", "-0.1",
                  "--run")
    assert "feedforward mass+basis_ff (x)" in out and "from -0.1 to 0.12 m" in out, out
    default = peaks(out)["x"]
    mass = peaks(request("--displacement", "0.22", "--max-velocity", "0.33", "--start", "-0.1",
                         "--run", "--policy", "mass"))["x"]
    assert default < mass / 5, (default, mass)      # a model of 48 tasks of the stage
    # faster than anything trained: served, flagged as unlike the class
    fast = request("--displacement", "0.4", "--max-velocity", "1.6", "--max-acceleration", "30",
                   "--max-jerk", "3000", "--max-snap", "3e5", "--start", "-0.2", "--run")
    assert "OUT OF distribution" in fast, fast
    # x and y at once, from an offset start, each its own profile
    csv = tmp_path / "planar.csv"
    planar = request("--axis", "x,y", "--displacement", "0.18,-0.12", "--max-velocity",
                     "0.25,0.4", "--start", "-0.05,0.1", "--start-time", "0.1,0.25", "--run",
                     "--csv", str(csv))
    assert "feedforward mass+basis_ff (x)" in planar and "(y): peak" in planar, planar
    both = peaks(planar)
    assert set(both) == {"x", "y"} and max(both.values()) < mass / 5, planar
    header = csv.read_text().splitlines()[0]
    assert header == ("time_s,position_x_m,feedforward_x_N,error_x_m,position_y_m,"
                      "feedforward_y_N,error_y_m")
    # step-and-scan-like: x back and forth three times, y held at an offset
    seq = request("--axis", "x,y", "--sequence", "3", "--displacement", "0.15,0", "--start",
                  "-0.1,0.05", "--dwell", "0.08", "--run")
    assert seq.count("-") and "scan windows" in seq
    assert max(peaks(seq).values()) < mass / 5, seq
    # one value per axis, or one for all: anything else is a usage error naming the option
    res = subprocess.run(["ros2", "run", "tail_ilc_ff", "request", "--axis", "x,y",
                          "--start", "0,0.1,0.2"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "--start: 3 values for 2 axes" in res.stderr


def test_the_graph_in_a_namespace(ros2_run, ros_node, small_model, tmp_path):
    """Every node and the request CLI under /stage1: the clients' relative names resolve
    there (no absolute /mmpa_sim/... left), the server records its topics under their
    resolved names, and a parameter file in the shipped layout (/**) reaches a renamed
    node."""
    from rosbags.highlevel import AnyReader

    from tail_ilc_msgs.srv import GetFeedforward
    ns = ["--ros-args", "-r", "__ns:=/stage1"]
    bag = tmp_path / "ff_ns"
    params = tmp_path / "sim.yaml"
    params.write_text('"/**":\n  ros__parameters:\n    max_samples: 123456\n')
    procs = [ros2_run("trajectory_server", "server", *ns),
             ros2_run("mmpa_sim", "sim", *ns, "-r", "__node:=sim_b", "--params-file",
                      str(params), "-r", "sim_b/run_trial:=mmpa_sim/run_trial"),
             ros2_run("tail_ilc_ff", "server", *ns, "-p", f"model:={small_model}", "-p",
                      f"record_dir:={bag}")]
    client = ros_node.create_client(GetFeedforward, "/stage1/tail_ilc_ff/get_feedforward")
    assert client.wait_for_service(timeout_sec=60), [p.output() for p in procs]
    from ros_testing import spin_until
    assert spin_until(ros_node, lambda: "/stage1/mmpa_sim/run_trial" in dict(
        ros_node.get_service_names_and_types()), 30)
    out = request("--displacement", "0.2", "--run", *ns)
    assert "feedforward mass+basis_ff (x)" in out and peaks(out)["x"] < 5e-8, out
    long = request("--displacement", "0.2", "--duration", "14", *ns)  # 116666 samples
    assert "116666 samples" in long
    res = subprocess.run(["ros2", "run", "tail_ilc_ff", "request", "--displacement", "0.2",
                          "--duration", "15", "--run", *ns], capture_output=True, text=True,
                         timeout=120)
    # the renamed sim read max_samples from the /** file: 125000 samples are refused
    assert res.returncode == 2 and "max_samples = 123456" in res.stderr, res.stderr
    assert procs[2].stop() == 0
    with AnyReader([bag]) as reader:
        assert {c.topic for c in reader.connections} == {"/stage1/tail_ilc_ff/served"}
