"""Faults of data and names: a bag dataset holding two different records of one task is
refused (a forged record published later does not replace the learned one); a node
started under a name another node has says so, in its log and its diagnostics."""
from __future__ import annotations

import copy
import subprocess
import sys
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from ros_testing import spin_until

from expert_dataset.bag import DATASET_TOPIC, expert_dataset_from_bag, record_message
from expert_dataset.loader import load_expert_dataset
from tail_ilc_bags.run_bag import RunBag
from tail_ilc_common.conversions import to_float64_array, trajectory_to_msg
from tail_ilc_msgs.msg import AxisResult, TrialResult

MANIFEST = {"set": "train", "mode": "correction", "q_cutoff_hz": 300.0, "q_order": 4,
            "learning_gain": 1.0, "max_trials": 8, "tolerance": 1e-10}


def bag_of(path, records) -> None:
    bag = RunBag(path)
    for record in records:
        refs = [trajectory_to_msg(record.references[a]) for a in record.axes]
        best = TrialResult(axes=[AxisResult(axis=a, feedback=to_float64_array(
            np.zeros(record.n_samples))) for a in record.axes])
        bag.write("/" + DATASET_TOPIC, record_message(record, refs, best, MANIFEST))
    bag.close()


def test_a_bag_with_two_different_records_of_one_task_is_refused(small_datasets, tmp_path):
    first, second = load_expert_dataset(small_datasets[0]).records[:2]
    forged = copy.deepcopy(first)
    forged.learned["x"] = forged.learned["x"] + 1.0
    bag_of(tmp_path / "forged", [first, second, forged])
    with pytest.raises(ValueError, match=f"two different records of task '{first.id}'"):
        expert_dataset_from_bag(tmp_path / "forged")
    bag_of(tmp_path / "twice", [first, second, copy.deepcopy(first)])   # the same, twice
    data = expert_dataset_from_bag(tmp_path / "twice")
    assert data.ids == sorted([first.id, second.id])
    assert np.array_equal(data.subset([first.id]).records[0].learned["x"], first.learned["x"])


def test_a_second_node_under_a_taken_name_is_reported(ros2_run, ros_node):
    first = ros2_run("trajectory_server", "server", "--ros-args", "-p",
                     "publish_setpoints:=false")
    assert spin_until(ros_node, lambda: "serving" in first.output(), 60), first.output()
    second = ros2_run("trajectory_server", "server", "--ros-args", "-p",
                      "publish_setpoints:=false")
    needle = "2 nodes answer as /trajectory_server"
    assert spin_until(ros_node, lambda: needle in first.output() and needle in
                      second.output(), 60), first.output() + second.output()
    seen = []
    sub = ros_node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: seen.extend(
        s for s in m.status if s.name == "/trajectory_server"), 10)
    assert spin_until(ros_node, lambda: any(s.level == DiagnosticStatus.ERROR for s in seen),
                      10)
    ros_node.destroy_subscription(sub)
    assert second.stop() == 0
    assert spin_until(ros_node, lambda: "the node's name is its own again" in
                      first.output(), 30), first.output()


def test_a_metadata_yaml_that_does_not_describe_the_bag_is_refused(small_datasets, tmp_path):
    import shutil

    import yaml

    from tail_ilc_bags.bag_reader import CorruptBag, bag_files, read_topics
    record = load_expert_dataset(small_datasets[0]).records[0]
    bag_of(tmp_path / "good", [record])
    assert read_topics(tmp_path / "good")["/" + DATASET_TOPIC].count == 1
    meta = yaml.safe_load((tmp_path / "good" / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    name = info["relative_file_paths"][0]

    def tampered(label, paths, extra_file=False):
        bag = tmp_path / label
        shutil.copytree(tmp_path / "good", bag)
        info["relative_file_paths"] = paths
        (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
        if extra_file:
            shutil.copy(bag / name, bag / "other_0.mcap")
        return bag

    for bag, needle in [(tampered("twice", [name, name]), f"lists {name!r} twice"),
                        (tampered("empty", []), "lists 0 files; not listed: " + name),
                        (tampered("missing", [name, "gone_1.mcap"]), "'gone_1.mcap', which "
                                                                    "is not in the bag"),
                        (tampered("short", [name], extra_file=True), "not listed: other_0")]:
        with pytest.raises(CorruptBag, match=needle):
            bag_files(bag)
        info_cmd = subprocess.run(["ros2", "run", "tail_ilc_bags", "info", str(bag)],
                                  capture_output=True, text=True, timeout=60)
        assert info_cmd.returncode != 0 and "metadata.yaml" in info_cmd.stderr, \
            info_cmd.stdout + info_cmd.stderr
        assert "Traceback" not in info_cmd.stderr


def test_the_recorder_records_the_projects_type_of_a_name_an_outsider_shares(
        ros2_run, ros_node, ros_domain_id, tmp_path):
    import rclpy
    from ros_testing import new_context
    from rosbags.highlevel import AnyReader
    from std_msgs.msg import String

    from tail_ilc_msgs.msg import FeedforwardServed
    topic = "/tail_ilc_ff/served"
    context = new_context(ros_domain_id)          # another participant: the outsider
    stranger = rclpy.create_node("outsider", context=context)
    outsider = stranger.create_publisher(String, topic, 10)
    ours = ros_node.create_publisher(FeedforwardServed, topic, 10)
    assert spin_until(ros_node, lambda: len(dict(ros_node.get_topic_names_and_types()).get(
        topic, [])) == 2, 30)  # both publishers are in the graph before the recorder starts
    recorder = ros2_run("tail_ilc_bags", "record", "-o", str(tmp_path / "bag"), topic)
    assert spin_until(ros_node, lambda: "recording /tail_ilc_ff/served" in recorder.output(),
                      60), recorder.output()
    assert spin_until(ros_node, lambda: ours.get_subscription_count() > 0, 30)
    for i in range(100):
        ours.publish(FeedforwardServed(trajectory_id=f"t{i}"))
        outsider.publish(String(data="noise"))
    spin_until(ros_node, lambda: False, 1.0)
    stranger.destroy_node()
    rclpy.try_shutdown(context=context)
    assert recorder.stop() == 0
    assert "recording tail_ilc_msgs/msg/FeedforwardServed, not std_msgs/msg/String" in \
        recorder.output()
    with AnyReader([tmp_path / "bag"]) as reader:
        kinds = {c.msgtype for c in reader.connections}
        count = sum(1 for _ in reader.messages())
    assert kinds == {"tail_ilc_msgs/msg/FeedforwardServed"} and count == 100


FAILING_FLUSH = """
import errno, sys
from tail_ilc_bags.bag_writer import BagWriter
from tail_ilc_bags.recorder import main
real, calls = BagWriter.flush, [0]
def flush(self):
    calls[0] += 1
    if calls[0] > 2:      # the file has reached the file-size limit (or the disk is full)
        raise OSError(errno.EFBIG, "File too large")
    real(self)
BagWriter.flush = flush
sys.exit(main(["record", "-o", {out!r}, "--flush-period", "0.2", "/big_signals"]))
"""


def test_the_recorder_stops_cleanly_when_a_flush_fails(ros_node, tmp_path):
    import os

    from tail_ilc_msgs.msg import FeedforwardSignal
    publisher = ros_node.create_publisher(FeedforwardSignal, "/big_signals", 10)
    recorder = subprocess.Popen([sys.executable, "-c", FAILING_FLUSH.format(
        out=str(tmp_path / "bag"))], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, env=os.environ)
    try:
        assert spin_until(ros_node, lambda: publisher.get_subscription_count() > 0, 60)
        deadline = time.monotonic() + 30
        while recorder.poll() is None and time.monotonic() < deadline:  # each one flushed
            publisher.publish(FeedforwardSignal(force=[0.5] * 1000))
            spin_until(ros_node, lambda: recorder.poll() is not None, 0.3)
    finally:
        if recorder.poll() is None:
            recorder.send_signal(2)
            recorder.wait(15)
    out, code = recorder.stdout.read(), recorder.returncode
    assert code == 3 and "cannot write to" in out and "Traceback" not in out, out


def test_train_takes_the_parts_of_one_dataset_and_refuses_parts_that_differ(
        small_datasets, tmp_path):
    import json

    from expert_dataset.dataset import ExpertDatasetWriter, merge_datasets
    from tail_ilc_ff.training.train_cli import main as train_main
    data = load_expert_dataset(small_datasets[0])
    parts = []
    for name, records in (("a", data.records[:30]), ("b", data.records[20:])):  # 10 in both
        writer = ExpertDatasetWriter(tmp_path / name, data.manifest)
        for record in records:
            writer.write(record)
        parts.append(tmp_path / name)
    code = train_main(["--dataset", str(parts[0]), "--dataset", str(parts[1]), "--output",
                       str(tmp_path / "model"), "--students", "basis_ff", "--no-progress"])
    assert code == 0
    config = json.loads((tmp_path / "model" / "x" / "model.json").read_text())["config"]
    assert config["dataset_ids"] == len(data.records)
    a, b = (load_expert_dataset(p) for p in parts)
    b.records[0] = copy.deepcopy(b.records[0])
    b.records[0].learned["x"] = b.records[0].learned["x"] * 1.5     # task 20, changed
    with pytest.raises(ValueError, match="two different records of task"):
        merge_datasets(a, b)
    b.manifest = {**b.manifest, "q_cutoff_hz": 200.0}
    with pytest.raises(ValueError, match="made with other settings"):
        merge_datasets(a, b)


def test_a_tampered_dataset_is_refused_in_one_line_naming_the_file(small_datasets, tmp_path,
                                                                   capsys):
    import json
    import shutil

    def tampered(label, change=None, manifest=None):
        """A copy of the dataset with its manifest replaced, or the arrays and meta of
        its first record changed by ``change(arrays, meta)`` (as a hostile writer would)."""
        root = tmp_path / label
        shutil.copytree(small_datasets[0], root)
        if manifest is not None:
            (root / "manifest.json").write_text(json.dumps(manifest))
        if change is not None:
            first = sorted((root / "trajectories").glob("*.npz"))[0]
            with np.load(first) as data:
                arrays = {k: data[k].copy() for k in data.files}
            meta = json.loads(bytes(arrays["meta"]).decode())
            change(arrays, meta)
            arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
            np.savez(first, **arrays)
        return root

    good = json.loads((small_datasets[0] / "manifest.json").read_text())
    cases = [
        (tampered("bogus_mode", manifest={**good, "mode": "bogus"}), "mode 'bogus'"),
        (tampered("a_list", manifest=[good]), "a manifest is a JSON object, not list"),
        (tampered("no_mode", manifest={k: v for k, v in good.items() if k != "mode"}),
         "mode None"),
        (tampered("nan_cert", lambda a, m: m["certificates"].update(x=float("nan"))),
         "certificates"),
        (tampered("2d_history", lambda a, m: a.update(peak_history=a["peak_history"][:, None])),
         "peak_history must be a 1-D array"),
        (tampered("renamed", lambda a, m: m.update(id="someone-else")),
         "holds task 'someone-else'"),
        (tampered("bool_learned", lambda a, m: a.update(learned_x=a["learned_x"] > 0)),
         "x learned has shape .* dtype bool"),
        (tampered("f32_position", lambda a, m: a.update(
            ref_x_position=a["ref_x_position"].astype(np.float32))),
         "x position has shape .* dtype float32, the task .* float64 samples"),
        (tampered("str_position", lambda a, m: a.update(
            ref_x_position=a["ref_x_position"].astype(str))), "x position .* dtype <U"),
        (tampered("complex_error", lambda a, m: a.update(error_x=a["error_x"] + 0j)),
         "x error .* dtype complex128"),
        (tampered("short_velocity", lambda a, m: a.update(
            ref_x_velocity=a["ref_x_velocity"][:-5])), "x velocity has shape"),
        (tampered("pickled", lambda a, m: a.update(learned_x=np.array([None], dtype=object))),
         "Object arrays cannot be loaded"),
        (tampered("profile_abc", lambda a, m: m["references"][0].update(profile="abc")),
         "not a record of an expert dataset"),
        (tampered("sample_time_fast", lambda a, m: m["references"][0].update(
            sample_time="fast")), "could not convert string to float: 'fast'"),
        (tampered("axis_q", lambda a, m: m["references"][0].update(axis="q")),
         "not a record of an expert dataset"),
    ]
    from tail_ilc_ff.training.train_cli import main as train_main
    for i, (root, needle) in enumerate(cases):
        with pytest.raises(ValueError, match=needle):
            load_expert_dataset(root)
        argv = ["--dataset", str(root), "--students", "basis_ff", "--no-progress",
                "--output", str(tmp_path / "never")]
        if i == 0:  # the command itself once; train's main in this process for the rest
            res = subprocess.run(["ros2", "run", "tail_ilc_ff", "train", *argv],
                                 capture_output=True, text=True, timeout=120)
            code, err = res.returncode, res.stderr
        else:
            capsys.readouterr()
            code, err = train_main(argv), capsys.readouterr().err
        assert code == 2 and "Traceback" not in err, err
        assert err.strip().startswith("train: error:") and str(root) in err
        own = [line for line in err.strip().splitlines() if not line.startswith("[ros2run]")]
        assert len(own) == 1, err
        assert not (tmp_path / "never").exists()


def test_a_bag_whose_record_does_not_decode_is_refused_in_one_line(small_datasets, tmp_path):
    """A garbage ExpertRecord message (cut short, or lengths overwritten) in a bag read as
    a dataset: train says which bag, in one line, and writes nothing."""
    from rclpy.serialization import serialize_message

    from tail_ilc_bags.bag_writer import BagWriter
    record = load_expert_dataset(small_datasets[0]).records[0]
    refs = [trajectory_to_msg(record.references[a]) for a in record.axes]
    best = TrialResult(axes=[AxisResult(axis=a, feedback=to_float64_array(
        np.zeros(record.n_samples))) for a in record.axes])
    raw = serialize_message(record_message(record, refs, best, MANIFEST))
    garbage = {"cut": raw[:len(raw) // 2], "lengths": raw[:60] + b"\xff" * 8 + raw[68:]}
    for label, data in garbage.items():
        bag = BagWriter(tmp_path / label)
        bag.add_topic("/" + DATASET_TOPIC, "tail_ilc_msgs/msg/ExpertRecord")
        bag.write("/" + DATASET_TOPIC, data, 1)
        bag.close()
        with pytest.raises(ValueError, match="does not decode as this ExpertRecord"):
            expert_dataset_from_bag(tmp_path / label)
        res = subprocess.run(["ros2", "run", "tail_ilc_ff", "train", "--dataset",
                              str(tmp_path / label), "--students", "basis_ff", "--no-progress",
                              "--output", str(tmp_path / "never")], capture_output=True,
                             text=True, timeout=120)
        assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
        assert res.stderr.strip().startswith("train: error:") and label in res.stderr
        assert not (tmp_path / "never").exists()
