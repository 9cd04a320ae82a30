"""``ros2 run tail_ilc_ff server`` over DDS: every policy, the default, other lengths and
axes, every bad input, no model, reload with a good and a corrupt model, 8 concurrent
clients x 100 requests."""
import math
import os
import shutil
import time

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from ros_testing import call
from small_class import PLANAR

from tail_ilc_common.conversions import from_float64_field, to_float64_array, trajectory_to_msg
from tail_ilc_core.trajectory import MotionProfile
from tail_ilc_ff.models.model_set import load_models
from tail_ilc_msgs.srv import GetFeedforward
from trajectory_server.generate import generate_trajectory


@pytest.fixture
def server(ros2_run, ros_node, small_model, tmp_path):
    """The server of the small model; models under the test's tmp_path may be set too."""
    root = os.path.commonpath([small_model, tmp_path])
    proc = ros2_run("tail_ilc_ff", "server", "--ros-args", "-p", f"model:={small_model}",
                    "-p", f"models_root:={root}")
    client = ros_node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward")
    if not client.wait_for_service(timeout_sec=60):
        pytest.fail("server did not come up:\n" + proc.output())
    return proc, client


def request(traj_msg, policy=""):
    """One reference (the other planar axes at rest at 0), or every axis of a task."""
    if isinstance(traj_msg, list):
        return GetFeedforward.Request(references=traj_msg, policy=policy)
    return GetFeedforward.Request(reference=traj_msg, policy=policy)


def task_msgs(task_id: str) -> list:
    return [trajectory_to_msg(t) for t in PLANAR.task(task_id)]


def refs_of(msgs) -> dict:
    """{axis: signals (1, n)} of messages, the planar axes they do not name at rest."""
    from tail_ilc_ff.models.model import rest_refs
    out = rest_refs(len(msgs[0].position))
    for m in msgs:
        out[m.axis] = {k: from_float64_field(getattr(m, k))[None] for k in
                       ("position", "velocity", "acceleration", "jerk", "snap")}
    return out


def one_move(profile, start=0.0, axis="x", **kw):
    return trajectory_to_msg(generate_trajectory(MotionProfile(*profile), axis=axis,
                                                 start_position=start, **kw))


def set_model(node, path):
    client = node.create_client(SetParameters, "/tail_ilc_ff/set_parameters")
    value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(path))
    res = call(node, client, SetParameters.Request(parameters=[Parameter(name="model",
                                                                         value=value)]))
    return res.results[0]


def load_model(path):
    return load_models(path).for_axis("x")


def test_every_policy_and_novelty(server, ros_node, small_model):
    proc, client = server
    models = load_models(small_model)
    task = task_msgs("test-0001")
    refs = refs_of(task)
    for policy in models.for_axis("x").policies:
        res = call(ros_node, client, request(task, policy))
        assert res.success, (policy, res.message)
        assert [f.axis for f in res.feedforwards] == ["x", "y"]
        assert res.feedforward.axis == "x" and 0 < res.compute_time < 1.0
        for signal in res.feedforwards:
            force = from_float64_field(signal.force)
            # TAIL-ILC decodes in float32: the sums' order (the server's one BLAS thread,
            # this process's several) moves the result by ~1e-7 of the signal's scale
            expected = models.for_axis(signal.axis).predict(policy, refs)[0]
            tol = 1e-4 if "seq_ilc" in policy else 1e-6
            assert np.allclose(force, expected, rtol=tol, atol=tol * np.abs(expected).max())
            assert signal.policy == policy
    res = call(ros_node, client, request(task))  # no policy: the whole feedforward
    assert res.success and res.in_distribution
    assert res.feedforward.policy == models.for_axis("y").default_policy == "mass+basis_ff"
    # the training's warning (48 tasks: far from the expert) rides on every answer
    warning = models.quality_warning
    assert (warning in res.message) if warning else res.message == "ok"
    # one reference alone (the other axis at rest at 0), any length: the shortest trial of
    # a new move from an offset start, and a long one
    for duration in (0.0, 3.3):
        other = one_move((-0.17, 0.27, 6.0, 400.0, 4e4), 0.1, "y", start_time=0.1,
                         duration=duration)
        res = call(ros_node, client, request(other))
        assert res.success, res.message
        assert len(res.feedforward.force) == len(other.position) and len(res.feedforwards) == 1
    far = one_move((0.4, 1.6, 30.0, 3000.0, 3e5), -0.2, duration=2.5)
    res = call(ros_node, client, request(far, "mass+lti_ilc"))
    assert res.success and not res.in_distribution and res.novelty > 1.0
    assert "unlike the training class" in res.message
    # its health on /diagnostics: the model, the latency and novelty of recent requests
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from ros_testing import spin_until
    health = []
    ros_node.create_subscription(DiagnosticArray, "/diagnostics", health.append, 10)
    assert spin_until(ros_node, lambda: any(s.name == "/tail_ilc_ff" for a in health
                                            for s in a.status), 5)
    status = next(s for a in health for s in a.status if s.name == "/tail_ilc_ff")
    values = {kv.key: kv.value for kv in status.values}
    assert values["model"] == str(small_model) and values["default_x"] == "mass+basis_ff"
    assert float(values["compute_ms_median"]) > 0 and int(values["out_of_distribution"]) >= 1
    if warning:
        assert status.level == DiagnosticStatus.WARN and status.message == warning
    assert proc.stop() == 0, proc.output()


def test_bad_inputs_reload_and_no_model(server, ros_node, small_model, tmp_path, ros2_run):
    proc, client = server
    good = task_msgs("test-0001")
    long = one_move((0.05, 0.3, 7.5, 250.0, 2e4), duration=3.0)
    too_long = one_move((0.05, 0.3, 7.5, 250.0, 2e4), duration=24.01)   # 200083 samples
    z_axis = one_move((0.05, 0.3, 7.5, 250.0, 2e4), axis="z", duration=2.5)
    unequal = task_msgs("test-0001")
    unequal[1].snap = to_float64_array(from_float64_field(unequal[1].snap)[:-3])
    other_ts = task_msgs("test-0001")[0]
    other_ts.sample_time = 1e-4
    nan = task_msgs("test-0001")
    vel = from_float64_field(nan[0].velocity)
    vel[3] = math.nan
    nan[0].velocity = to_float64_array(vel)
    twice = task_msgs("test-0001")
    twice[1].axis = "x"
    absurd = task_msgs("test-0001")
    absurd[0].acceleration = to_float64_array(from_float64_field(absurd[0].acceleration)
                                              * 1e299)
    cases = [(request(long, "mass+tail_ilc"), "at most their trained length 20833"),
             (request(too_long), "reference.position: 200083 samples, more than max_samples "
                                 "= 200000"),
             (request(absurd), "anything trained (> max_novelty 1000): a bound or a signal "
                               "is absurd"),
             (request(z_axis), "reference.axis: 'z' has no model; this model serves axis x, y"),
             (request(unequal), "references[1].snap: 20830 samples"),
             (request(other_ts), "reference.sample_time"),
             (request(nan), "references[0].velocity: non-finite"),
             (request(twice), "references[1].axis: x appears twice"),
             (request(good, "magic"), "policy: unknown 'magic'"),
             (request(good, "mass+mass+"), "policy: unknown")]
    for req, needle in cases:
        res = call(ros_node, client, req)
        assert not res.success and needle in res.message, (needle, res.message)
    corrupt = tmp_path / "corrupt"
    shutil.copytree(small_model, corrupt)
    (corrupt / "x" / "tensors.pt").write_bytes(b"garbage")
    result = set_model(ros_node, corrupt)
    assert not result.successful and "corrupt or replaced file" in result.reason
    result = set_model(ros_node, "")                      # nobody unloads it from the domain
    assert not result.successful and "model: '' would unload" in result.reason
    result = set_model(ros_node, "/")
    assert not result.successful and "outside models_root" in result.reason
    assert call(ros_node, client, request(good)).success  # the old model still serves
    assert set_model(ros_node, small_model).successful
    assert call(ros_node, client, request(good)).success
    assert proc.alive() and proc.stop() == 0

    empty = ros2_run("tail_ilc_ff", "server", "--ros-args", "-r", "__node:=ff_empty")
    client2 = ros_node.create_client(GetFeedforward, "/ff_empty/get_feedforward")
    assert client2.wait_for_service(timeout_sec=60), empty.output()
    res = call(ros_node, client2, request(good))
    assert not res.success and "no model loaded" in res.message


def test_eight_concurrent_clients_100_requests_each(server, ros_node):
    proc, _ = server
    clients = [ros_node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward")
               for _ in range(8)]
    for c in clients:
        assert c.wait_for_service(timeout_sec=30)
    ref = task_msgs("test-0003")
    executor = SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)
    done, failed = [0] * 8, []
    pending = {i: c.call_async(request(ref, "mass+tail_ilc")) for i, c in enumerate(clients)}
    try:
        while pending:
            executor.spin_once(timeout_sec=1.0)
            for i, fut in list(pending.items()):
                if fut.done():
                    res = fut.result()
                    if res is None or not res.success:
                        failed.append(res)
                    done[i] += 1
                    if done[i] < 100:
                        pending[i] = clients[i].call_async(request(ref, "mass+tail_ilc"))
                    else:
                        del pending[i]
    finally:
        executor.remove_node(ros_node)
        executor.shutdown()
    assert done == [100] * 8 and not failed
    assert proc.alive()


def test_ctrl_c_under_a_burst_answers_or_finishes_every_request_first(server, ros_node):
    """SIGINT while 40 requests are in the server: those waiting their turn are answered
    busy, those computing finish, then the bag is closed and the node destroyed (no
    callback runs under a destroyed handle)."""
    proc, client = server
    ref = task_msgs("test-0004")
    futures = [client.call_async(request(ref)) for _ in range(40)]
    executor = SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)
    try:
        while not any(f.done() for f in futures):
            executor.spin_once(timeout_sec=0.5)
        assert proc.stop() == 0, proc.output()
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and not all(f.done() for f in futures):
            executor.spin_once(timeout_sec=0.2)
    finally:
        executor.remove_node(ros_node)
        executor.shutdown()
    out = proc.output()
    assert "unexpected" not in out and "InvalidHandle" not in out, out[-3000:]
    answers = [f.result() for f in futures if f.done()]
    assert all(a.success or a.message.startswith("busy") for a in answers), out[-2000:]
    assert "closed " in out and "messages" in out


def test_the_server_records_every_request(ros2_run, ros_node, small_model, tmp_path):
    from rosbags.highlevel import AnyReader
    bag = tmp_path / "ff_bag"
    proc = ros2_run("tail_ilc_ff", "server", "--ros-args", "-p", f"model:={small_model}",
                    "-p", f"record_dir:={bag}", "-p", "record_signals:=true")
    client = ros_node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward")
    assert client.wait_for_service(timeout_sec=60), proc.output()
    good = [task_msgs(f"test-000{i}") for i in range(3)]
    answers = [call(ros_node, client, request(ref, "mass+tail_ilc")) for ref in good]
    bad = call(ros_node, client, request(good[0], "magic"))
    assert all(a.success for a in answers) and not bad.success
    assert proc.stop() == 0, proc.output()
    with AnyReader([bag]) as reader:
        got: dict[str, list] = {}
        for conn, _, raw in reader.messages():
            got.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    served = got["/tail_ilc_ff/served"]
    assert [s.success for s in served] == [True, True, True, False]  # in order, none lost
    assert [s.trajectory_id for s in served] == ["test-0000", "test-0001", "test-0002",
                                                 "test-0000"]
    assert "policy: unknown 'magic'" in served[3].message and served[0].n_samples == 20833
    assert all(s.compute_time > 0 for s in served[:3])
    assert [(s.novelty, s.in_distribution) for s in served[:3]] == \
        [(a.novelty, a.in_distribution) for a in answers]
    assert [s.axis for s in served] == ["x,y"] * 4
    signals = got["/tail_ilc_ff/feedforward"]
    assert len(signals) == 6   # every axis of every answer
    for sig, ff in zip(signals, [f for a in answers for f in a.feedforwards], strict=True):
        assert sig.axis == ff.axis and np.array_equal(sig.force, from_float64_field(ff.force))


def test_restarted_under_load_answers_again(ros2_run, ros_node, small_model):
    """4 clients keep calling while the server is stopped and started again: requests
    to the stopped server time out (the client's clear error), none is answered wrongly,
    and the new server answers them all again."""
    args = ("--ros-args", "-p", f"model:={small_model}", "-p", "record:=false")
    proc = ros2_run("tail_ilc_ff", "server", *args)
    clients = [ros_node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward")
               for _ in range(4)]
    assert all(c.wait_for_service(timeout_sec=60) for c in clients), proc.output()
    req = request(task_msgs("test-0003"), "mass+tail_ilc")
    executor = SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)
    pending: dict[int, tuple] = {}
    ok = {"before": 0, "after": 0}
    timeouts, phase, down_at, back_after = 0, "before", 0.0, None
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and ok["after"] < 40:
            for i, client in enumerate(clients):
                if i not in pending:
                    pending[i] = (client.call_async(req), time.monotonic())
                    continue
                future, sent = pending[i]
                if future.done():
                    res = future.result()   # never a wrong or broken answer: served, or
                    if res.message == "busy: the server is stopping":   # told at the stop
                        del pending[i]
                        continue
                    assert res.success, res.message
                    ok[phase] += 1
                    if phase == "after" and back_after is None:
                        back_after = time.monotonic() - down_at
                    del pending[i]
                elif time.monotonic() - sent > 2.0:
                    client.remove_pending_request(future)
                    timeouts += 1
                    del pending[i]
            if phase == "before" and ok["before"] >= 40:
                assert proc.stop() == 0, proc.output()
                down_at, phase = time.monotonic(), "after"
                executor.spin_once(timeout_sec=1.0)  # calls go out while it is down
                proc = ros2_run("tail_ilc_ff", "server", *args)
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.remove_node(ros_node)
        executor.shutdown()
    assert ok["after"] >= 40, (ok, timeouts, proc.output())
    assert timeouts >= 1 and back_after is not None and back_after < 30


def test_a_full_server_answers_busy_at_once_and_keeps_serving(ros2_run, ros_node, small_model):
    """With room for one request, six maximal ones at once: those that find it taken are
    answered "busy" (not queued without bound, not dropped), and the server serves on."""
    proc = ros2_run("tail_ilc_ff", "server", "--ros-args", "-p", f"model:={small_model}",
                    "-p", "record:=false", "-p", "max_pending_requests:=1",
                    "-p", "compute_workers:=1")
    clients = [ros_node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward")
               for _ in range(6)]
    assert all(c.wait_for_service(timeout_sec=60) for c in clients), proc.output()
    longest = request(one_move((0.1, 0.3, 7.5, 250.0, 2e4), duration=23.9), "mass+nn_planar")
    futures = [c.call_async(longest) for c in clients]
    executor = SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)
    deadline = time.monotonic() + 120
    try:
        while not all(f.done() for f in futures) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.remove_node(ros_node)
        executor.shutdown()
    answers = [f.result() for f in futures]
    busy = [a for a in answers if not a.success]
    assert busy and len(busy) < len(answers), [a.message for a in answers]
    assert all(a.message == "busy: 1 requests in the server (max_pending_requests 1); "
               "try again" for a in busy), [a.message for a in busy]
    assert all(len(a.feedforward.force) == 199166 for a in answers if a.success)
    assert call(ros_node, clients[0], request(task_msgs("test-0003"))).success
    assert proc.alive()
