"""Recording is part of every run: build_dataset's bag is the dataset (read back by the
project and by rosbags), it survives SIGINT (closed) and SIGKILL (complete chunks), and
the feedforward server records every request it answers."""
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from expert_dataset.loader import load_expert_dataset
from tail_ilc_bags.bag_reader import read_topics
from tail_ilc_common.node_process import NodeProcess

BUILD = ["ros2", "run", "ilc_expert", "build_dataset", "--no-progress", "--set", "train"]


def assert_same_dataset(a, b):
    assert a.ids == b.ids
    for ra, rb in zip(a.records, b.records, strict=True):
        assert ra.axes == rb.axes == ["x", "y"], ra.id
        for axis in ra.axes:
            for name in ("learned", "applied", "error"):
                assert np.array_equal(getattr(ra, name)[axis], getattr(rb, name)[axis]), \
                    (ra.id, axis, name)
            for name, values in ra.signals(axis).items():
                assert np.array_equal(values, rb.signals(axis)[name]), (ra.id, axis, name)
            assert np.array_equal(ra.references[axis].windows(), rb.references[axis].windows())
            assert np.array_equal(ra.axis_history(axis), rb.axis_history(axis))
        assert np.array_equal(ra.peak_history, rb.peak_history), ra.id
        assert (ra.trials, ra.best_trial, ra.converged, ra.certificates) == \
            (rb.trials, rb.best_trial, rb.converged, rb.certificates)
    assert {k: a.manifest[k] for k in ("set", "mode", "q_cutoff_hz", "tolerance")} == \
        {k: b.manifest[k] for k in ("set", "mode", "q_cutoff_hz", "tolerance")}


def rosbags_messages(bag: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return out


def wait_for_records(directory: Path, n: int, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if len(list((directory / "trajectories").glob("*.npz"))) >= n:
            return
        time.sleep(0.05)
    raise AssertionError(f"fewer than {n} trajectories learned in {timeout} s")


@pytest.fixture
def graph(ros2_run):
    ros2_run("trajectory_server", "server", "--ros-args", "-p", "publish_setpoints:=false")
    ros2_run("mmpa_sim", "sim")


def test_the_bag_of_a_build_is_the_dataset(graph, tmp_path):
    bag = tmp_path / "bag"
    res = subprocess.run([*BUILD, "--count", "5", "--output", str(tmp_path / "ds"),
                          "--record", str(bag), "--record-trials"],
                         capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stdout + res.stderr
    data = load_expert_dataset(tmp_path / "ds")
    recorded = load_expert_dataset(bag)
    assert_same_dataset(data, recorded)
    assert recorded.manifest["source"] == f"bag {bag}"
    # An independent reader (rosbags) deserializes every message of the bag.
    msgs = rosbags_messages(bag)
    trials = sum(r.trials for r in data.records)
    assert len(msgs["/ilc_expert/dataset"]) == 5
    assert len(msgs["/ilc_expert/trial_metrics"]) == len(msgs["/ilc_expert/trials"]) == trials
    first = msgs["/ilc_expert/dataset"][0]
    assert first.id == "train-0000" and [r.axis for r in first.references] == ["x", "y"]
    assert [a.axis for a in first.axes] == ["x", "y"] and len(first.axes[1].learned) == 20833
    metrics = [m for m in msgs["/ilc_expert/trial_metrics"] if m.trajectory_id == "train-0000"]
    history = data.records[0].peak_history
    assert np.allclose([max(m.peak_error_constant_velocity) for m in metrics], history)
    assert all(m.sim == "/mmpa_sim/run_trial" for m in metrics)
    # Without --record-trials the bag holds every trial's metrics and no signals.
    res = subprocess.run([*BUILD, "--count", "5", "--output", str(tmp_path / "ds2"),
                          "--record", str(tmp_path / "bag2")],
                         capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stdout + res.stderr
    topics = read_topics(tmp_path / "bag2")
    assert set(topics) == {"/ilc_expert/dataset", "/ilc_expert/trial_metrics"}
    size = sum(f.stat().st_size for f in (tmp_path / "bag2").glob("*.mcap"))
    assert size / 5 < 1e9 / 660, f"{size / 5 / 1e6:.2f} MB per task"  # the class < 1 GB
    res = subprocess.run([*BUILD, "--count", "2", "--output", str(tmp_path / "ds3"),
                          "--no-record"], capture_output=True, text=True, timeout=240,
                         env={**os.environ, "TAIL_ILC_BAGS": str(tmp_path / "none")})
    assert res.returncode == 0 and not (tmp_path / "none").exists(), res.stdout


@pytest.mark.parametrize("crash", [False, True], ids=["sigint", "sigkill"])
def test_an_interrupted_build_keeps_its_bag(graph, tmp_path, crash):
    out, bag = tmp_path / "ds", tmp_path / "bag"
    proc = NodeProcess("ilc_expert", "build_dataset", [*BUILD[4:], "--count", "40", "--output",
                                                       str(out), "--record", str(bag)],
                       tmp_path / "build.log")
    wait_for_records(out, 3)
    time.sleep(1.5)  # past the bag's flush period
    if crash:
        proc.kill_node()  # SIGKILL: no summary, no metadata.yaml
    else:
        assert proc.stop(signal.SIGINT) == 130, proc.output()
    data = load_expert_dataset(out)
    assert 3 <= len(data.records) < 40
    recorded = load_expert_dataset(bag)
    if not crash:
        assert (bag / "metadata.yaml").exists() and "rerun to resume" in proc.output()
        assert_same_dataset(data, recorded)
    else:  # the complete chunks are recovered: what was flushed before the kill
        assert not (bag / "metadata.yaml").exists()
        assert 3 <= len(recorded.records) <= len(data.records)
        assert_same_dataset(data.subset(recorded.ids), recorded)


def test_default_bags_of_runs_started_in_the_same_second_do_not_collide(tmp_path,
                                                                        monkeypatch):
    from tail_ilc_bags.run_bag import RunBag, default_bag_dir
    monkeypatch.setenv("TAIL_ILC_BAGS", str(tmp_path))
    first = RunBag(default_bag_dir("tail_ilc_ff"))
    second = RunBag(default_bag_dir("tail_ilc_ff"))
    assert first.directory != second.directory
    assert first.directory.parent == second.directory.parent == tmp_path
    for bag in (first, second):
        assert (bag.close() / "metadata.yaml").exists()
