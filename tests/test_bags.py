"""Recording, recovery and replay of rosbag2-compatible MCAP bags over real DDS, read
back with independent readers (rosbags' AnyReader, the mcap library)."""
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_testing import spin_until
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import String

from tail_ilc_common.conversions import to_float64_array
from tail_ilc_common.ros2msg import type_hash
from tail_ilc_msgs.msg import AxisResult, FeedforwardSignal, TrialResult

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def typestore_with_ours():
    """Jazzy's typestore plus tail_ilc_msgs, from the definitions stored in a bag."""
    return TYPESTORE


def wait_recording(proc, topics, timeout=20):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        out = proc.output()
        if all(f"recording {t} " in out for t in topics):
            return
        time.sleep(0.1)
    raise AssertionError("recorder did not subscribe:\n" + proc.output())


def trial(i):
    return TrialResult(trajectory_id=f"t{i}", trial=i, policy="mass", axes=[AxisResult(
        axis="x", error=to_float64_array(np.arange(20833) * 1e-12 * (i + 1)),
        peak_error=float(i))])


def test_record_a_live_graph_and_read_it_back_independently(ros2_run, ros_node, tmp_path):
    bag = tmp_path / "live"
    rec = ros2_run("tail_ilc_bringup", "record", "-o", str(bag), "/chatter", "/trials",
                   "/ff", "/late")
    pubs = {"/chatter": ros_node.create_publisher(String, "/chatter", QOS),
            "/trials": ros_node.create_publisher(TrialResult, "/trials", QOS),
            "/ff": ros_node.create_publisher(FeedforwardSignal, "/ff", QOS)}
    wait_recording(rec, pubs)
    assert spin_until(ros_node, lambda: all(p.get_subscription_count() for p in pubs.values()))
    for i in range(12):
        pubs["/chatter"].publish(String(data=f"hello {i}"))
        pubs["/trials"].publish(trial(i))
        pubs["/ff"].publish(FeedforwardSignal(trajectory_id=f"t{i}", axis="x",
                                              force=to_float64_array(np.full(100, i * 0.5))))
        spin_until(ros_node, lambda: False, 0.02)
    late = ros_node.create_publisher(String, "/late", QOS)  # a topic that appears later
    wait_recording(rec, ["/late"])
    assert spin_until(ros_node, lambda: late.get_subscription_count() > 0)
    late.publish(String(data="late"))
    spin_until(ros_node, lambda: False, 1.0)
    assert rec.stop() == 0, rec.output()

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    for key in ("version", "storage_identifier", "duration", "starting_time", "message_count",
                "topics_with_message_count", "compression_format", "compression_mode",
                "relative_file_paths", "files", "custom_data", "ros_distro"):
        assert key in meta, key
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == 37 and meta["files"][0]["path"] == "live_0.mcap"
    topic_meta = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert topic_meta["/trials"]["message_count"] == 12
    assert isinstance(topic_meta["/trials"]["topic_metadata"]["offered_qos_profiles"], list)
    assert topic_meta["/trials"]["topic_metadata"]["type_description_hash"] == \
        type_hash("tail_ilc_msgs/msg/TrialResult")

    with open(bag / "live_0.mcap", "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert {c.topic for c in summary.channels.values()} == {"/chatter", "/trials", "/ff",
                                                                "/late"}
        assert {s.name for s in summary.schemas.values()} == {
            "std_msgs/msg/String", "tail_ilc_msgs/msg/TrialResult",
            "tail_ilc_msgs/msg/FeedforwardSignal"}
        assert summary.statistics.message_count == 37 and summary.chunk_indexes
        assert all(c.compression == "zstd" for c in summary.chunk_indexes)
        assert all(c.metadata["topic_type_hash"].startswith("RIHS01_")
                   for c in summary.channels.values())
        assert [m.name for m in reader.iter_metadata()] == ["rosbag2"]

    with AnyReader([bag], default_typestore=TYPESTORE) as rd:
        got = {}
        for conn, _, raw in rd.messages():
            got.setdefault(conn.topic, []).append(rd.deserialize(raw, conn.msgtype))
    assert [m.data for m in got["/chatter"]] == [f"hello {i}" for i in range(12)]
    assert [m.data for m in got["/late"]] == ["late"]
    for i, m in enumerate(got["/trials"]):
        assert m.trajectory_id == f"t{i}" and m.trial == i and m.axes[0].peak_error == i
        assert np.array_equal(m.axes[0].error, np.arange(20833) * 1e-12 * (i + 1))
    assert [float(m.force[0]) for m in got["/ff"]] == [i * 0.5 for i in range(12)]


def test_sigkill_leaves_recoverable_chunks(ros2_run, ros_node, tmp_path):
    bag = tmp_path / "killed"
    rec = ros2_run("tail_ilc_bringup", "record", "-o", str(bag), "/trials",
                   "--flush-period", "0.2")
    pub = ros_node.create_publisher(TrialResult, "/trials", QOS)
    wait_recording(rec, ["/trials"])
    assert spin_until(ros_node, lambda: pub.get_subscription_count() > 0)
    for i in range(10):
        pub.publish(trial(i))
        spin_until(ros_node, lambda: False, 0.05)
    spin_until(ros_node, lambda: False, 1.0)  # > flush period: everything is on disk
    os.kill(rec.node_pid(), signal.SIGKILL)
    rec.proc.wait(10)
    assert not (bag / "metadata.yaml").exists()
    recovered = []
    with open(bag / "killed_0.mcap", "rb") as stream:
        try:  # a streaming reader gets every complete chunk, then hits the cut end
            for _, _, message in NonSeekingReader(stream).iter_messages(
                    log_time_order=False):
                recovered.append(message)
        except EndOfFile:
            pass
    assert len(recovered) == 10
    from tail_ilc_common.bag_reader import read_messages
    assert [m.topic for m in read_messages(bag / "killed_0.mcap")] == ["/trials"] * 10


def write_timed_bag(path: Path, n=20, period_ns=50_000_000):
    """A bag written by rosbags (not by the project): std_msgs/String every 50 ms."""
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/played", "std_msgs/msg/String", typestore=TYPESTORE)
        for i in range(n):
            raw = TYPESTORE.serialize_cdr(TYPESTORE.types["std_msgs/msg/String"](data=str(i)),
                                          "std_msgs/msg/String")
            writer.write(conn, 1_000_000_000 + i * period_ns, raw)


@pytest.mark.parametrize("rate", [1.0, 10.0])
def test_replay_a_rosbags_bag_into_a_live_subscriber(ros2_run, ros_node, tmp_path, rate):
    bag = tmp_path / f"rosbags_{int(rate)}"
    write_timed_bag(bag)
    got = []
    ros_node.create_subscription(String, "/played",
                                 lambda m: got.append((m.data, time.monotonic())), QOS)
    play = ros2_run("tail_ilc_bringup", "replay", str(bag), "--rate", str(rate),
                    "--wait-subscribers", "2.0")
    assert spin_until(ros_node, lambda: len(got) == 20, 30), (got, play.output())
    assert [d for d, _ in got] == [str(i) for i in range(20)]
    gaps = np.diff([t for _, t in got])
    expected = 0.05 / rate
    # Timing tolerance: the total span within 20 %, each gap within 25 ms.
    assert abs((got[-1][1] - got[0][1]) - 19 * expected) < 0.2 * 19 * expected + 0.02
    assert np.all(np.abs(gaps - expected) < 0.025)
    play.proc.wait(20)
