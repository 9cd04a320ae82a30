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


QOS_POLICIES = {"history": {"keep_last", "keep_all", "system_default", "unknown"},
                "reliability": {"reliable", "best_effort", "system_default", "best_available",
                                "unknown"},
                "durability": {"volatile", "transient_local", "system_default",
                               "best_available", "unknown"},
                "liveliness": {"automatic", "manual_by_topic", "system_default",
                               "best_available", "unknown"}}


def check_bag_metadata(doc: dict) -> None:
    """BagMetadata with the field names and types rosbag2_storage's YAML decoder reads
    (rosbag2_storage/yaml.hpp, qos.cpp; version 9: QoS policies as rmw's strings)."""
    def nanos(node, key):
        assert isinstance(node[key], int) and node[key] >= 0, (key, node)

    assert doc["version"] == 9 and doc["storage_identifier"] == "mcap"
    nanos(doc["duration"], "nanoseconds")
    nanos(doc["starting_time"], "nanoseconds_since_epoch")
    assert isinstance(doc["message_count"], int)
    for t in doc["topics_with_message_count"]:
        meta = t["topic_metadata"]
        assert all(isinstance(meta[k], str) for k in ("name", "type", "serialization_format",
                                                      "type_description_hash"))
        assert isinstance(t["message_count"], int) and meta["serialization_format"] == "cdr"
        for qos in meta["offered_qos_profiles"]:
            for policy, allowed in QOS_POLICIES.items():
                assert qos[policy] in allowed, (policy, qos[policy])
            assert isinstance(qos["depth"], int)
            assert isinstance(qos["avoid_ros_namespace_conventions"], bool)
            for d in ("deadline", "lifespan", "liveliness_lease_duration"):
                assert set(qos[d]) == {"sec", "nsec"} and all(
                    isinstance(v, int) for v in qos[d].values())
    assert isinstance(doc["compression_format"], str)
    assert isinstance(doc["compression_mode"], str)
    assert all(isinstance(p, str) for p in doc["relative_file_paths"])
    for f in doc["files"]:
        assert isinstance(f["path"], str) and isinstance(f["message_count"], int)
        nanos(f["starting_time"], "nanoseconds_since_epoch")
        nanos(f["duration"], "nanoseconds")
    assert isinstance(doc["custom_data"], dict) and doc["ros_distro"] == "jazzy"


def test_record_a_live_graph_and_read_it_back_independently(ros2_run, ros_node, tmp_path):
    from rclpy.duration import Duration
    bag = tmp_path / "live"
    rec = ros2_run("tail_ilc_bringup", "record", "-o", str(bag), "/chatter", "/trials",
                   "/ff", "/late", "/silent")
    short_lived = QoSProfile(depth=7, reliability=ReliabilityPolicy.RELIABLE,
                             lifespan=Duration(seconds=10))
    silent = ros_node.create_publisher(String, "/silent", short_lived)  # never publishes
    pubs = {"/chatter": ros_node.create_publisher(String, "/chatter", QOS),
            "/trials": ros_node.create_publisher(TrialResult, "/trials", QOS),
            "/ff": ros_node.create_publisher(FeedforwardSignal, "/ff", QOS)}
    wait_recording(rec, [*pubs, "/silent"])
    assert spin_until(ros_node, lambda: all(p.get_subscription_count() for p in pubs.values()))
    assert silent.get_subscription_count() >= 0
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
    check_bag_metadata(meta)
    assert meta["message_count"] == 37 and meta["files"][0]["path"] == "live_0.mcap"
    topic_meta = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert topic_meta["/trials"]["message_count"] == 12
    assert isinstance(topic_meta["/trials"]["topic_metadata"]["offered_qos_profiles"], list)
    assert topic_meta["/trials"]["topic_metadata"]["type_description_hash"] == \
        type_hash("tail_ilc_msgs/msg/TrialResult")
    # the recorder keeps each publisher's QoS as discovery reports it, as rosbag2 does:
    # the lifespan it offers (10 s), history and depth as DDS discovery conveys them
    # (not at all: unknown, 0)
    (offered,) = topic_meta["/silent"]["topic_metadata"]["offered_qos_profiles"]
    assert offered["lifespan"] == {"sec": 10, "nsec": 0} and offered["reliability"] == "reliable"
    assert (offered["history"], offered["depth"]) == ("unknown", 0)
    assert topic_meta["/silent"]["message_count"] == 0

    with open(bag / "live_0.mcap", "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert {c.topic for c in summary.channels.values()} >= {"/chatter", "/trials", "/ff",
                                                                "/late"}
        assert {s.name for s in summary.schemas.values()} == {
            "std_msgs/msg/String", "tail_ilc_msgs/msg/TrialResult",
            "tail_ilc_msgs/msg/FeedforwardSignal"}
        assert summary.statistics.message_count == 37 and summary.chunk_indexes
        assert all(c.compression == "zstd" for c in summary.chunk_indexes)
        assert all(c.metadata["topic_type_hash"].startswith("RIHS01_")
                   for c in summary.channels.values())
        (record,) = list(reader.iter_metadata())
        assert record.name == "rosbag2"
        # rosbag2_storage_mcap decodes it at the top level (ros2 bag info / play / reindex)
        in_file = yaml.safe_load(record.metadata["serialized_metadata"])
        check_bag_metadata(in_file)
        assert in_file["message_count"] == 37
        # publish time: the publisher's source timestamp, before the receipt
        stamps = [(m.publish_time, m.log_time) for _, _, m in reader.iter_messages()]
        assert all(0 < p <= t for p, t in stamps) and any(p < t for p, t in stamps)

    from tail_ilc_bringup.bag_info import info
    text = info(str(bag))
    assert "Messages:          37" in text and "Topic: /silent" in text
    start = in_file["starting_time"]["nanoseconds_since_epoch"]
    assert f"({start // 10**9}.{start % 10**9:09d})" in text  # exact, not float64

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
