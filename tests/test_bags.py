"""Recording, recovery and replay of rosbag2-compatible MCAP bags over real DDS, read
back with independent readers (rosbags' AnyReader, the mcap library)."""
import os
import re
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

from tail_ilc_bags.ros2msg import type_hash
from tail_ilc_common.conversions import to_float64_array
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
    rec = ros2_run("tail_ilc_bags", "record", "-o", str(bag), "/chatter", "/trials",
                   "/ff", "/late", "/silent")
    short_lived = QoSProfile(depth=7, reliability=ReliabilityPolicy.RELIABLE,
                             lifespan=Duration(seconds=10))
    silent = ros_node.create_publisher(String, "/silent", short_lived)  # never publishes
    pubs = {"/chatter": ros_node.create_publisher(String, "/chatter", QOS),
            "/trials": ros_node.create_publisher(TrialResult, "/trials", QOS),
            "/ff": ros_node.create_publisher(FeedforwardSignal, "/ff", QOS)}
    wait_recording(rec, [*pubs, "/silent"])
    assert spin_until(ros_node, lambda: all(p.get_subscription_count() for p in
                                            [*pubs.values(), silent]))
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

    from tail_ilc_bags.bag_info import info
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
    rec = ros2_run("tail_ilc_bags", "record", "-o", str(bag), "/trials",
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
    from tail_ilc_bags.bag_reader import read_messages
    assert [m.topic for m in read_messages(bag / "killed_0.mcap")] == ["/trials"] * 10

    # `ros2 bag reindex` gives the bag its metadata.yaml again (rosbag2's reindex; the
    # file stays as the kill left it, which readers that need its summary cannot open)
    import subprocess
    out = subprocess.run(["ros2", "bag", "reindex", str(bag)], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0 and "1 file(s), 10 messages" in out.stdout, out.stderr
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    check_bag_metadata(meta)
    assert meta["relative_file_paths"] == ["killed_0.mcap"] and meta["message_count"] == 10
    (topic,) = meta["topics_with_message_count"]
    assert topic["message_count"] == 10 and topic["topic_metadata"]["type_description_hash"] \
        == type_hash("tail_ilc_msgs/msg/TrialResult")
    assert [m.topic for m in read_messages(bag)] == ["/trials"] * 10   # by metadata.yaml
    info = subprocess.run(["ros2", "bag", "info", str(bag)], capture_output=True, text=True,
                          timeout=60).stdout
    assert "Messages:          10" in info and "killed_0.mcap" in info, info
    missing = subprocess.run(["ros2", "bag", "reindex", str(tmp_path / "nope")],
                             capture_output=True, text=True, timeout=60)
    assert missing.returncode == 1 and "no such bag directory" in missing.stderr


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
    write_timed_bag(bag, period_ns=int(50_000_000 * rate))  # played: every 50 ms
    got = []
    ros_node.create_subscription(String, "/played",
                                 lambda m: got.append((m.data, time.monotonic())), QOS)
    play = ros2_run("tail_ilc_bags", "replay", str(bag), "--rate", str(rate),
                    "--wait-subscribers", "2.0")
    assert spin_until(ros_node, lambda: len(got) == 20, 30), (got, play.output())
    assert [d for d, _ in got] == [str(i) for i in range(20)]
    times = np.array([t for _, t in got])
    expected = 0.05  # the bag's period / rate
    # The player keeps the bag's schedule; what this process sees adds its own
    # scheduling delay to any one message (tens of ms on a loaded machine). So: the
    # period as the median of all pairwise slopes (Theil-Sen, which a few late
    # deliveries do not move) within 10 %, the total span within 20 % + 40 ms, and
    # the order kept.
    i, j = np.triu_indices(len(times), 1)
    period = np.median((times[j] - times[i]) / (j - i))
    assert abs(period - expected) < 0.1 * expected, (period, np.diff(times))
    assert abs((times[-1] - times[0]) - 19 * expected) < 0.2 * 19 * expected + 0.04
    assert np.all(np.diff(times) >= 0)
    play.proc.wait(20)


BURST_PUBLISHER = Path(__file__).parents[1] / "bench" / "burst_publisher.py"


def test_bursts_from_three_publishers_are_all_recorded_and_counted(ros2_run, tmp_path):
    """3 x 5000 PoseStamped at full speed: every one in the bag, and the recorder's
    count line says so (a KEEP_LAST 1000 subscription written on the executor's
    thread kept about a quarter of them, silently)."""
    import subprocess
    import sys

    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message

    from tail_ilc_bags.bag_reader import read_messages
    bag = tmp_path / "bursts"
    rec = ros2_run("tail_ilc_bags", "record", "-o", str(bag), "--topics", "/burst")
    pubs = [subprocess.Popen([sys.executable, str(BURST_PUBLISHER), "/burst", "5000",
                              "--subscribers", "1", "--id", str(k)],
                             stdout=subprocess.PIPE, text=True) for k in range(3)]
    said = [p.communicate(timeout=240)[0] for p in pubs]
    assert all(p.returncode == 0 for p in pubs), said
    time.sleep(1.0)
    assert rec.stop() == 0, rec.output()
    got = {}
    for m in read_messages(bag):
        pose = deserialize_message(m.data, PoseStamped)
        got.setdefault(pose.header.frame_id, []).append(pose.header.stamp.nanosec)
    assert {k: len(v) for k, v in got.items()} == {"0": 5000, "1": 5000, "2": 5000}
    assert all(v == list(range(5000)) for v in got.values())  # in order, none twice
    assert "/burst: received 15000, written 15000, lost in transport 0" in rec.output()
    assert "[WARN]" not in rec.output()
    from tail_ilc_bags.bag_info import info
    assert "Recorded:          /burst: received 15000, written 15000, lost in transport 0" \
        in info(str(bag))


def test_record_by_topic_type(ros2_run, ros_node, tmp_path):
    """`--topic-types` records the topics of those types only, `--exclude-topic-types`
    leaves a type out of `--all-topics`, as rosbag2 selects them; a QoS override file
    sets the subscription's QoS (best effort here, where the publisher is reliable)."""
    bag, rest = tmp_path / "typed", tmp_path / "untyped"
    overrides = tmp_path / "qos.yaml"
    overrides.write_text("/typed_words: {reliability: best_effort, depth: 100}\n")
    recs = [ros2_run("tail_ilc_bags", "record", "-o", str(bag), "--topic-types",
                     "std_msgs/msg/String", "--node-name", "rec_typed",
                     "--qos-profile-overrides-path", str(overrides)),
            ros2_run("tail_ilc_bags", "record", "-o", str(rest), "--all-topics",
                     "--exclude-topic-types", "std_msgs/msg/String", "--node-name",
                     "rec_untyped")]
    words = ros_node.create_publisher(String, "/typed_words", QOS)
    trials = ros_node.create_publisher(TrialResult, "/typed_trials", QOS)
    wait_recording(recs[0], ["/typed_words"])
    wait_recording(recs[1], ["/typed_trials"])
    assert spin_until(ros_node, lambda: words.get_subscription_count() >= 1
                      and trials.get_subscription_count() >= 1)
    (typed_sub,) = [i for i in ros_node.get_subscriptions_info_by_topic("/typed_words")
                    if i.node_name == "rec_typed"]
    assert typed_sub.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    for i in range(3):
        words.publish(String(data=f"w{i}"))
        trials.publish(trial(i))
        spin_until(ros_node, lambda: False, 0.05)
    spin_until(ros_node, lambda: False, 1.0)
    for rec in recs:
        assert rec.stop() == 0, rec.output()
    from tail_ilc_bags.bag_reader import read_topics
    assert {t: v.count for t, v in read_topics(bag).items()} == {"/typed_words": 3}
    untyped = read_topics(rest)
    assert untyped["/typed_trials"].count == 3 and "/typed_words" not in untyped
    assert "recording /typed_words" not in recs[1].output()


def test_topic_selection_follows_rosbag2():
    from tail_ilc_bags.topic_selection import TopicSelection, is_hidden
    assert is_hidden("/ilc_expert/learn/_action/feedback") and not is_hidden("/mmpa_sim/pose")
    every = TopicSelection(all_topics=True)
    assert every.takes("/mmpa_sim/pose") and not every.takes("/x/_action/status")
    assert TopicSelection(all_topics=True, include_hidden=True).takes("/x/_action/status")
    named = TopicSelection(topics=frozenset({"/a", "/_hidden"}))
    assert named.takes("/a") and not named.takes("/b") and not named.takes("/_hidden")
    some = TopicSelection(regex="^/mmpa", exclude_topics=frozenset({"/mmpa_sim/wrench"}),
                          exclude_regex="pose$")
    assert some.takes("/mmpa_sim/trials") and not some.takes("/mmpa_sim/wrench")
    assert not some.takes("/mmpa_sim/pose") and not some.takes("/tail_ilc_ff/served")
    with pytest.raises(ValueError, match=r"--regex '\(' is not a regular expression"):
        TopicSelection(regex="(")
    # topic types (rosbag2's --topic-types / --exclude-topic-types) and services: a
    # service's event topic is taken by the service rules, hidden or not, --all-topics
    # alone does not take it
    typed = TopicSelection(topic_types=frozenset({"std_msgs/msg/String"}),
                           exclude_topics=frozenset({"/b"}))
    assert typed.takes("/a", ["std_msgs/msg/String"]) and not typed.takes("/b", [
        "std_msgs/msg/String"]) and not typed.takes("/c", ["std_msgs/msg/Int32"])
    no_strings = TopicSelection(all_topics=True,
                                exclude_topic_types=frozenset({"std_msgs/msg/String"}))
    assert not no_strings.takes("/a", ["std_msgs/msg/String"])
    assert no_strings.takes("/c", ["std_msgs/msg/Int32"])
    event, event_type = "/mmpa_sim/run_trial/_service_event", ["tail_ilc_msgs/srv/RunTrial_Event"]
    assert not every.takes(event, event_type)
    assert TopicSelection(all_services=True).takes(event, event_type)
    assert TopicSelection(services=frozenset({"/mmpa_sim/run_trial"})).takes(event, event_type)
    assert TopicSelection(regex="run_trial$").takes(event, event_type)   # the service name
    assert not TopicSelection(all_services=True, exclude_services=frozenset(
        {"/mmpa_sim/run_trial"})).takes(event, event_type)
    assert not TopicSelection(all_services=True, exclude_regex="^/mmpa").takes(event, event_type)


@pytest.mark.parametrize("argv, message", [
    ([], "Need to specify at least one option out of --all"),
    (["--topics", "/a", "--exclude-regex", "x"], "--exclude-regex argument requires"),
    (["--topics", "/a", "--exclude-topics", "/b"], "--exclude-topics argument requires"),
    (["--topics", "/a", "--exclude-topic-types", "x/msg/Y"],
     "--exclude-topic-types argument requires"),
    (["--all-topics", "--exclude-services", "/s"], "--exclude-services argument requires"),
    (["-a", "-s", "sqlite3"], "invalid choice: 'sqlite3'"),
    (["-a", "-b", "-1"], "--max-bag-size must be >= 0"),
    (["-a", "--custom-data", "novalue"], "--custom-data 'novalue' is not KEY=VALUE"),
    (["-e", "("], "is not a regular expression"),
])
def test_record_refuses_what_rosbag2_refuses(argv, message, capsys):
    from tail_ilc_bags.recorder import parse_args
    with pytest.raises(SystemExit) as exc:
        parse_args(argv)
    assert exc.value.code == 2 and message in capsys.readouterr().err


def test_bag_info_is_laid_out_as_rosbag2_prints_it(tmp_path):
    from tail_ilc_bags.bag_info import info
    from tail_ilc_bags.bag_writer import BagWriter
    writer = BagWriter(tmp_path / "two", max_file_bytes=1)
    writer.add_topic("/b", "std_msgs/msg/String")
    writer.add_topic("/a", "std_msgs/msg/String")
    from rclpy.serialization import serialize_message
    for i, t in enumerate((1_700_000_000_000_000_001, 1_700_000_002_500_000_000)):
        writer.write("/b" if i else "/a", serialize_message(String(data="x" * 100)), t)
    writer.close()
    lines = info(str(tmp_path / "two")).splitlines()
    stamp = time.strftime("%b %e %Y %H:%M:%S", time.localtime(1_700_000_000))
    assert lines[:12] == [
        "",
        "Files:             two_0.mcap",
        "                   two_1.mcap",
        lines[3],
        "Storage id:        mcap",
        "ROS Distro:        jazzy",
        "Duration:          2.499999999s",
        f"Start:             {stamp}.000000001 (1700000000.000000001)",
        lines[8],
        "Messages:          2",
        "Topic information: Topic: /b | Type: std_msgs/msg/String | Count: 1 | "
        "Serialization Format: cdr",
        "                   Topic: /a | Type: std_msgs/msg/String | Count: 1 | "
        "Serialization Format: cdr"]
    assert lines[3].startswith("Bag size:          ") and lines[3].endswith(" KiB")
    assert lines[12:14] == ["Service:           0", "Service information: "]


def test_the_playback_clock_runs_at_the_rate_and_stands_still_while_paused():
    from tail_ilc_bags.playback_clock import PlaybackClock
    wall = [100.0]
    clock = PlaybackClock(5_000_000_000, rate=2.0, paused=True, wall=lambda: wall[0])
    wall[0] += 3.0
    assert clock.now_ns() == 5_000_000_000 and clock.wait_s(6_000_000_000) == float("inf")
    assert clock.toggle() is False          # resumed
    wall[0] += 1.5
    assert clock.now_ns() == 8_000_000_000  # 1.5 s of wall time at rate 2
    assert clock.wait_s(9_000_000_000) == pytest.approx(0.5)
    clock.pause()
    wall[0] += 10.0
    assert clock.now_ns() == 8_000_000_000
    with pytest.raises(ValueError, match="rate 0 must be > 0"):
        PlaybackClock(0, rate=0)


def test_play_cuts_remaps_and_publishes_the_bags_clock(ros2_run, ros_node, tmp_path):
    """--start-offset 2 --playback-duration 3 of a bag with one message a second: the
    messages of seconds 2..5, on the remapped topic, with /clock in the bag's time."""
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    from tail_ilc_bags.bag_writer import BagWriter
    t0 = 1_700_000_000_000_000_000
    writer = BagWriter(tmp_path / "seconds")
    writer.add_topic("/count", "std_msgs/msg/String")
    writer.add_topic("/other", "std_msgs/msg/String")
    for i in range(10):
        writer.write("/count", serialize_message(String(data=str(i))), t0 + i * 10**9)
        writer.write("/other", serialize_message(String(data="x")), t0 + i * 10**9)
    writer.close()
    got, clocks = [], []
    ros_node.create_subscription(String, "/count_again", lambda m: got.append(m.data), QOS)
    ros_node.create_subscription(String, "/other", lambda m: got.append("other"), QOS)
    ros_node.create_subscription(Clock, "/clock", lambda m: clocks.append(
        m.clock.sec * 10**9 + m.clock.nanosec), 10)
    play = ros2_run("tail_ilc_bags", "replay", str(tmp_path / "seconds"), "-r", "5",
                    "--topics", "/count", "--start-offset", "2", "--playback-duration", "3",
                    "--remap", "/count:=/count_again", "--clock", "50",
                    "--wait-subscribers", "2")
    assert spin_until(ros_node, lambda: play.proc.poll() is not None, 60), play.output()
    spin_until(ros_node, lambda: False, 0.5)
    assert play.proc.returncode == 0 and "replayed 4 messages" in play.output()
    assert got == ["2", "3", "4", "5"]
    assert clocks and all(t0 + 2 * 10**9 <= c <= t0 + 6 * 10**9 for c in clocks)
    assert clocks == sorted(clocks)

    # --playback-until-nsec (seconds 0..3) with a QoS override of the topic (best effort,
    # which a reliable subscription does not match: only the best-effort one gets them)
    overrides = tmp_path / "qos.yaml"
    overrides.write_text("/count:\n  reliability: best_effort\n  depth: 5\n")
    reliable, lossy = [], []
    ros_node.create_subscription(String, "/count_until", lambda m: reliable.append(m.data),
                                 QOS)
    ros_node.create_subscription(String, "/count_until", lambda m: lossy.append(m.data),
                                 QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT))
    play = ros2_run("tail_ilc_bags", "replay", str(tmp_path / "seconds"), "-r", "5",
                    "--topics", "/count", "--playback-until-nsec", str(t0 + 3 * 10**9),
                    "--qos-profile-overrides-path", str(overrides),
                    "--remap", "/count:=/count_until", "--wait-subscribers", "2")
    assert spin_until(ros_node, lambda: play.proc.poll() is not None, 60), play.output()
    spin_until(ros_node, lambda: False, 0.5)
    assert "replayed 4 messages" in play.output(), play.output()
    assert lossy == ["0", "1", "2", "3"] and reliable == []


def test_play_ends_and_qos_overrides_as_rosbag2_reads_them(tmp_path):
    """rosbag2's play-until rule (the later of start + duration and the until time; a
    duration of 0 plays nothing) and its QoS override file: short names, {sec, nsec}
    durations, anything else refused naming it."""
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy

    from tail_ilc_bags.qos_overrides import qos_profile, read_overrides
    from tail_ilc_bags.replayer import play_until_ns
    assert play_until_ns(100, -1.0, None) is None
    assert play_until_ns(100, 2.0, None) == 100 + 2 * 10**9
    assert play_until_ns(100, 2.0, 5 * 10**9) == 5 * 10**9
    assert play_until_ns(100, 9.0, 5 * 10**9) == 100 + 9 * 10**9
    assert play_until_ns(100, 0.0, None) == 0 and play_until_ns(100, -1.0, 50) == 50
    profile = qos_profile({"durability": "transient_local", "depth": 3,
                           "deadline": {"sec": 1, "nsec": 5}})
    assert profile.durability == DurabilityPolicy.TRANSIENT_LOCAL and profile.depth == 3
    assert profile.deadline == Duration(seconds=1, nanoseconds=5)
    for values, message in (({"depht": 3}, "Unexpected key `depht` for QoS profile."),
                            ({"depth": -1}, "`depth` may not be a negative value."),
                            ({"lifespan": {"sec": 1}}, "both seconds (sec) and nanoseconds"),
                            ({"reliability": "sometimes"}, "`reliability`: 'sometimes' is "
                                                           "not one of")):
        with pytest.raises(ValueError, match=re.escape(message)):
            qos_profile(values)
    bad = tmp_path / "bad.yaml"
    bad.write_text("- just a list\n")
    with pytest.raises(ValueError, match=f"--qos-profile-overrides-path {bad}: not a mapping"):
        read_overrides(bad)
    assert read_overrides(None) == {}


def test_a_publisher_of_another_type_that_comes_and_goes_cannot_stop_the_recording(
        ros2_run, ros_node, tmp_path):
    """A std_msgs/String publisher created and destroyed every 0.4 s on a recorded
    PoseStamped topic: every PoseStamped is recorded all the same; a topic that only such
    a publisher ever had is reported at the end and in bag info, never silently empty."""
    import subprocess
    import sys
    import threading

    from tail_ilc_bags.bag_info import info
    from tail_ilc_bags.bag_reader import read_messages
    bag = tmp_path / "churn"
    stop = threading.Event()

    def churn():
        while not stop.is_set():
            pubs = [ros_node.create_publisher(String, t, 10) for t in ("/burst", "/churn_only")]
            time.sleep(0.2)
            for p in pubs:
                ros_node.destroy_publisher(p)
            time.sleep(0.2)
    thread = threading.Thread(target=churn, daemon=True)
    thread.start()
    try:
        rec = ros2_run("tail_ilc_bags", "record", "-o", str(bag), "--topics", "/burst",
                       "/churn_only")
        pub = subprocess.Popen([sys.executable, str(BURST_PUBLISHER), "/burst", "2000",
                                "--subscribers", "1", "--id", "0"], stdout=subprocess.PIPE,
                               text=True)
        out = pub.communicate(timeout=120)[0]
        assert pub.returncode == 0, out
        time.sleep(1.0)
    finally:
        stop.set()
        thread.join(5)
    assert rec.stop() == 0, rec.output()
    assert sum(1 for m in read_messages(bag) if m.topic == "/burst") == 2000
    assert "/burst: received 2000, written 2000, lost in transport 0" in rec.output()
    assert "1 topic(s) seen and not recorded: /churn_only (its types did not settle)" \
        in rec.output(), rec.output()
    assert "Not recorded:      1 topic(s) seen: /churn_only" in info(str(bag))
