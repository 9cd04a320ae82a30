"""``ros2 run mmpa_sim sim`` over DDS: a full 20833-sample trial, every bad input (the
node keeps serving), a diverging trial, two sim nodes in parallel, a refused design."""
import math
import time

import numpy as np
import pytest
import yaml
from conftest import ROOT
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, QoSReliabilityPolicy
from ros_testing import call, spin_until

from mmpa_model.feedforward import mass_feedforward
from mmpa_model.parameters import load_parameters
from tail_ilc_common.conversions import from_float64_field, to_float64_array, trajectory_to_msg
from tail_ilc_core.trajectory import MotionProfile
from tail_ilc_msgs.msg import FeedforwardSignal, TrialResult
from tail_ilc_msgs.srv import RunTrial
from trajectory_server.generate import generate_trajectory

PARAMS = load_parameters(ROOT / "src/mmpa_model/config/mmpa.yaml")
TRAJ = generate_trajectory(MotionProfile(0.2, 0.3, 7.5, 250.0, 2e4), start_time=0.1,
                           duration=2.5, trajectory_id="t-node")


def wait_ready(proc, node, client, timeout=60.0):
    if not client.wait_for_service(timeout_sec=timeout):
        pytest.fail(f"{proc.cmd} did not come up:\n{proc.output()}")


def trial_request(traj=TRAJ, axis="x", ff=True, **fields):
    ref = trajectory_to_msg(traj)
    ref.axis = axis
    req = RunTrial.Request(references=[ref], trial=fields.pop("trial", 0),
                           policy="mass" if ff else "none", noise_seed=5)
    if ff:
        force = mass_feedforward(PARAMS, 0, traj.acceleration, traj.jerk, traj.snap)
        req.feedforward = [FeedforwardSignal(axis=axis, sample_time=traj.sample_time,
                                             force=to_float64_array(force), policy="mass")]
    for name, value in fields.items():
        setattr(req, name, value)
    return req


@pytest.fixture
def sim(ros2_run, ros_node):
    proc = ros2_run("mmpa_sim", "sim", "--ros-args", "-p", "max_samples:=30000")
    client = ros_node.create_client(RunTrial, "/mmpa_sim/run_trial")
    wait_ready(proc, ros_node, client)
    return proc, client


def test_full_trial_round_trip_and_published_result(sim, ros_node):
    proc, client = sim
    published = []
    ros_node.create_subscription(TrialResult, "/mmpa_sim/trials", published.append,
                                 QoSProfile(depth=5, reliability=QoSReliabilityPolicy.RELIABLE))
    spin_until(ros_node, lambda: ros_node.count_publishers("/mmpa_sim/trials") > 0)
    res = call(ros_node, client, trial_request(trial=4), timeout=30)
    assert res.success, res.message
    result = res.result
    assert result.trajectory_id == "t-node" and result.trial == 4 and result.policy == "mass"
    assert [a.axis for a in result.axes] == ["x"] and result.noise_seed == 5
    x = result.axes[0]
    error = from_float64_field(x.error)
    assert len(error) == 20833 and len(x.measured_position) == 20833
    window = TRAJ.constant_velocity_mask()
    assert x.peak_error_constant_velocity == pytest.approx(np.max(np.abs(error[window])))
    assert 1e-9 < x.peak_error_constant_velocity < 5e-6
    assert x.peak_error >= x.peak_error_constant_velocity
    total = from_float64_field(x.total_force)
    assert np.allclose(total, from_float64_field(x.feedback) + from_float64_field(x.feedforward))
    assert spin_until(ros_node, lambda: len(published) >= 1)
    assert published[0].axes[0].peak_error == x.peak_error
    # Same seed, same trial: deterministic. all_axes: six results.
    again = call(ros_node, client, trial_request(trial=4, all_axes=True), timeout=30)
    assert [a.axis for a in again.result.axes] == ["x", "y", "z", "rx", "ry", "rz"]
    assert again.result.axes[0].peak_error == x.peak_error
    # the exposure: the 8 mm slit (config/sim.yaml) over the scan speed of the window
    speed = np.median(np.abs(TRAJ.velocity[window]))
    assert result.exposure_time == pytest.approx(0.008 / speed, rel=0.01)
    assert all(a.moving_std_peak > 0 for a in again.result.axes)
    lean = call(ros_node, client, trial_request(trial=4, all_axes=True,
                                                held_metrics_only=True), timeout=30)
    assert [len(a.error) for a in lean.result.axes] == [20833] + [0] * 5
    assert [a.moving_average_peak for a in lean.result.axes] == \
        [a.moving_average_peak for a in again.result.axes]
    assert proc.stop() == 0, proc.output()


def _bad_requests():
    short = generate_trajectory(MotionProfile(0.05, 0.3, 7.5, 250.0, 2e4), duration=1.0)
    other_ts = generate_trajectory(MotionProfile(0.05, 0.3, 7.5, 250.0, 2e4), duration=2.5,
                                   sample_time=100e-6)
    long = generate_trajectory(MotionProfile(0.05, 0.3, 7.5, 250.0, 2e4), duration=4.8)
    cases = []
    req = trial_request()
    req.references.append(trajectory_to_msg(short))
    req.references[1].axis = "y"
    cases.append((req, "references[1].position: 8333 samples"))
    req = trial_request()
    req.references.append(trajectory_to_msg(TRAJ))
    req.references[1].axis = "y"
    req.references[1].sample_time = 1e-4
    cases.append((req, "references[1].sample_time"))
    cases.append((trial_request(other_ts, ff=False), "references[0].sample_time"))
    req = trial_request()
    pos = from_float64_field(req.references[0].position)
    pos[100] = math.nan
    req.references[0].position = to_float64_array(pos)
    cases.append((req, "references[0].position: non-finite"))
    cases.append((trial_request(axis="w", ff=False), "references[0].axis"))
    req = trial_request()
    req.references.append(trajectory_to_msg(TRAJ))
    cases.append((req, "appears twice"))
    req = trial_request()
    req.feedforward[0].force = to_float64_array(np.zeros(100))
    cases.append((req, "feedforward[0].force: 100 samples"))
    req = trial_request()
    req.feedforward[0].axis = "y"
    cases.append((req, "feedforward[0].axis"))
    req = trial_request()
    force = from_float64_field(req.feedforward[0].force)
    force[7] = math.inf
    req.feedforward[0].force = to_float64_array(force)
    cases.append((req, "feedforward[0].force: non-finite"))
    cases.append((trial_request(long, ff=False), "max_samples = 30000"))
    cases.append((RunTrial.Request(), "references: at least one"))
    req = trial_request()
    req.references[0].constant_velocity_windows = to_float64_array(np.array([0.2, 0.5, 0.7]))
    cases.append((req, "references[0].constant_velocity_windows: 3 values"))
    req = trial_request()
    req.references[0].constant_velocity_windows = to_float64_array(np.array([0.2, 9.0]))
    cases.append((req, "references[0].constant_velocity_windows: window (0.2, 9.0)"))
    req = trial_request()
    req.references[0].position = to_float64_array(from_float64_field(
        req.references[0].position) + 0.2)
    cases.append((req, "references[0].position: x = 0.2"))
    req = trial_request()
    req.feedforward[0].force = to_float64_array(np.full(20833, 5e4))
    cases.append((req, "trial diverged"))
    return cases


def test_every_bad_input_is_refused_and_the_node_keeps_serving(sim, ros_node):
    proc, client = sim
    for req, needle in _bad_requests():
        res = call(ros_node, client, req, timeout=30)
        assert not res.success and needle in res.message, (needle, res.message)
        assert proc.alive()
    res = call(ros_node, client, trial_request(), timeout=30)
    assert res.success, res.message
    assert proc.stop() == 0, proc.output()


def test_two_sim_nodes_serve_in_parallel(ros2_run, ros_node):
    procs = [ros2_run("mmpa_sim", "sim"), ros2_run("mmpa_sim", "sim", "--ros-args", "-r",
                                                   "__node:=mmpa_sim_2")]
    clients = [ros_node.create_client(RunTrial, "/mmpa_sim/run_trial"),
               ros_node.create_client(RunTrial, "/mmpa_sim_2/run_trial")]
    for proc, client in zip(procs, clients, strict=True):
        wait_ready(proc, ros_node, client)
    futures = [c.call_async(trial_request(trial=i)) for i, c in enumerate(clients)]
    executor = SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)
    for future in futures:
        executor.spin_until_future_complete(future, timeout_sec=30)
    executor.remove_node(ros_node)
    executor.shutdown()
    results = [f.result() for f in futures]
    assert all(r is not None and r.success for r in results)
    assert results[0].result.axes[0].peak_error == results[1].result.axes[0].peak_error
    for proc in procs:
        assert proc.stop() == 0, proc.output()


def test_an_unstable_design_is_refused_at_start(ros2_run):
    proc = ros2_run("mmpa_sim", "sim", "--ros-args", "-p",
                    "crossover:=[100.0, 100.0, 3.0, 80.0, 80.0, 80.0]")
    assert proc.proc.wait(60) == 1
    assert "cannot start" in proc.output() and "unstable" in proc.output()


def test_standard_messages_pose_wrench_and_diagnostics(ros2_run, ros_node):
    """Switched on, a trial goes out as geometry_msgs (PoseStamped, WrenchStamped) at the
    configured rate, stamped with the trial's own time; the node's health is on
    /diagnostics (diagnostic_msgs) once a second."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped, WrenchStamped

    proc = ros2_run("mmpa_sim", "sim", "--ros-args", "-p", "publish_pose_wrench:=true",
                    "-p", "pose_wrench_rate:=500.0")
    client = ros_node.create_client(RunTrial, "/mmpa_sim/run_trial")
    wait_ready(proc, ros_node, client)
    qos = QoSProfile(depth=20000, reliability=QoSReliabilityPolicy.RELIABLE)
    poses, wrenches, health = [], [], []
    ros_node.create_subscription(PoseStamped, "/mmpa_sim/pose", poses.append, qos)
    ros_node.create_subscription(WrenchStamped, "/mmpa_sim/wrench", wrenches.append, qos)
    ros_node.create_subscription(DiagnosticArray, "/diagnostics", health.append, 10)
    assert spin_until(ros_node, lambda: ros_node.count_publishers("/mmpa_sim/pose") > 0)
    spin_until(ros_node, lambda: False, 0.5)
    res = call(ros_node, client, trial_request(all_axes=True), timeout=30)
    assert res.success, res.message
    step = 17  # ceil(1 / (500 Hz * 120 us)): at most 500 Hz
    expected = len(range(0, 20833, step))
    assert spin_until(ros_node, lambda: len(wrenches) == expected == len(poses), 30), \
        (len(poses), len(wrenches), expected)
    x = res.result.axes[0]
    measured = from_float64_field(x.measured_position)
    assert [p.pose.position.x for p in poses[:5]] == list(measured[:5 * step:step])
    assert wrenches[100].wrench.force.x == from_float64_field(x.total_force)[100 * step]
    t = np.array([p.header.stamp.sec * 10**9 + p.header.stamp.nanosec for p in poses])
    assert np.all(np.abs(np.diff(t) - step * 120_000) <= 1)  # [ns]
    assert poses[0].header.frame_id == "mmpa_stator"
    q = poses[-1].pose.orientation
    assert abs(q.x**2 + q.y**2 + q.z**2 + q.w**2 - 1) < 1e-12
    def sim_health() -> list[dict]:
        return [{kv.key: kv.value for kv in s.values} for a in health for s in a.status
                if s.name == "/mmpa_sim"]

    # the loops' margins are computed beside the serving: they reach /diagnostics after
    assert spin_until(ros_node, lambda: any("x_crossover_hz" in v for v in sim_health()), 30)
    values = next(v for v in sim_health() if "x_crossover_hz" in v)
    assert float(values["x_crossover_hz"]) == pytest.approx(97.65, abs=0.1)
    log = proc.output()   # start-up does not wait for them
    assert log.index("serving /mmpa_sim/run_trial") < log.index("true loop x: crossover 97.7 Hz")
    assert proc.stop() == 0, proc.output()


def test_the_node_declares_the_plant_and_its_own_parameters_from_their_packages(tmp_path):
    """The plant's parameters are mmpa_model's (one ParamSpec per MMPAParameters field),
    the node's own are SimNodeSettings' (generated into mmpa_sim's config/sim.yaml); a
    sim's params file with both still loads as a plant (load_parameters skips exactly the
    node's own)."""
    from dataclasses import fields

    from mmpa_model.parameters import SIM_NODE_PARAMETERS, MMPAParameters, write_parameters
    from mmpa_sim.sim_node import NODE_PARAMS, PLANT_PARAMS
    from tail_ilc_core.config import load_defaults

    assert set(PLANT_PARAMS) == {f.name for f in fields(MMPAParameters)}
    node_file = ROOT / "src/mmpa_sim/config/sim.yaml"
    assert set(NODE_PARAMS) == SIM_NODE_PARAMETERS == set(load_defaults(node_file))
    assert not SIM_NODE_PARAMETERS & set(PLANT_PARAMS)
    path = write_parameters(PARAMS.replace(mass=9.0), tmp_path / "sim.yaml")
    data = yaml.safe_load(path.read_text())
    data["/**"]["ros__parameters"].update(load_defaults(node_file))
    path.write_text(yaml.safe_dump(data))
    assert load_parameters(path).mass == 9.0
    data["/**"]["ros__parameters"]["publish_pose_wrenchh"] = True
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match="publish_pose_wrenchh"):
        load_parameters(path)


def test_a_flood_of_trials_is_answered_busy_and_the_learners_go_first(sim, ros_node):
    """16 trials at once on ~/run_trial: at most max_waiting_trials (4) wait beside the
    one running, the rest are answered busy at once; a ~/run_trial_priority request sent
    after them runs before the public ones still waiting. A node not among
    priority_clients holding a client of it takes the priority away (WARN)."""
    import rclpy
    proc, _ = sim
    # the 16 answers come back at once: a client's default response queue (depth 10)
    # may drop the oldest before they are taken, so this client keeps every one
    client = ros_node.create_client(RunTrial, "/mmpa_sim/run_trial", qos_profile=QoSProfile(
        depth=32, reliability=QoSReliabilityPolicy.RELIABLE))
    assert client.wait_for_service(timeout_sec=30)
    learner = rclpy.create_node("tail_ilc_demo_learner", context=ros_node.context)
    priority = learner.create_client(RunTrial, "/mmpa_sim/run_trial_priority")
    assert priority.wait_for_service(timeout_sec=30)
    order = []
    public = [client.call_async(trial_request()) for _ in range(16)]
    for k, f in enumerate(public):
        f.add_done_callback(lambda _f, k=k: order.append(k))
    assert spin_until(ros_node, lambda: sum(f.done() for f in public) >= 5, 60)
    late = priority.call_async(trial_request(trial=7))
    late.add_done_callback(lambda _f: order.append("priority"))
    executor = SingleThreadedExecutor(context=ros_node.context)
    for n in (ros_node, learner):
        executor.add_node(n)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (late.done() and all(f.done() for f in public)):
        executor.spin_once(timeout_sec=0.1)
    for n in (ros_node, learner):
        executor.remove_node(n)
    executor.shutdown()
    learner.destroy_node()
    busy = [f.result() for f in public if not f.result().success]
    assert len(busy) >= 16 - 5 - 1 and all("busy:" in r.message for r in busy), \
        [r.message for r in busy]
    ran = [k for k in order if k == "priority" or public[k].result().success]
    assert late.result().success and ran.index("priority") < len(ran) - 1, ran
    ros_node.create_client(RunTrial, "/mmpa_sim/run_trial_priority")  # not a learner's
    assert spin_until(ros_node, lambda: "has no priority while" in proc.output(), 10), \
        proc.output()
