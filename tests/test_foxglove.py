"""``ros2 run tail_ilc_bags foxglove --all`` serves the live graph over the Foxglove
WebSocket protocol: a client subscribes to every channel and decodes a message of each
type from its ros2msg schema name and the CDR bytes."""
import json
import re
import struct
import time
import uuid

import pytest
from ros_testing import call, spin_until

from tail_ilc_common.conversions import trajectory_to_msg
from tail_ilc_core.trajectory import MotionProfile
from tail_ilc_msgs.srv import GenerateTrajectory, RunTrial
from trajectory_server.generate import generate_trajectory

websockets = pytest.importorskip("websockets.sync.client")


def first_frame(ws, pick, what: str, bridge, timeout: float = 30.0, between=None):
    """``pick(frame)`` of the first frame for which it is not None, within ``timeout``;
    ``between()`` runs while no frame comes."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if between is not None:
            between()
        try:
            frame = ws.recv(timeout=0.05 if between else 0.5)
        except TimeoutError:
            continue
        if (picked := pick(frame)) is not None:
            return picked
    raise AssertionError(f"no {what} within {timeout:g} s: {bridge.output()[-2000:]}")


def test_every_topic_type_reaches_a_websocket_client(ros2_run, ros_node):
    from rclpy.serialization import deserialize_message

    from tail_ilc_cli.message_yaml import message_class
    # A namespace of this test's own: no endpoint another test left in the domain's
    # discovery data (a killed node's lingers for its lease) shares these names.
    ns = f"/fx{uuid.uuid4().hex[:8]}"
    bridge = ros2_run("tail_ilc_bags", "foxglove", "--all", "--port", "0")
    ros2_run("trajectory_server", "server", "--ros-args", "-r", f"__ns:={ns}")
    sim = ros2_run("mmpa_sim", "sim", "--ros-args", "-r", f"__ns:={ns}", "-p",
                   "publish_pose_wrench:=true", "-p", "pose_wrench_rate:=50.0")
    assert spin_until(ros_node, lambda: "serving on ws://" in bridge.output(), 30), \
        bridge.output()
    port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", bridge.output()).group(1))
    run_trial = ros_node.create_client(RunTrial, f"{ns}/mmpa_sim/run_trial")
    gen = ros_node.create_client(GenerateTrajectory, f"{ns}/trajectory_server/generate")
    assert run_trial.wait_for_service(timeout_sec=60), sim.output()
    assert gen.wait_for_service(timeout_sec=60)
    wanted = {f"{ns}/mmpa_sim/trials", f"{ns}/mmpa_sim/pose", f"{ns}/mmpa_sim/wrench",
              "/diagnostics", f"{ns}/trajectory_server/setpoints"}
    decoded: dict[str, object] = {}
    with websockets.connect(f"ws://127.0.0.1:{port}",
                            subprotocols=["foxglove.sdk.v1"]) as ws:
        channels, subscribed, triggered, answers = {}, set(), 0.0, []
        deadline = time.monotonic() + 90
        traj = trajectory_to_msg(generate_trajectory(MotionProfile(0.1, 0.2, 5.0, 200.0,
                                                                   2e4), start_time=0.05))
        while not wanted <= set(decoded) and time.monotonic() < deadline:
            try:
                frame = ws.recv(timeout=0.5)
            except TimeoutError:
                frame = None
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get("op") == "advertise":
                    for ch in msg["channels"]:
                        channels[ch["id"]] = ch
                    new = [c for c in channels if c not in subscribed]
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": c, "channelId": c} for c in new]}))
                    subscribed.update(new)
            elif isinstance(frame, bytes) and frame[0] == 0x01:
                sub_id, _stamp = struct.unpack_from("<IQ", frame, 1)
                ch = channels[sub_id]
                assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg"
                decoded.setdefault(ch["topic"], deserialize_message(
                    frame[13:], message_class(ch["schemaName"])))
            topics = {channels[c]["topic"] for c in subscribed}
            if wanted <= topics and time.monotonic() - triggered > 3.0:
                # again every 3 s until every topic is seen: the bridge subscribes only
                # once the client has, its subscriptions take a while to match the
                # publishers on a loaded machine, and these topics are volatile
                answers.append(call(ros_node, run_trial, RunTrial.Request(references=[traj]),
                                    timeout=30).message)
                answers.append(call(ros_node, gen, GenerateTrajectory.Request(
                    profile=traj.profile)).message)
                triggered = time.monotonic()
            spin_until(ros_node, lambda: False, 0.01)
    assert set(decoded) >= wanted, (sorted(decoded), sorted(c["topic"] for c in
                                                             channels.values()), answers,
                                    bridge.output()[-3000:])
    assert decoded[f"{ns}/mmpa_sim/trials"].axes[0].axis == "x"
    assert decoded[f"{ns}/mmpa_sim/pose"].header.frame_id == "mmpa_stator"
    assert decoded["/diagnostics"].status[0].name


def test_a_websocket_v1_client_subscribes_and_the_bridge_subscribes_only_then(ros2_run,
                                                                              ros_node):
    """A client of the ws-protocol spec's name (Lichtblick, older Foxglove Studio) is
    served; the bridge's ROS subscription exists only while a client subscribes, and a
    hidden topic is not offered."""
    from std_msgs.msg import String
    topic = f"/fxv1_{uuid.uuid4().hex[:8]}"
    pub = ros_node.create_publisher(String, topic, 10)
    hidden = ros_node.create_publisher(String, f"{topic}/_hidden", 10)
    bridge = ros2_run("tail_ilc_bags", "foxglove", "--all", "--port", "0")
    assert spin_until(ros_node, lambda: f"offering {topic} " in bridge.output(), 60), \
        bridge.output()
    port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", bridge.output()).group(1))
    assert pub.get_subscription_count() == 0  # offered, not subscribed: no client yet
    with websockets.connect(f"ws://127.0.0.1:{port}",
                            subprotocols=["foxglove.websocket.v1"]) as ws:
        assert ws.subprotocol == "foxglove.websocket.v1"
        channel, got = None, None
        deadline = time.monotonic() + 60
        while got is None and time.monotonic() < deadline:
            try:
                frame = ws.recv(timeout=0.2)
            except TimeoutError:
                frame = None
            if isinstance(frame, str):
                msg = json.loads(frame)
                for ch in msg.get("channels", []) if msg.get("op") == "advertise" else []:
                    assert not ch["topic"].endswith("/_hidden")
                    if ch["topic"] == topic:
                        channel = ch["id"]
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": 7, "channelId": channel}]}))
            elif isinstance(frame, bytes) and frame[0] == 0x01:
                assert struct.unpack_from("<I", frame, 1)[0] == 7
                got = frame[13:]
            if channel is not None and pub.get_subscription_count():
                pub.publish(String(data="over v1"))
            spin_until(ros_node, lambda: False, 0.01)
        assert got is not None, bridge.output()[-2000:]
        ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [7]}))
        assert spin_until(ros_node, lambda: pub.get_subscription_count() == 0, 30), \
            bridge.output()[-2000:]
    from rclpy.serialization import deserialize_message
    assert deserialize_message(got, String).data == "over v1"
    assert f"a client subscribed: {topic}" in bridge.output()
    assert f"no client subscribed: {topic}" in bridge.output()
    assert hidden.get_subscription_count() == 0


def test_foxglove_clients_get_and_set_the_graphs_parameters(ros2_run, ros_node):
    """The parameters capability: a ROS parameter as '<node>.<name>', read and set."""
    from rclpy.parameter import Parameter
    ros_node.declare_parameter("gain", 2.5)
    full = f"{ros_node.get_fully_qualified_name()}.gain"
    bridge = ros2_run("tail_ilc_bags", "foxglove", "--all", "--port", "0")
    assert spin_until(ros_node, lambda: "serving on ws://" in bridge.output(), 60)
    port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", bridge.output()).group(1))

    def answer(ws, request: dict) -> dict:
        def reply(frame):
            msg = json.loads(frame) if isinstance(frame, str) else {}
            return msg if msg.get("id") == request["id"] else None
        ws.send(json.dumps(request))  # between frames, this node answers its services
        return first_frame(ws, reply, f"an answer to {request}", bridge,
                           between=lambda: spin_until(ros_node, lambda: False, 0.05))

    with websockets.connect(f"ws://127.0.0.1:{port}",
                            subprotocols=["foxglove.websocket.v1"]) as ws:
        info = json.loads(ws.recv(timeout=10))
        assert info["op"] == "serverInfo" and "parameters" in info["capabilities"]
        got = answer(ws, {"op": "getParameters", "parameterNames": [full], "id": "g1"})
        assert [(p["name"], p["value"]) for p in got["parameters"]] == [(full, 2.5)]
        every = answer(ws, {"op": "getParameters", "parameterNames": [], "id": "g2"})
        assert full in {p["name"] for p in every["parameters"]}, bridge.output()[-3000:]
        answer(ws, {"op": "setParameters", "parameters": [{"name": full, "value": 3.75}],
                    "id": "s1"})
    assert ros_node.get_parameter("gain").value == 3.75
    assert ros_node.get_parameter("gain").type_ == Parameter.Type.DOUBLE


def test_foxglove_clients_call_the_graphs_services(ros2_run, ros_node):
    """The services capability: a ROS service advertised with its ros2msg schemas, a
    client's CDR request answered with the service's CDR response; a garbage request is
    a call failure naming the service, and the bridge keeps serving."""
    from rclpy.serialization import deserialize_message, serialize_message

    from tail_ilc_core.trajectory import DERIVATIVES
    from tail_ilc_msgs.msg import MotionProfile as MotionProfileMsg
    ns = f"/fx{uuid.uuid4().hex[:8]}"
    name = f"{ns}/trajectory_server/generate"
    bridge = ros2_run("tail_ilc_bags", "foxglove", "--all", "--port", "0")
    ros2_run("trajectory_server", "server", "--ros-args", "-r", f"__ns:={ns}")
    assert spin_until(ros_node, lambda: "serving on ws://" in bridge.output(), 60)
    port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", bridge.output()).group(1))
    request = GenerateTrajectory.Request(
        profile=MotionProfileMsg(displacement=0.1, max_velocity=0.2, max_acceleration=5.0,
                                 max_jerk=200.0, max_snap=2e4), sample_time=1.2e-4)

    def call(ws, service_id: int, call_id: int, payload: bytes):
        """The response payload (CDR) or the serviceCallFailure of call ``call_id``."""
        def pick(frame):
            if isinstance(frame, bytes) and frame[0] == 3:  # service call response
                _, cid, n = struct.unpack_from("<III", frame, 1)
                return frame[13 + n:] if cid == call_id else None
            if isinstance(frame, str) and json.loads(frame).get("callId") == call_id:
                return json.loads(frame)
            return None
        ws.send(struct.pack("<BIII", 2, service_id, call_id, 3) + b"cdr" + payload)
        return first_frame(ws, pick, f"an answer to call {call_id}", bridge)

    with websockets.connect(f"ws://127.0.0.1:{port}",
                            subprotocols=["foxglove.websocket.v1"]) as ws:
        info = json.loads(ws.recv(timeout=10))
        assert info["op"] == "serverInfo" and "services" in info["capabilities"]
        assert "cdr" in info.get("supportedEncodings", [])
        def advertised(frame):
            msg = json.loads(frame) if isinstance(frame, str) else {}
            return next((s for s in msg.get("services", []) if s["name"] == name), None) \
                if msg.get("op") == "advertiseServices" else None
        service = first_frame(ws, advertised, f"{name} advertised", bridge, timeout=60)
        assert service["type"] == "tail_ilc_msgs/srv/GenerateTrajectory"
        assert "MSG: tail_ilc_msgs/MotionProfile" in service["request"]["schema"]
        answer = deserialize_message(call(ws, service["id"], 1, serialize_message(request)),
                                     GenerateTrajectory.Response)
        assert answer.success, answer.message
        n = len(answer.trajectory.position)
        assert n > 100 and all(len(getattr(answer.trajectory, k)) == n for k in DERIVATIVES)
        failure = call(ws, service["id"], 2, b"\x00\x01garbage")
        assert failure["op"] == "serviceCallFailure" and name in failure["message"]
        again = deserialize_message(call(ws, service["id"], 3, serialize_message(request)),
                                    GenerateTrajectory.Response)
        assert again.success and len(again.trajectory.position) == n


def test_foxglove_clients_publish_see_the_graph_and_the_time(ros2_run, ros_node):
    """clientPublish: a client's cdr channel becomes a ROS publisher of its topic and type
    (what the client sends arrives as the message), another encoding is refused with a
    status; connectionGraph: the topics with their nodes, the services with theirs; time:
    the wall clock, then the ROS /clock once one is published."""
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String
    ns = f"/fx{uuid.uuid4().hex[:8]}"
    topic = f"{ns}/typed_cmd"
    bridge = ros2_run("tail_ilc_bags", "foxglove", "--all", "--port", "0")
    assert spin_until(ros_node, lambda: "serving on ws://" in bridge.output(), 60)
    port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", bridge.output()).group(1))
    got = []
    ros_node.create_subscription(String, topic, lambda m: got.append(m.data), 10)

    def time_frame(frame):
        if isinstance(frame, bytes) and frame[0] == 2:
            return struct.unpack_from("<Q", frame, 1)[0]
        return None

    with websockets.connect(f"ws://127.0.0.1:{port}",
                            subprotocols=["foxglove.websocket.v1"]) as ws:
        info = json.loads(ws.recv(timeout=10))
        assert {"clientPublish", "connectionGraph", "time"} <= set(info["capabilities"])
        assert abs(first_frame(ws, time_frame, "a time", bridge) - time.time_ns()) < 60e9
        ws.send(json.dumps({"op": "advertise", "channels": [
            {"id": 7, "topic": topic, "encoding": "cdr", "schemaName": "std_msgs/msg/String"},
            {"id": 8, "topic": f"{ns}/as_json", "encoding": "json",
             "schemaName": "std_msgs/msg/String"}]}))
        data = serialize_message(String(data="hello from foxglove"))

        def send_and_spin():
            ws.send(struct.pack("<BI", 1, 7) + data)
            spin_until(ros_node, lambda: bool(got), 0.2)
        status = first_frame(ws, lambda f: json.loads(f) if isinstance(f, str) and json.loads(
            f).get("op") == "status" else None, "a status", bridge, between=send_and_spin)
        assert "encoding 'json' refused" in status["message"]
        first_frame(ws, lambda f: True if got else None, "the published message", bridge,
                    between=send_and_spin)
        assert got[0] == "hello from foxglove"

        ws.send(json.dumps({"op": "subscribeConnectionGraph"}))
        def graph(frame):
            msg = json.loads(frame) if isinstance(frame, str) else {}
            if msg.get("op") != "connectionGraphUpdate":
                return None
            mine = {t["name"]: t for t in msg.get("publishedTopics", [])}
            return msg if topic in mine else None
        update = first_frame(ws, graph, "the connection graph", bridge)
        published = {t["name"]: t["publisherIds"] for t in update["publishedTopics"]}
        subscribed = {t["name"]: t["subscriberIds"] for t in update["subscribedTopics"]}
        assert "/tail_ilc_foxglove" in published[topic]
        assert f"/{ros_node.get_name()}" in subscribed[topic]
        services = {s["name"]: s["providerIds"] for s in update["advertisedServices"]}
        assert services["/tail_ilc_foxglove/list_parameters"] == ["/tail_ilc_foxglove"]

        ws.send(json.dumps({"op": "unadvertise", "channelIds": [7]}))
        clock = ros_node.create_publisher(Clock, "/clock", 10)
        sim_time = first_frame(
            ws, lambda f: t if (t := time_frame(f)) == 1234 * 10**9 + 5 else None,
            "the /clock time", bridge,
            between=lambda: clock.publish(Clock(clock=Time(sec=1234, nanosec=5))))
        assert sim_time == 1234 * 10**9 + 5
    assert bridge.alive()


def test_the_shipped_foxglove_layout_names_what_the_graph_publishes():
    """tail_ilc_bringup's Foxglove layout (config/foxglove_layout.json): every panel of its
    mosaic configured, every message path a field of the type its topic carries (the
    sim's trials and metrics, the server's feedforward, /diagnostics)."""
    from diagnostic_msgs.msg import DiagnosticArray

    from tail_ilc_core.config import config_file
    from tail_ilc_msgs.msg import FeedforwardSignal, TrialMetrics, TrialResult
    layout = json.loads(config_file("tail_ilc_bringup", "foxglove_layout.json",
                                    __file__).read_text())
    types = {"/mmpa_sim/trial_metrics": TrialMetrics, "/mmpa_sim/trials": TrialResult,
             "/tail_ilc_ff/feedforward": FeedforwardSignal, "/diagnostics": DiagnosticArray}

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(
            node["second"])
    panels = leaves(layout["layout"])
    assert set(panels) == set(layout["configById"]) and len(panels) >= 5

    def check(path: str) -> None:
        topic, _, fields = path.partition(".")
        cls = types[topic]
        for part in fields.split("."):
            name = part.split("[")[0]
            slots = dict(zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES, strict=True))
            assert name in slots, (path, name)
            inner = slots[name]
            while hasattr(inner, "value_type"):
                inner = inner.value_type
            if hasattr(inner, "namespaces"):
                import importlib
                cls = getattr(importlib.import_module(".".join(inner.namespaces)), inner.name)
    paths = [p["value"] for c in layout["configById"].values() for p in c.get("paths", [])]
    paths += [c["topicPath"] for c in layout["configById"].values() if "topicPath" in c]
    topics = [c["topicToRender"] for c in layout["configById"].values()
              if "topicToRender" in c]
    assert len(paths) >= 4 and topics == ["/diagnostics"]
    for path in paths:
        check(path) if "." in path else types[path]
