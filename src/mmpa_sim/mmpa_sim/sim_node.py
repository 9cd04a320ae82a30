"""``ros2 run mmpa_sim sim``: the MMPA closed loop, trial by trial, over ROS 2.

Services ``~/run_trial`` (RunTrial, any participant: at most ``max_waiting_trials``
wait, one more is answered busy) and ``~/run_trial_priority`` (the same, first in line
for the ``priority_clients``: the expert, build_dataset, the demo; trial_queue.py);
every result is published on ``~/trials``
(TrialResult, with the ``plant_id`` of the plant that ran it) and its metrics alone on
``~/trial_metrics`` (TrialMetrics: what the feedforward server watches), and, with
``publish_pose_wrench``, the measured pose on ``~/pose`` (geometry_msgs/PoseStamped)
and the commanded force/torque on ``~/wrench`` (geometry_msgs/WrenchStamped) at
``pose_wrench_rate``, stamped with the trial's own time; its health on /diagnostics at
1 Hz. Several instances run side by side under other names (``--ros-args -r
__node:=sim2``) or namespaces. The node only turns messages into
calls of ``ClosedLoopSimulator`` and back.
"""
from __future__ import annotations

import fnmatch
import threading
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy

from mmpa_model.closed_loop import ClosedLoopSimulator, TrialSignals
from mmpa_model.frequency_response import plant_margins
from mmpa_model.parameters import MMPAParameters
from mmpa_model.sim_node_settings import SimNodeSettings
from mmpa_sim.errors import Busy, TrialInputError
from mmpa_sim.pose_wrench import pose_wrench_messages
from mmpa_sim.trial_queue import TrialQueue
from mmpa_sim.trial_request import TrialInputs, parse_trial_request
from tail_ilc_common.conversions import to_float64_array, trial_metrics
from tail_ilc_common.cpu_priority import lower_cpu_priority
from tail_ilc_common.diagnostics import OK, WARN, Health, NodeDiagnostics
from tail_ilc_common.graph_names import service_clients
from tail_ilc_common.guards import guarded_service
from tail_ilc_common.node_main import run_node
from tail_ilc_common.params import declare_parameters, specs_from
from tail_ilc_common.threads import limit_compute_threads
from tail_ilc_core.metrics import error_metrics, exposure_metrics, exposure_samples
from tail_ilc_core.seeds import derived_seed
from tail_ilc_core.trajectory import AXES, windows_mask
from tail_ilc_msgs.msg import AxisResult, TrialMetrics, TrialResult
from tail_ilc_msgs.srv import RunTrial

PLANT_PARAMS = specs_from(MMPAParameters, read_only=True)  # mmpa_model's config/mmpa.yaml
NODE_PARAMS = specs_from(SimNodeSettings)  # mmpa_sim's config/sim.yaml
REQUEST_BURST = 100  # trial requests that may arrive at once, kept until taken
SERVICE_THREADS = 4  # beside the waiting requests: the running trial, the priority one,
#                      the parameter services and the timers


def axis_result(dof: int, signals: TrialSignals, window: np.ndarray,
                exposure: tuple[list, np.ndarray], with_signals: bool = True,
                noise_rms: float = 0.0) -> AxisResult:
    """A DOF's metrics in the scanning windows, and its signals unless ``with_signals``
    is False; ``exposure``: (one mask per window, its exposure in samples)."""
    m = error_metrics(signals.error[dof], window)
    x = exposure_metrics(signals.true_error[dof], window, exposure[1], exposure[0])
    result = AxisResult(
        axis=AXES[dof], peak_error_constant_velocity=m.peak_error_constant_velocity,
        rms_error_constant_velocity=m.rms_error_constant_velocity, peak_error=m.peak_error,
        peak_true_error_constant_velocity=x.peak_true_error,
        moving_average_peak=x.moving_average_peak, moving_std_peak=x.moving_std_peak,
        noise_rms=float(noise_rms))
    if with_signals:
        result.error = to_float64_array(signals.error[dof])
        result.feedforward = to_float64_array(signals.feedforward[dof])
        result.feedback = to_float64_array(signals.feedback[dof])
        result.measured_position = to_float64_array(signals.measured[dof])
        result.total_force = to_float64_array(signals.total[dof])
    return result


def scan_exposure(inputs: TrialInputs, sample_time: float, slit_m: float
                  ) -> tuple[list, np.ndarray]:
    """(a mask per scanning window, its exposure in samples: slit / the speed of the
    planar axes there)."""
    n = inputs.reference.shape[1]
    planar = inputs.reference[:2]
    speed = np.hypot(*np.gradient(planar, sample_time, axis=1))
    masks = [windows_mask(n, sample_time, w[None]) for w in inputs.windows]
    if not any(m.any() for m in masks):
        masks = [np.ones(n, dtype=bool)]
    return masks, exposure_samples(inputs.windows, speed, sample_time, slit_m)


class SimNode(Node):
    def __init__(self) -> None:
        super().__init__("mmpa_sim")
        self.params = MMPAParameters.from_mapping(
            declare_parameters(self, "mmpa_model", "mmpa.yaml", PLANT_PARAMS))
        node_values = declare_parameters(self, "mmpa_sim", "sim.yaml", NODE_PARAMS)
        lower_cpu_priority(int(node_values["cpu_nice"]))
        limit_compute_threads(int(node_values["compute_threads"]))
        self.sim = ClosedLoopSimulator(self.params)
        self.margins: dict | None = None   # the loops' margins, once known (log_margins)
        self.trials_run = 0
        qos = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
        self.results = self.create_publisher(TrialResult, "~/trials", qos)
        self.metrics = self.create_publisher(TrialMetrics, "~/trial_metrics",
                                             QoSProfile(depth=100, reliability=qos.reliability))
        burst = QoSProfile(depth=20000, reliability=QoSReliabilityPolicy.RELIABLE)  # a trial
        self.poses = self.create_publisher(PoseStamped, "~/pose", burst)
        self.wrenches = self.create_publisher(WrenchStamped, "~/wrench", burst)
        self.trial_times: list[tuple[float, float]] = []   # (monotonic end, compute [s])
        NodeDiagnostics(self, self.health)
        self.sim.run(np.zeros((6, 64)))  # compile (or load) the kernel before serving
        self.queue = TrialQueue(int(node_values["max_waiting_trials"]))
        self.priority_names = {n.strip() for n in
                               str(node_values["priority_clients"]).split(",") if n.strip()}
        self.priority_trusted, self.untrusted_clients = True, []
        self.executor_threads = self.queue.max_waiting + SERVICE_THREADS
        group = ReentrantCallbackGroup()
        # requests kept until taken (rclpy's depth of 10 loses a burst's oldest unanswered);
        # those beyond max_waiting_trials are taken and answered busy
        line = QoSProfile(depth=REQUEST_BURST, reliability=QoSReliabilityPolicy.RELIABLE)
        self.create_service(RunTrial, "~/run_trial", lambda req, res: self.on_run_trial(
            req, res, priority=False), qos_profile=line, callback_group=group)
        self.priority = self.create_service(
            RunTrial, "~/run_trial_priority", lambda req, res: self.on_run_trial(
                req, res, priority=self.priority_trusted), qos_profile=line,
            callback_group=group)
        self.create_timer(1.0, self.check_priority_clients)
        self.get_logger().info(f"closed loop stable; serving {self.get_fully_qualified_name()}"
                               "/run_trial")
        # the margins only inform (the log, /diagnostics): computed beside the serving
        # (python-control's FRD margins: about 3 s of CPU, unless the disk cache has them)
        threading.Thread(target=self.log_margins, name="loop_margins", daemon=True).start()

    def log_margins(self) -> None:
        """The nominal and true loops' margins of every DOF, logged and kept for health."""
        try:
            margins = plant_margins(self.params)
        except Exception as exc:  # noqa: BLE001 - they only inform; the sim serves on
            self.get_logger().warning(f"loop margins not computed: {exc!r}")
            return
        for name, loops in margins.items():
            for axis, m in zip(AXES, loops, strict=True):
                self.get_logger().info(
                    f"{name} loop {axis}: crossover {m.crossover_hz:.1f} Hz, phase margin "
                    f"{m.phase_margin_deg:.1f} deg, modulus margin {m.modulus_margin:.2f}")
        self.margins = margins

    def check_priority_clients(self) -> None:
        """Priority only while every node holding a client of ~/run_trial_priority is
        one of ``priority_clients``; a change is logged, naming the others."""
        name = self.resolve_service_name(self.priority.srv_name)
        others = sorted(n for n in service_clients(self, [name])[name] if not any(
            fnmatch.fnmatchcase(n.rsplit("/", 1)[-1], p) for p in self.priority_names))
        if others != self.untrusted_clients:
            if others:
                self.get_logger().warning(f"{name} has no priority while "
                                          f"{', '.join(others)} hold a client of it")
            else:
                self.get_logger().info(f"{name}: priority again")
        self.untrusted_clients, self.priority_trusted = others, not others

    def on_run_trial(self, request, response, priority: bool = False):
        """One trial in its turn (trial_queue.py)."""
        try:
            with self.queue.turn(priority):
                return self.run_trial(request, response)
        except Busy as exc:
            response.success, response.message = False, str(exc)
            return response

    @guarded_service
    def run_trial(self, request, response):
        try:
            inputs: TrialInputs = parse_trial_request(
                request, self.params.sample_time, self.get_parameter("max_samples").value,
                self.params.outside_stroke)
        except TrialInputError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().warning(f"trial refused: {exc}")
            return response
        seed = request.noise_seed if request.noise_seed >= 0 else self._next_seed()
        start_ns = self.get_clock().now().nanoseconds
        started = time.perf_counter()
        signals = self.sim.run(inputs.reference, inputs.feedforward,
                               np.random.SeedSequence(seed))
        elapsed = time.perf_counter() - started
        self.trials_run += 1
        self.trial_times = [*self.trial_times[-999:], (time.monotonic(), elapsed)]
        if signals.diverged_at is not None:
            k = signals.diverged_at
            dof = int(np.argmax(np.abs(signals.error[:, k])))
            response.success = False
            response.message = (
                f"trial diverged: |error| of axis {AXES[dof]} exceeded divergence_limit "
                f"{self.params.divergence_limit} at t = {k * self.params.sample_time:.4f} s "
                f"(sample {k}); trial stopped")
            self.get_logger().warning(response.message)
            return response
        n = inputs.reference.shape[1]
        window = windows_mask(n, self.params.sample_time, inputs.windows)
        if not window.any():
            window[:] = True  # windows of no whole sample: the whole trial
        exposure = scan_exposure(inputs, self.params.sample_time,
                                 self.get_parameter("exposure_slit").value)
        dofs = range(6) if request.all_axes else inputs.moving
        result = TrialResult(
            trajectory_id=inputs.trajectory_id, trial=request.trial, policy=request.policy,
            axes=[axis_result(d, signals, window, exposure, d in inputs.moving
                              or not request.held_metrics_only, self.params.noise_rms[d])
                  for d in dofs],
            sample_time=self.params.sample_time,
            constant_velocity_start=float(inputs.windows[0, 0]),
            constant_velocity_end=float(inputs.windows[0, 1]), noise_seed=seed,
            compute_time=elapsed, constant_velocity_windows=to_float64_array(
                inputs.windows.ravel()),
            exposure_time=float(np.median(exposure[1]) * self.params.sample_time),
            plant_id=self.params.fingerprint,
            served_id=next((ff.served_id for ff in request.feedforward if ff.served_id),
                           "")[:64])  # an id, not a payload
        result.header.stamp = self.get_clock().now().to_msg()
        response.result = result
        response.success, response.message = True, "ok"
        self.results.publish(result)
        self.metrics.publish(trial_metrics(result, self.get_fully_qualified_name()))
        if self.get_parameter("publish_pose_wrench").value:
            poses, wrenches = pose_wrench_messages(
                signals.measured, signals.total, start_ns, self.params.sample_time,
                self.get_parameter("pose_wrench_rate").value)
            for pose, wrench in zip(poses, wrenches, strict=True):
                self.poses.publish(pose)
                self.wrenches.publish(wrench)
        return response

    def health(self) -> Health:
        """Margins of the true loops, trials run, trial rate and compute time."""
        now = time.monotonic()
        recent = [c for t, c in self.trial_times if now - t <= 10.0]
        values = {"trials_run": self.trials_run, "trials_per_s_last_10s": len(recent) / 10.0,
                  "compute_ms_last": 1e3 * self.trial_times[-1][1] if self.trial_times else 0.0,
                  "notch": self.params.notch}
        note = ""
        if self.margins is None:
            note = "; loop margins being computed"
        else:
            x = self.margins["true"][0]
            values.update(x_crossover_hz=x.crossover_hz, x_phase_margin_deg=x.phase_margin_deg,
                          x_modulus_margin=x.modulus_margin)
        values.update(answered_busy=self.queue.refused,
                      priority_clients_untrusted=",".join(self.untrusted_clients))
        if self.untrusted_clients:
            return Health(WARN, f"~/run_trial_priority has no priority: "
                          f"{', '.join(self.untrusted_clients)} hold a client of it", values)
        return Health(OK, f"{self.trials_run} trials; {len(recent) / 10.0:.1f} trials/s{note}",
                      values)

    def _next_seed(self) -> int:
        """Seed of this node's n-th trial, from (seed, node name, n): reproducible per
        node and different between nodes."""
        return derived_seed(int(self.params.seed), self.get_fully_qualified_name(),
                            self.trials_run)


def main(args=None) -> int:
    return run_node("mmpa_sim", SimNode, args=args, executor=lambda node: MultiThreadedExecutor(
        num_threads=node.executor_threads))


if __name__ == "__main__":
    raise SystemExit(main())
