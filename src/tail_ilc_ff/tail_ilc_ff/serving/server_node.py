"""``ros2 run tail_ilc_ff server --ros-args -p model:=models/NAME``: learned feedforward
for a new task over ``~/get_feedforward`` (GetFeedforward: every axis of the trial at
once, or one reference with the other planar axes at rest at 0), every served signal on
``~/feedforward``, what was asked and answered on ``~/served`` (FeedforwardServed) and
into the server's bag (parameter ``record``). Each axis is served by its model, from the
references of every planar axis; with no policy named, by the whole feedforward training
measured best (``default_policy`` ''), and ``feedforward.policy`` says what the signal
is. Setting the ``model`` parameter reloads; a model that fails to load is refused and
the old one kept.

Learning in service: with ``dataset`` set, the closed-form students refit in the
background as the dataset grows (model_keeper.py, refit.py; setting ``adapt_since``
refits at once with the older tasks down-weighted), and every answer says which model
version gave it. The sims' ``trial_metrics`` of trials run with a served answer are
compared with what the model expects (drift.py): ``plant_warning`` in the answers and a
WARN on /diagnostics when they track worse by ``drift_factor``."""
from __future__ import annotations

import sys
import threading
import time
import uuid
from pathlib import Path

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy

from mmpa_model.parameters import load_parameters
from tail_ilc_bags.run_bag import RunBag, default_bag_dir
from tail_ilc_common.conversions import from_float64_field, to_float64_array
from tail_ilc_common.diagnostics import OK, WARN, Health, NodeDiagnostics
from tail_ilc_common.guards import guarded_service
from tail_ilc_common.node_main import run_node
from tail_ilc_common.params import declare_parameters, specs_from
from tail_ilc_common.publisher_trust import PublisherTrust
from tail_ilc_common.threads import limit_compute_threads
from tail_ilc_core.trajectory import DERIVATIVES, sample_count_problem
from tail_ilc_ff.errors import Busy, ModelError
from tail_ilc_ff.models.model import rest_refs
from tail_ilc_ff.models.model_set import ModelSet, load_models
from tail_ilc_ff.serving.drift import DriftMonitor, watched_expectation
from tail_ilc_ff.serving.model_keeper import ModelKeeper, Served
from tail_ilc_ff.serving.refit import RefitSettings
from tail_ilc_ff.serving.request_gate import RequestGate
from tail_ilc_ff.serving.server_settings import ServerSettings
from tail_ilc_msgs.msg import FeedforwardServed, FeedforwardSignal, TrialMetrics
from tail_ilc_msgs.srv import GetFeedforward

PARAMS = specs_from(ServerSettings)  # config/server.yaml: generated from them


BURST = 100  # requests that may arrive at once, kept until the executor takes them


def task_references(request) -> list:
    """The request's references: ``references``, or ``reference`` alone."""
    return list(request.references) or [request.reference]


def field_names(request) -> list[str]:
    """How the messages name the request's references: references[i], or reference."""
    return [f"references[{i}]" for i in range(len(request.references))] or ["reference"]


def task_signals(references: list, models: ModelSet, names: list[str], max_samples: int
                 ) -> dict[str, dict[str, np.ndarray]]:
    """{axis: {signal: (1, n)}} of every planar axis (those not referenced at rest at 0);
    ValueError naming the field and the limit."""
    any_model = next(iter(models.models.values()))
    ts = any_model.config.sample_time
    n = len(references[0].position)
    if problem := sample_count_problem(f"{names[0]}.position", n, max_samples,
                                       "the longest trial of the plant"):
        raise ValueError(problem)
    out = rest_refs(n)
    seen: set[str] = set()
    for name, ref in zip(names, references, strict=True):
        if ref.axis not in models.models:
            raise ModelError(f"{name}.axis: {ref.axis!r} has no model; this model serves "
                             f"axis {', '.join(models.axes)}")
        if ref.axis in seen:
            raise ValueError(f"{name}.axis: {ref.axis} appears twice")
        seen.add(ref.axis)
        if not abs(ref.sample_time - ts) <= 1e-9 * ts:
            raise ValueError(f"{name}.sample_time: {ref.sample_time!r} s, the model is "
                             f"trained at {ts} s")
        signals = {}
        for signal in DERIVATIVES:
            values = from_float64_field(getattr(ref, signal))
            if len(values) != n:
                raise ValueError(f"{name}.{signal}: {len(values)} samples, "
                                 f"{names[0]}.position has {n}")
            if not np.all(np.isfinite(values)):
                raise ValueError(f"{name}.{signal}: non-finite value at sample "
                                 f"{int(np.argmax(~np.isfinite(values)))}")
            signals[signal] = values[None]
        out[ref.axis] = signals
    return out


class FeedforwardServer(Node):
    def __init__(self) -> None:
        super().__init__("tail_ilc_ff")
        values = declare_parameters(self, "tail_ilc_ff", "server.yaml", PARAMS)
        limit_compute_threads(int(values["compute_threads"]))
        # The executor's dispatch, the waiting requests' turns and the answers all need
        # the interpreter a computing request holds; a thread that wants it waits up to
        # the switch interval (Python's default 5 ms) for each handover. Under load
        # (bench/load.py) that wait is most of an answer's tail.
        sys.setswitchinterval(float(values["switch_interval"]))
        self.max_samples = int(values["max_samples"]) or load_parameters().max_samples
        self.gate = RequestGate(int(values["compute_workers"]),
                                int(values["max_pending_requests"]))
        self.executor_threads = self.gate.max_pending + 2  # see request_gate.py
        self.lock = threading.Lock()  # the drift monitor, the recent requests, the bag
        models = self.load(values["model"]) if values["model"] else None
        root = values["models_root"] or (values["model"] and Path(values["model"]).parent)
        self.models_root = Path(root).resolve() if root else None  # None: the first model's
        self.keeper = ModelKeeper(models, values["model"], self.get_logger().info)
        self.monitor = DriftMonitor.from_params(values)
        self.add_on_set_parameters_callback(self.on_parameters)
        self.add_post_set_parameters_callback(self.after_parameters)
        qos = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
        self.signals = self.create_publisher(FeedforwardSignal, "~/feedforward", qos)
        self.served = self.create_publisher(FeedforwardServed, "~/served", qos)
        self.bag: RunBag | None = None
        if values["record"]:
            self.bag = RunBag(values["record_dir"] or default_bag_dir("tail_ilc_ff"))
            self.create_timer(1.0, self.flush_bag)  # a killed server loses at most 1 s
            self.get_logger().info(f"recording into {self.bag.directory}")
        self.record_signals = bool(values["record_signals"])
        self.recent: list[tuple[bool, float, float]] = []  # (success, compute s, novelty)
        self.answered = 0  # requests answered since start
        self.warned = False
        self.trust: dict[str, PublisherTrust] = {}   # metrics topic -> whose messages count
        self.matched: dict[str, int] = {}
        self.metrics_ignored = 0
        for topic in filter(None, (t.strip() for t in values["trial_metrics_topics"].split(","))):
            topic = self.resolve_topic_name(topic)   # /<ns>/<sim>/trial_metrics: the sim's
            self.trust[topic] = PublisherTrust(frozenset({topic.rsplit("/", 1)[0] or "/"}))
            self.create_subscription(
                TrialMetrics, topic, lambda msg, t=topic: self.on_trial(msg, t),
                QoSProfile(depth=100, reliability=QoSReliabilityPolicy.RELIABLE),
                event_callbacks=SubscriptionEventCallbacks(
                    matched=lambda info, t=topic: self.on_matched(info, t)))
        if values["dataset"]:
            self.keeper.start(values["dataset"], self.refit_settings, values["refit_period"],
                              values["refit_dir"], on_swap=self.on_swap)
            self.get_logger().info(f"refitting from {values['dataset']} as it grows")
        NodeDiagnostics(self, self.health)
        # Requests kept until taken: with rclpy's depth of 10, a burst of more clients than
        # that loses the oldest before the executor takes them, unanswered (those beyond
        # max_pending_requests are taken and answered busy). A request leaves the history
        # when taken, an answer once acknowledged: no memory is kept for them.
        self.create_service(GetFeedforward, "~/get_feedforward", self.on_request,
                            qos_profile=QoSProfile(depth=max(BURST, self.gate.max_pending + 2),
                                                   reliability=QoSReliabilityPolicy.RELIABLE),
                            callback_group=ReentrantCallbackGroup())
        self.get_logger().info(f"serving {self.get_fully_qualified_name()}/get_feedforward")

    def load(self, path: str) -> ModelSet:
        """Load and warm up a model directory; ModelError for anything wrong with it."""
        models = load_models(path)
        for model in models.models.values():
            model.warm_up()
        for axis, model in models.models.items():
            self.get_logger().info(f"model {path}, axis {axis}: default {model.default_policy}"
                                   f"; policies {', '.join(model.policies)}")
        return models

    def on_parameters(self, parameters) -> SetParametersResult:
        """``model``: another model directory under ``models_root`` is loaded (a bad one
        is refused, the old kept); '' is refused. ``adapt_since``: checked. The refit and
        drift settings are read-only: nobody on the domain can loosen them."""
        for p in parameters:
            if p.name == "model":
                if problem := self.model_problem(p.value):
                    self.get_logger().warning(f"model not reloaded: {problem}")
                    return SetParametersResult(successful=False, reason=problem)
                try:
                    models = self.load(p.value)
                except Exception as exc:  # noqa: BLE001 - any bad model is refused, kept old
                    self.get_logger().error(f"model not reloaded, keeping the old one: {exc}")
                    return SetParametersResult(successful=False, reason=str(exc))
                self.models_root = self.models_root or Path(p.value).resolve().parent
                self.keeper.replace(models, p.value)
                with self.lock:
                    self.monitor.reset()
                self.get_logger().info(f"model reloaded from {p.value!r}")
            elif p.name == "adapt_since":
                try:
                    self.refit_settings({p.name: p.value})
                except (ValueError, TypeError) as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def model_problem(self, path: str) -> str | None:
        """Why ``model`` may not be set to ``path`` at run time, or None."""
        if not path:
            return ("model: '' would unload the served model; name another model "
                    "directory")
        if self.models_root is not None and not Path(path).resolve().is_relative_to(
                self.models_root):
            return (f"model: {path} is outside models_root {self.models_root} (read-only, "
                    "set when the server starts)")
        return None

    def after_parameters(self, parameters) -> None:
        """A new ``adapt_since`` (now set): refit at once."""
        if any(p.name == "adapt_since" for p in parameters):
            self.keeper.trigger()

    def refit_settings(self, changes: dict | None = None) -> RefitSettings:
        """The refit's settings from the parameters (``changes`` not yet set)."""
        names = ("adapt_since", "stale_weights", "prior_tasks", "min_new_tasks",
                 "refit_tolerance", "refit_old_tolerance", "disagreement_factor")
        return RefitSettings.from_params({**{n: self.get_parameter(n).value for n in names},
                                          **(changes or {})})

    def on_swap(self, served: Served, settings: RefitSettings) -> None:
        """A kept refit: after an adaptation, the drift is measured afresh."""
        if settings.since > 0:
            with self.lock:
                self.monitor.reset()
        self.get_logger().info(f"serving {served.version}")

    def on_matched(self, info, topic: str) -> None:
        """A publisher matched or left a metrics topic: who is there now."""
        self.matched[topic] = int(info.total_count)
        self.trusted_source(topic)

    def trusted_source(self, topic: str) -> bool:
        """Whether the metrics on ``topic`` count now (publisher_trust.py); a new problem
        is logged by name."""
        publishers = [(f"{i.node_namespace.rstrip('/')}/{i.node_name}", bytes(i.endpoint_gid))
                      for i in self.get_publishers_info_by_topic(topic)]
        trust = self.trust[topic]
        for problem in trust.observe(publishers, self.matched.get(topic)):
            self.get_logger().warning(f"trial metrics on {topic} do not count for "
                                      f"{trust.hold_s:g} s: {problem}")
        return trust.trusted_now()

    def on_trial(self, msg: TrialMetrics, topic: str) -> None:
        """A sim's trial: compared with what was expected when it ran a served answer
        (only from the sim the topic belongs to, once per answer)."""
        if not self.trusted_source(topic):
            self.metrics_ignored += 1
            return
        peaks = [p for p in msg.peak_error_constant_velocity if np.isfinite(p)]
        if not peaks or not msg.served_id:
            return
        with self.lock:
            ratio = self.monitor.observe(msg.served_id, msg.policy, max(peaks))
        if ratio is not None and self.monitor.warning != self.warned:
            self.warned = self.monitor.warning
            if self.warned:
                self.get_logger().warning(
                    f"plant changed? trials with served feedforward track "
                    f"{self.monitor.median_ratio:.3g}x worse than the model expects (median "
                    f"of {self.monitor.trials}); relearn: ros2 run tail_ilc_ff adapt")

    @guarded_service
    def on_request(self, request, response):
        """Computed in its turn (request_gate.py): "busy" at once when the server holds
        max_pending_requests already."""
        policy = request.policy or self.get_parameter("default_policy").value
        served = self.keeper.current
        try:
            with self.gate.turn():
                started = time.perf_counter()
                response = self.answer(request, response, policy, served.models)
                response.compute_time = time.perf_counter() - started
        except Busy as exc:
            response.success, response.message = False, str(exc)
        response.model_version, response.plant_warning = served.version, self.monitor.warning
        with self.lock:
            self.recent = [*self.recent[-99:], (response.success, response.compute_time,
                                                response.novelty)]
            self.answered += 1
        self.log_served(request, response, response.feedforward.policy or policy)
        return response

    def health(self) -> Health:
        """The model, and latency and novelty of the last 100 requests."""
        current = self.keeper.current
        if current.models is None:
            return Health(WARN, "no model loaded: set model:=<model directory>")
        served = [r for r in self.recent if r[0]]
        values = {"model": self.keeper.path, "model_version": current.version,
                  "axes": ",".join(current.models.axes),
                  **{f"default_{a}": m.default_policy for a, m in current.models.models.items()},
                  "requests_answered": self.answered, "answered_busy": self.gate.refused,
                  "requests_last_100": len(self.recent),
                  "refused_last_100": len(self.recent) - len(served),
                  "refits_kept": self.keeper.refits, "dataset_tasks": self.keeper.known_tasks,
                  "plant_warning": self.monitor.warning,
                  "drift_trials_seen": len(self.monitor.ratios),
                  **{f"last_refit_{k}": f"{v:.3f}" if k in ("time", "since") else v
                     for k, v in self.keeper.last.items()
                     if k in ("accepted", "message", "stale_weight", "time", "since",
                              "version")}}
        if self.monitor.median_ratio is not None:
            values["drift_median_ratio"] = self.monitor.median_ratio
        if served:
            times = np.array([r[1] for r in served]) * 1e3
            novelty = np.array([r[2] for r in served])
            values.update(compute_ms_median=float(np.median(times)),
                          compute_ms_max=float(times.max()),
                          novelty_max=float(novelty.max()),
                          out_of_distribution=int(np.sum(novelty > 1.0)))
        if self.monitor.warning:
            return Health(WARN, f"plant changed? served feedforward tracks "
                          f"{self.monitor.median_ratio:.3g}x worse than expected: relearn "
                          "(ros2 run tail_ilc_ff adapt)", values)
        values["trial_metrics_ignored"] = self.metrics_ignored
        untrusted = [t for t, trust in self.trust.items() if not trust.trusted_now()]
        if untrusted:
            return Health(WARN, f"trial metrics on {', '.join(untrusted)} do not count: a "
                          "publisher there is not the sim's (see the log)", values)
        quarantined = self.keeper.last.get("quarantined") or []
        values["quarantined_tasks"] = len(quarantined)
        if quarantined:
            return Health(WARN, f"{len(quarantined)} dataset task(s) quarantined, not trained "
                          f"on (they disagree with the model and with each other): "
                          f"{', '.join(quarantined[:10])}", values)
        if current.models.quality_warning:
            return Health(WARN, current.models.quality_warning, values)
        level = WARN if served and values["out_of_distribution"] else OK
        return Health(level, f"serving {current.version}: {len(served)} of the last "
                      f"{len(self.recent)} requests answered", values)

    def log_served(self, request, response, policy: str) -> None:
        """What was asked and answered, on ~/served and into the bag."""
        references = task_references(request)
        ref = references[0]
        served = FeedforwardServed(
            trajectory_id=ref.id, axis=",".join(r.axis for r in references), profile=ref.profile,
            n_samples=len(ref.position), policy=policy, success=response.success,
            message=response.message, compute_time=response.compute_time,
            novelty=response.novelty, in_distribution=response.in_distribution,
            model_version=response.model_version, plant_warning=response.plant_warning)
        served.header.stamp = self.get_clock().now().to_msg()
        self.served.publish(served)
        with self.lock:
            if self.bag is None:
                return
            try:  # under the names the topics resolve to (namespace, remaps)
                self.bag.write(self.served.topic_name, served)
                if self.record_signals and response.success:
                    for ff in response.feedforwards:
                        self.bag.write(self.signals.topic_name, ff)
            except OSError as exc:  # disk full, device gone: keep serving, stop recording
                self.stop_recording(exc)

    def flush_bag(self) -> None:
        with self.lock:
            try:
                if self.bag is not None:
                    self.bag.flush()
            except OSError as exc:
                self.stop_recording(exc)

    def stop_recording(self, exc: OSError) -> None:
        self.get_logger().error(f"recording stopped, {self.bag.directory}: {exc}")
        self.bag = None

    def answer(self, request, response, policy: str, models: ModelSet | None):
        references = task_references(request)
        try:
            if models is None:
                raise ValueError("no model loaded: set the parameter model:=<model directory>")
            refs = task_signals(references, models, field_names(request), self.max_samples)
            first = models.for_axis(references[0].axis)
            policy = first.resolve(policy)
            views = first.novelty.views(refs)  # once: both scores are of these views
            novelty = float(first.novelty.largest(views)[0])
            size = float(views["range"][0])
            limit = self.get_parameter("max_novelty").value
            if not size <= limit:
                raise ValueError(f"references: {size:.3g} times larger than anything trained "
                                 f"(> max_novelty {limit:g}): a bound or a signal is absurd; "
                                 "refused")
            forces = [models.for_axis(r.axis).predict(policy, refs)[0] for r in references]
        except (ValueError, ModelError) as exc:
            response.success, response.message = False, str(exc)
            return response
        bad = [r.axis for r, f in zip(references, forces, strict=True)
               if not np.all(np.isfinite(f))]
        if bad:
            response.success, response.message = False, f"prediction of {bad} is not finite"
            return response
        stamp = self.get_clock().now().to_msg()
        served_id = uuid.uuid4().hex[:16]   # what a sim reports back with the trial it ran
        signals = []
        for ref, force in zip(references, forces, strict=True):
            ff = FeedforwardSignal(trajectory_id=ref.id, axis=ref.axis,
                                   sample_time=ref.sample_time, force=to_float64_array(force),
                                   policy=policy, served_id=served_id)
            ff.header.stamp = stamp
            signals.append(ff)
        response.feedforward, response.feedforwards = signals[0], signals
        response.novelty, response.in_distribution = novelty, novelty <= 1.0
        response.success = True
        with self.lock:
            self.monitor.answered(served_id, policy,
                                  watched_expectation(first, policy, novelty))
        response.message = "ok" if novelty <= 1.0 else (
            f"served, but the task is unlike the training class (novelty {novelty:.3g} > 1)")
        if models.quality_warning:
            response.message += f"; {models.quality_warning}"
        if self.get_parameter("publish_feedforward").value:
            for ff in signals:
                self.signals.publish(ff)
        return response

    def stopping(self) -> None:
        """SIGINT/SIGTERM: requests waiting their turn are answered busy at once; those
        computing finish while run_node waits for the callbacks in flight, before the
        node is destroyed (request_gate.py)."""
        self.gate.close(timeout=0.0)

    def destroy_node(self) -> None:
        self.get_logger().info(f"answered {self.answered} requests, {self.gate.refused} of "
                               "them busy")
        self.keeper.stop()
        with self.lock:
            bag, self.bag = self.bag, None   # an answer still on its way records nothing
        if bag is not None:
            path = bag.close()
            self.get_logger().info(f"closed {path}: {bag.message_count()} messages")
        super().destroy_node()


def main(args=None) -> int:
    return run_node("tail_ilc_ff", FeedforwardServer,
                    startup_errors=(ModelError, RuntimeError), args=args,
                    reuse_heap_pages=True,  # many answers a second: heap.py
                    executor=lambda node: MultiThreadedExecutor(
                        num_threads=node.executor_threads))


if __name__ == "__main__":
    raise SystemExit(main())
