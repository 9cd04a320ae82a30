"""``ros2 run ilc_expert expert``: the expert ILC as the action ``~/learn``
(LearnFeedforward), with per-trial feedback, cancellable; trials run on the sims
through their ``run_trial`` services (several goals run at once on several sims).

A goal may start warm (trial 0 applies the signals it names, or with ``warm_start`` the
feedforward server's default answer) and may name a dataset: the learned task is then
appended to ``<datasets_dir>/<dataset>`` with its provenance, where the server's refit
finds it."""
from __future__ import annotations

import math
import threading
import traceback
from pathlib import Path

import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy

from expert_dataset.dataset import ExpertDatasetWriter, expert_record
from ilc_expert.admission import admission_problem
from ilc_expert.certificate import convergence_certificate
from ilc_expert.goal_queue import GoalQueue
from ilc_expert.learning import Learner, policy_label
from ilc_expert.settings import (
    ILC_MANIFEST_KEYS,
    PARAMS,
    ilc_manifest,
    ilc_settings,
    model_parameters,
    provenance,
    sim_names,
)
from ilc_expert.sim_client import SimPool, SimTrialRunner, priority_service
from ilc_expert.warm_start import (
    initial_from_answer,
    initial_from_signals,
    served_request,
    signal_problem,
)
from tail_ilc_common.conversions import from_float64_field, to_float64_array, trajectory_from_msg
from tail_ilc_common.cpu_priority import lower_cpu_priority
from tail_ilc_common.diagnostics import OK, WARN, Health, NodeDiagnostics
from tail_ilc_common.graph_names import service_servers
from tail_ilc_common.guards import safe_id
from tail_ilc_common.node_main import run_node
from tail_ilc_common.params import declare_parameters
from tail_ilc_common.service_call import (
    OnDemandClient,
    ServiceTimeout,
    call_from_thread,
    shared_service_qos,
)
from tail_ilc_core.reference_check import reference_problem
from tail_ilc_core.trajectory import AXES, DERIVATIVES, sample_count_problem
from tail_ilc_msgs.action import LearnFeedforward
from tail_ilc_msgs.msg import FeedforwardSignal
from tail_ilc_msgs.srv import GetFeedforward

EXECUTOR_THREADS = 8  # goals running at once: all but two (sims' answers, services, timers)


def validate_goal(goal, max_samples: int, sample_time: float) -> str | None:
    """What is wrong with a goal, or None (references longer than the plant's
    ``max_samples`` are refused before anything is computed from them; ``sample_time``
    [s]: the plant's)."""
    if not goal.references:
        return "references: at least one Trajectory is needed"
    for i, ref in enumerate(goal.references):
        if problem := sample_count_problem(f"references[{i}].position", len(ref.position),
                                           max_samples, "the plant's longest trial"):
            return problem
    if goal.max_trials < 1:
        return f"max_trials: {goal.max_trials} must be >= 1"
    if not (math.isfinite(goal.tolerance) and goal.tolerance >= 0):
        return f"tolerance: {goal.tolerance!r} must be finite and >= 0 m"
    for i, ref in enumerate(goal.references):
        if ref.axis not in AXES:
            return f"references[{i}].axis: {ref.axis!r} is not one of {' '.join(AXES)}"
    if len({r.axis for r in goal.references}) != len(goal.references):
        return "references: an axis appears twice"
    for i, ref in enumerate(goal.references):
        if not abs(ref.sample_time - sample_time) <= 1e-9 * sample_time:
            return (f"references[{i}].sample_time: {ref.sample_time!r} s, the plant samples "
                    f"at {sample_time} s")
        if problem := consistency_problem(ref, f"references[{i}]"):
            return problem
    if goal.dataset:
        try:
            safe_id(goal.dataset, "dataset")
        except ValueError as exc:
            return str(exc)
    return signal_problem(goal.initial_feedforward, goal.references)


def consistency_problem(ref, field: str) -> str | None:
    """A reference whose signals are not the derivatives of its position, or that is not
    at rest at both ends (tail_ilc_core.reference_check), named; None when it is one
    motion."""
    if not (math.isfinite(ref.sample_time) and ref.sample_time > 0):
        return f"{field}.sample_time: {ref.sample_time!r} must be a period > 0 s"
    signals = {}
    for name in DERIVATIVES:
        values = from_float64_field(getattr(ref, name))
        if len(values) != len(ref.position):
            return f"{field}.{name}: {len(values)} samples, position has {len(ref.position)}"
        if not np.all(np.isfinite(values)):
            return f"{field}.{name}: a value is not finite"
        signals[name] = values
    return reference_problem(signals, ref.sample_time, field)


class ExpertNode(Node):
    def __init__(self) -> None:
        super().__init__("ilc_expert")
        self.values = declare_parameters(self, "ilc_expert", "expert.yaml", PARAMS)
        lower_cpu_priority(int(self.values["cpu_nice"]))
        self.params = model_parameters(self.values)
        self.pool = SimPool(self, sim_names(self.values), MutuallyExclusiveCallbackGroup())
        self.feedforward = OnDemandClient(self, GetFeedforward,  # for warm starts only
                                          self.values["feedforward_service"],
                                          qos_profile=shared_service_qos(),
                                          callback_group=MutuallyExclusiveCallbackGroup())
        self.writers: dict[str, ExpertDatasetWriter] = {}
        self.writers_lock = threading.Lock()
        self.queue = GoalQueue(self.pool, self.start_goal, EXECUTOR_THREADS - 2,
                               int(self.values["max_waiting_goals"]),
                               is_cancelled=lambda handle: handle.is_cancel_requested)
        self.assigned: dict[bytes, str | None] = {}  # goal id -> the sim it was started on
        burst = QoSProfile(depth=self.queue.max_waiting + EXECUTOR_THREADS,
                           reliability=QoSReliabilityPolicy.RELIABLE)
        self.action = ActionServer(
            self, LearnFeedforward, "~/learn", execute_callback=self.execute,
            goal_callback=self.on_goal, handle_accepted_callback=self.on_accepted,
            cancel_callback=lambda _goal: CancelResponse.ACCEPT,
            callback_group=ReentrantCallbackGroup(),
            # a burst of goals is kept until taken (rclpy's depth of 10 loses the rest)
            goal_service_qos_profile=burst, result_service_qos_profile=burst,
            cancel_service_qos_profile=burst,
            result_timeout=int(self.values["result_timeout"]))  # finished goals not kept longer
        self.get_logger().info(f"serving {self.get_fully_qualified_name()}/learn; sims: "
                               f"{', '.join(self.pool.names()) or 'discovered per goal'}")
        self.create_timer(0.2, self.on_timer)
        self.create_timer(2.0, self.check_sims)
        self.goals = {"running": 0, "succeeded": 0, "aborted": 0, "canceled": 0}
        self.last_goal: dict = {}
        NodeDiagnostics(self, self.health)

    def health(self) -> Health:
        """The certificate of x and y, the sims, the goals and the last one's convergence."""
        settings = ilc_settings({n: self.value(n) for n in PARAMS})
        certs = {f"certificate_{AXES[d]}": convergence_certificate(self.params, d,
                                                                  settings).value
                 for d in (0, 1)}
        level = OK if all(v < 1 for v in certs.values()) and not self.pool.suspect else WARN
        suspect = "".join(f"; not used: {s} ({p})" for s, p in self.pool.suspect.items())
        return Health(level, f"{self.goals['running']} goals running, {len(self.queue)} "
                      f"waiting; sims: {', '.join(self.pool.names()) or 'none found'}{suspect}",
                      {**certs, **self.goals, "waiting": len(self.queue), **self.last_goal})

    def on_goal(self, goal) -> GoalResponse:
        """A malformed goal is rejected here (ROS convention), with the reason logged;
        one that fails later (certificate, a sim that refuses it) ends aborted."""
        problem = validate_goal(goal, self.params.max_samples, self.params.sample_time)
        if problem is None and not self.queue.reserve():  # taken here: callbacks run at once
            problem = (f"busy: {self.queue.max_waiting} goals wait for a sim "
                       f"(max_waiting_goals {self.queue.max_waiting})")
        if problem is not None:
            self.get_logger().warning(f"goal rejected: {problem}")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def on_accepted(self, goal_handle) -> None:
        """An accepted goal waits in the queue (holding no thread) until a sim is free."""
        self.queue.submit(goal_handle)
        if self.queue.waits(goal_handle):
            self.get_logger().info(
                f"goal {goal_handle.request.references[0].id} waits for a sim "
                f"({len(self.queue)} waiting; sims: {', '.join(self.pool.names()) or 'none yet'})")

    def start_goal(self, goal_handle, sim: str | None) -> None:
        """Run a goal on its sim (None: it ends at once, cancelled or with no sim)."""
        self.assigned[bytes(goal_handle.goal_id.uuid)] = sim
        goal_handle.execute()

    def on_timer(self) -> None:
        """Start waiting goals on sims that became free or ready; say when a named sim
        becomes usable (or stops being so)."""
        self.queue.dispatch(self.value("sim_wait"))
        for name, ready in self.pool.readiness_changes():
            self.get_logger().info(f"sim {name}: {'ready' if ready else 'not available'}")

    def check_sims(self) -> None:
        """Sims whose service has another server, or a server of another name, are not
        used while that lasts (a duplicate node, an impostor); said when it starts and
        ends."""
        sims = self.pool.fixed or self.pool.names() + list(self.pool.suspect)
        servers = service_servers(self, [priority_service(s) for s in sims])
        for service, problem in self.pool.check_servers(
                {s: servers[priority_service(s)] for s in sims}):
            if problem:
                self.get_logger().warning(f"sim {service} not used: {problem}")
            else:
                self.get_logger().info(f"sim {service} used again: one server, its own")

    def value(self, name: str):
        return self.get_parameter(name).value

    def execute(self, goal_handle):
        """The goal, learned; an unexpected failure aborts it with the reason and the
        node keeps serving."""
        sim = self.assigned.pop(bytes(goal_handle.goal_id.uuid), None)
        try:
            return self.learn_goal(goal_handle, sim)
        except Exception as exc:  # noqa: BLE001 - nothing a goal holds may kill the node
            self.get_logger().error(f"goal aborted on an unexpected {exc!r}\n"
                                    f"{traceback.format_exc()}")
            self.goals["aborted"] += 1
            goal_handle.abort()
            return LearnFeedforward.Result(message=f"internal error: {exc!r}")
        finally:
            self.queue.finished()

    def initial(self, goal) -> tuple[dict, str, str]:
        """(trial 0's feedforward per DOF, its policy, a note): the goal's signals, or the
        server's answer when it asks for a warm start (cold, said in the note, when the
        server does not answer or refuses)."""
        if goal.initial_feedforward:
            policy = goal.initial_feedforward[0].policy or "given"
            return initial_from_signals(goal.initial_feedforward, goal.references), policy, ""
        if not goal.warm_start:
            return {}, "", ""
        try:
            with self.feedforward.client() as client:
                answer = call_from_thread(client, served_request(goal.references),
                                          self.value("feedforward_timeout"),
                                          say=self.get_logger().info)
            initial, policy = initial_from_answer(answer, goal.references)
        except (ServiceTimeout, ValueError) as exc:
            self.get_logger().warning(f"warm start of {goal.references[0].id}: {exc}; "
                                      "starting cold")
            return {}, "", f"warm start failed ({exc}), started cold; "
        return initial, policy, ""

    def prepare(self, goal) -> Learner:
        """The learner of a goal; ValueError with the reason otherwise."""
        # checked when accepted too
        problem = validate_goal(goal, self.params.max_samples, self.params.sample_time)
        if problem is not None:
            raise ValueError(problem)
        return Learner(  # a refused certificate is a CertificateError, a ValueError
            self.params, {AXES.index(r.axis): trajectory_from_msg(r) for r in goal.references},
            ilc_settings({n: self.value(n) for n in PARAMS}), self.value("mode"),
            force=self.value("force"))

    def learn_goal(self, goal_handle, sim: str | None):
        goal = goal_handle.request
        result = LearnFeedforward.Result()
        if sim is None and goal_handle.is_cancel_requested:
            result.message = "canceled while waiting for a sim"
            goal_handle.canceled()
            self.goals["canceled"] += 1
            return result
        try:
            if sim is None:
                raise ValueError(f"no sim answered within sim_wait = {self.value('sim_wait')}"
                                 f" s (known: {', '.join(self.pool.names()) or 'none'})")
            try:
                learner = self.prepare(goal)
                initial, initial_policy, note = self.initial(goal)
            except BaseException:
                self.pool.release(sim)
                raise
        except ValueError as exc:
            result.message = str(exc)
            self.get_logger().warning(f"goal aborted: {exc}")
            goal_handle.abort()
            self.goals["aborted"] += 1
            return result
        policy = policy_label(learner.mode)
        result.initial_policy = initial_policy or ("mass" if learner.mode == "correction"
                                                   else "none")
        runner = SimTrialRunner(self.pool.client(sim), list(goal.references), policy,
                                self.value("trial_timeout"), noise_seed=self.value("noise_seed"),
                                initial_policy=initial_policy)

        def feedback(k, outcome):
            goal_handle.publish_feedback(LearnFeedforward.Feedback(
                trial=k, peak_error_constant_velocity=[
                    outcome.peak_error_constant_velocity[d] for d in learner.references]))

        self.goals["running"] += 1
        try:
            learned = learner.learn(runner, goal.max_trials, goal.tolerance,
                                    self.value("patience"), on_trial=feedback,
                                    should_stop=lambda: goal_handle.is_cancel_requested,
                                    initial=initial)
        finally:
            self.pool.release(sim)
            self.goals["running"] -= 1
        self.fill_result(result, goal, learned, runner, f"{note}{learned.message} (sim {sim})")
        if goal.dataset and not learned.failed and not goal_handle.is_cancel_requested:
            self.append(result, goal, learner, learned, runner, sim)
        if goal_handle.is_cancel_requested:
            goal_handle.canceled()
            self.goals["canceled"] += 1
        elif learned.failed:
            goal_handle.abort()
            self.goals["aborted"] += 1
        else:
            goal_handle.succeed()
            self.goals["succeeded"] += 1
        return result

    def fill_result(self, result, goal, learned, runner: SimTrialRunner, message: str) -> None:
        """The action's result from a learning run (and the node's last-goal status)."""
        result.converged, result.trials, result.message = (learned.converged, learned.trials,
                                                           message)
        first = goal.references[0]
        result.feedforward = [FeedforwardSignal(
            trajectory_id=first.id, axis=AXES[d], sample_time=first.sample_time,
            policy=runner.policy, force=to_float64_array(f)) for d, f in learned.applied.items()]
        if learned.best_trial in runner.results:
            result.final = runner.results[learned.best_trial]
        self.get_logger().info(f"goal {first.id}: {message}")
        self.last_goal = {"last_goal": first.id, "last_trials": learned.trials,
                          "last_converged": learned.converged,
                          "last_peak_error_m": learned.best_peak}


    def writer(self, name: str) -> ExpertDatasetWriter:
        """The writer of dataset ``name`` (created with this expert's ILC settings, or
        continued when those match: ValueError naming the differences otherwise)."""
        with self.writers_lock:
            if name not in self.writers:
                values = {n: self.value(n) for n in PARAMS}
                manifest = {"set": name, "axis": "class", **ilc_manifest(values, self.params),
                            "max_trials": values["max_trials"],
                            "tolerance": values["tolerance"], "noise_seed": values["noise_seed"]}
                self.writers[name] = ExpertDatasetWriter(
                    Path(self.value("datasets_dir")) / name, manifest,
                    compare=ILC_MANIFEST_KEYS)
            return self.writers[name]

    def append(self, result, goal, learner: Learner, learned, runner: SimTrialRunner,
               sim: str) -> None:
        """The learned task into the goal's dataset, with its provenance; a task the
        dataset holds (or a dataset of other ILC settings) is refused in the message."""
        best = runner.results.get(learned.best_trial)
        noise = {AXES.index(a.axis): a.noise_rms for a in best.axes} if best else {}
        problem = admission_problem(learned, noise, getattr(best, "plant_id", ""),
                                    int(self.value("append_min_trials")),
                                    float(self.value("append_noise_factor")))
        if problem is not None:
            result.message += f"; not appended to {goal.dataset}: {problem}"
            self.get_logger().warning(f"goal {goal.references[0].id}: not appended to "
                                      f"{goal.dataset}: {problem}")
            return
        record = expert_record(goal.references[0].id, learner.references, learned)
        record.provenance = provenance(
            "learn", best, learned.trials,
            {n: self.value(n) for n in PARAMS}, sim=sim,
            initial_policy=result.initial_policy, max_trials=int(goal.max_trials),
            noise_rms={AXES[d]: float(v) for d, v in noise.items()})
        try:
            writer = self.writer(goal.dataset)
            writer.append(record)
        except (ValueError, OSError) as exc:
            result.message += f"; not appended: {exc}"
            self.get_logger().warning(f"goal {record.id}: not appended to {goal.dataset}: {exc}")
            return
        result.appended, result.dataset_path = True, str(writer.root)
        result.message += f"; appended to {writer.root}"


def main(args=None) -> int:
    return run_node("ilc_expert", ExpertNode,
                    executor=lambda _node: MultiThreadedExecutor(num_threads=EXECUTOR_THREADS),
                    args=args)


if __name__ == "__main__":
    raise SystemExit(main())
