"""The ILC's side of the sim: trials as RunTrial service calls, and a pool of sims.

This is how the expert would talk to a real stage: it never calls the plant code.
"""
from __future__ import annotations

import threading
import time

import numpy as np

from ilc_expert.learning import TrialFailed, TrialOutcome
from tail_ilc_common.conversions import from_float64_field, to_float64_array
from tail_ilc_common.service_call import ServiceTimeout, call_from_thread
from tail_ilc_core.seeds import trial_noise_seed
from tail_ilc_core.trajectory import AXES
from tail_ilc_msgs.msg import FeedforwardSignal
from tail_ilc_msgs.srv import RunTrial

RUN_TRIAL_TYPE = "tail_ilc_msgs/srv/RunTrial"


class SimUnavailable(TrialFailed):
    """The sim did not answer (gone, restarting, overloaded)."""


def priority_service(name: str) -> str:
    """The sim's service for its configured learners: '/mmpa_sim/run_trial' ->
    '/mmpa_sim/run_trial_priority' (mmpa_sim trial_queue.py: first in line)."""
    return name + "_priority"


def discover_sims(node) -> list[str]:
    """Every RunTrial service in the node's own namespace (e.g. /mmpa_sim/run_trial, or
    /stage1/mmpa_sim/run_trial for a node in /stage1): not a sim of another graph that
    shares the domain."""
    ns = node.get_namespace().rstrip("/") + "/"
    return sorted(name for name, types in node.get_service_names_and_types()
                  if RUN_TRIAL_TYPE in types and name.startswith(ns)
                  and name[len(ns):].count("/") == 1 and name.endswith("/run_trial"))


def service_name(node, sim: str) -> str:
    """The resolved RunTrial service of a sim: 'mmpa_sim' -> '<namespace>/mmpa_sim/run_trial'
    (relative names in the node's namespace); '/other/sim' and full names are kept."""
    sim = sim.rstrip("/")
    return node.resolve_service_name(sim if sim.endswith("/run_trial") else sim + "/run_trial")


class SimTrialRunner:
    """Runs the trials of one motion task on one sim; keeps every TrialResult."""

    def __init__(self, client, references, policy: str, timeout: float, on_result=None,
                 cancel: threading.Event | None = None, noise_seed: int = -1,
                 initial_policy: str = ""):
        self.client, self.references = client, references
        self.policy, self.timeout = policy, timeout
        self.initial_policy = initial_policy  # trial 0's label when it applies a served signal
        self.noise_seed = noise_seed  # base of the trials' seeds; -1 = the sim's own sequence
        self.task = "|".join(r.id for r in references)
        self.on_result = on_result  # called with every TrialResult as it comes
        self.cancel = cancel        # set: the process is stopping, give up at once
        self.results = {}

    def trial_seed(self, k: int) -> int:
        """Noise seed of trial k: from (noise_seed, the references' ids, k), so the result
        does not depend on which sim runs the task or when (-1: the sim chooses)."""
        return trial_noise_seed(self.noise_seed, self.task, k)

    def __call__(self, applied: dict[int, np.ndarray], k: int) -> TrialOutcome:
        ts = self.references[0].sample_time
        policy = self.initial_policy if k == 0 and self.initial_policy else self.policy
        request = RunTrial.Request(
            references=self.references, trial=k, policy=policy,
            noise_seed=self.trial_seed(k),
            feedforward=[FeedforwardSignal(axis=AXES[d], sample_time=ts, policy=policy,
                                           force=to_float64_array(f))
                         for d, f in applied.items()])
        try:
            response = call_from_thread(self.client, request, self.timeout, self.cancel)
        except ServiceTimeout as exc:
            raise SimUnavailable(str(exc)) from exc
        if not response.success:
            raise TrialFailed(f"{self.client.srv_name}: {response.message}")
        self.results[k] = response.result
        if self.on_result is not None:
            self.on_result(response.result)
        axes = {a.axis: a for a in response.result.axes}
        dofs = list(applied)
        return TrialOutcome(
            error={d: from_float64_field(axes[AXES[d]].error) for d in dofs},
            peak_error_constant_velocity={d: axes[AXES[d]].peak_error_constant_velocity
                                          for d in dofs})


class SimPool:
    """The sims a node may use, each lent to one task at a time."""

    def __init__(self, node, names: list[str], callback_group=None):
        self.node = node
        self.callback_group = callback_group
        self.fixed = [service_name(node, n) for n in names if n]
        self.clients = {}
        self.busy: set[str] = set()
        self.retired: set[str] = set()
        self.ready: dict[str, bool] = {}  # named sim -> ready when last looked at
        self.suspect: dict[str, str] = {}  # sim -> why it is not used now (its servers)
        self.lock = threading.Lock()
        for name in self.fixed:  # match the named sims now, not when the first task comes
            self.client(name)

    def names(self) -> list[str]:
        return [n for n in self.fixed or discover_sims(self.node)
                if n not in self.retired and n not in self.suspect]

    def check_servers(self, servers: dict[str, list[str]]) -> list[tuple[str, str | None]]:
        """``servers``: service -> the nodes serving it (graph_names.service_servers).
        A sim's service with more than one server, or served by a node not of its name,
        is not used until that ends; the changes, (service, problem or None)."""
        changes = []
        for service, nodes in servers.items():
            expected = service.rsplit("/", 1)[0]        # /ns/mmpa_sim/run_trial -> /ns/mmpa_sim
            problem = None
            if len(nodes) > 1:
                problem = f"{len(nodes)} nodes serve it ({', '.join(sorted(nodes))})"
            elif nodes and nodes[0] != expected:
                problem = f"it is served by node {nodes[0]}, not {expected}"
            if problem != self.suspect.get(service):
                changes.append((service, problem))
                if problem is None:
                    self.suspect.pop(service, None)
                else:
                    self.suspect[service] = problem
        return changes

    def retire(self, name: str) -> None:
        """Use this sim no more (it kept failing)."""
        with self.lock:
            self.retired.add(name)

    def client(self, name: str):
        with self.lock:
            if name not in self.clients:
                self.clients[name] = self.node.create_client(   # the learners' line
                    RunTrial, priority_service(name), callback_group=self.callback_group)
            return self.clients[name]

    def try_acquire(self) -> str | None:
        """A free sim whose service is ready, lent now, or None."""
        for name in self.names():
            client = self.client(name)
            with self.lock:
                if name not in self.busy and client.service_is_ready():
                    self.busy.add(name)
                    return name
        return None

    def usable(self) -> bool:
        """Some sim answers (free or lent)."""
        return any(self.client(name).service_is_ready() for name in self.names())

    def acquire(self, timeout: float) -> str | None:
        """A free sim, waiting up to ``timeout`` [s] (for a caller's own thread, never an
        executor's: the expert's goals wait in a GoalQueue instead)."""
        deadline = time.monotonic() + timeout
        while (name := self.try_acquire()) is None:
            if time.monotonic() > deadline:
                return None
            time.sleep(0.05)
        return name

    def release(self, name: str) -> None:
        with self.lock:
            self.busy.discard(name)

    def readiness_changes(self) -> list[tuple[str, bool]]:
        """The named sims whose service became ready or stopped being ready since the
        last call (a client sees a server some time after the server sees the client)."""
        changes = []
        for name in self.fixed:
            ready = self.client(name).service_is_ready()
            before, self.ready[name] = self.ready.get(name), ready
            if ready != before and (ready or before is not None):  # not "not yet" at start
                changes.append((name, ready))
        return changes
