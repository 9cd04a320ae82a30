"""Every policy on a set of tasks, through the ROS graph: the feedforward of every axis
of a task in one request to ``/tail_ilc_ff/get_feedforward`` (or the expert's own from
its dataset), a trial on ``/mmpa_sim/run_trial``, the errors in the task's scanning
windows. With more than one sim, the tasks run side by side, one at a time on each sim
(each sim with a node and clients of its own); the results are those of one sim, task
after task (every sim has the plant, the seed is the task's), in the order of the ids.

Every policy on a task sees the same sensor noise (seeded by ``noise_seed`` and the
task id: common random numbers), so the policies' errors differ by what the policies
do, not by the draw of the noise, and a rerun reproduces them. The request that names
no policy is made too: what the server answers to it is the default, recorded under the
name it answers with (``Evaluation.default``)."""
from __future__ import annotations

import queue
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, fields

import numpy as np
from rclpy.node import Node

from expert_dataset.dataset import ExpertDataset
from tail_ilc_common.conversions import from_float64_field, to_float64_array, trajectory_from_msg
from tail_ilc_common.service_call import call_service, shared_service_qos
from tail_ilc_core.seeds import trial_noise_seed
from tail_ilc_core.trajectory import task_windows
from tail_ilc_msgs.msg import FeedforwardSignal
from tail_ilc_msgs.srv import GetFeedforward, GetTrajectorySet, RunTrial

FOCUS = {"z": ("z",), "rxy": ("rx", "ry"), "rz": ("rz",)}
"""The DOFs beside x and y a lithographer reads: focus (z and the tilts rx, ry) and the
overlay's rotation rz; their MA and MSD are measured as those of x and y (m | rad)."""


@dataclass
class Evaluation:
    """The results of one set of tasks."""

    peaks: dict[str, dict[str, float]] = field(default_factory=dict)   # policy -> id -> m
    true: dict[str, dict[str, float]] = field(default_factory=dict)    # true position error
    ma: dict[str, dict[str, float]] = field(default_factory=dict)      # moving average
    msd: dict[str, dict[str, float]] = field(default_factory=dict)     # moving std
    errors: dict[str, dict[str, dict]] = field(default_factory=dict)   # kept ids: axis -> e
    other: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    #   "ma_z", "msd_rxy", ...: measure -> policy -> id -> the peak over those DOFs
    novelty: dict[str, float] = field(default_factory=dict)             # id -> novelty
    windows: dict[str, np.ndarray] = field(default_factory=dict)       # id -> (k, 2) [s]
    lengths: dict[str, int] = field(default_factory=dict)                # id -> samples
    refused: dict[str, dict[str, str]] = field(default_factory=dict)   # policy -> id -> why
    default: str = ""            # what the server served when no policy was named

    @property
    def ids(self) -> list[str]:
        return list(self.windows)

    def measure(self, name: str) -> dict[str, dict[str, float]]:
        table = {"peak": self.peaks, "true": self.true, "ma": self.ma, "msd": self.msd}
        return table[name] if name in table else self.other.setdefault(name, {})

    def add(self, part: Evaluation) -> None:
        """The results of ``part`` (other tasks) added to these."""
        for f in fields(self):
            mine, theirs = getattr(self, f.name), getattr(part, f.name)
            if f.name == "default":
                self.default = theirs or mine
            elif f.name in ("novelty", "windows", "lengths"):
                mine.update(theirs)
            elif f.name == "other":
                for measure, by_policy in theirs.items():
                    for policy, values in by_policy.items():
                        mine.setdefault(measure, {}).setdefault(policy, {}).update(values)
            else:
                for key, values in theirs.items():
                    mine.setdefault(key, {}).update(values)


class GraphEvaluator:
    """Trials through the graph; ``sims``: the sim nodes to run them on (each one after
    the first gets a node of its own in ``node``'s context, ``close`` destroys them)."""

    def __init__(self, node, timeout: float = 30.0, noise_seed: int = 0,
                 sims: tuple[str, ...] = ("mmpa_sim",)):
        self.node, self.timeout = node, timeout
        self.noise_seed = noise_seed  # -1: the sim's own noise sequence
        self.sets = node.create_client(GetTrajectorySet, "trajectory_server/get_set")
        self.ff = node.create_client(GetFeedforward, "tail_ilc_ff/get_feedforward",
                                     qos_profile=shared_service_qos())
        self.sim = node.create_client(RunTrial, f"{sims[0]}/run_trial_priority")  # first in line
        self.others = [GraphEvaluator(_helper_node(node, i), timeout, noise_seed, (sim,))
                       for i, sim in enumerate(sims[1:], 1)]

    def close(self) -> None:
        for other in self.others:
            other.node.destroy_node()
        self.others = []

    def task(self, set_name: str, index: int, axis: str = "") -> list:
        """Every axis' Trajectory message of member ``index`` of a set."""
        res = call_service(self.node, self.sets, GetTrajectorySet.Request(
            name=set_name, offset=index, count=1, with_signals=True, axis=axis), self.timeout)
        if not res.success:
            raise RuntimeError(res.message)
        return list(res.trajectories)

    def set_ids(self, set_name: str) -> list[str]:
        res = call_service(self.node, self.sets, GetTrajectorySet.Request(name=set_name),
                           self.timeout)
        if not res.success:
            raise RuntimeError(res.message)
        return list(res.ids)

    def seed(self, *parts: int | str) -> int:
        """The noise seed of a trial named by ``parts`` (-1 if noise_seed is -1)."""
        return trial_noise_seed(self.noise_seed, *parts)

    def trial(self, refs: list, forces: dict[str, np.ndarray], policy: str, seed: int = -1):
        """One trial of the task with ``forces`` per axis, every DOF measured; (measures:
        the peaks over the task's axes and, for FOCUS, over those DOFs; errors of the
        task's axes)."""
        req = RunTrial.Request(references=refs, policy=policy, noise_seed=seed, all_axes=True,
                               held_metrics_only=True, feedforward=[
            FeedforwardSignal(axis=r.axis, sample_time=r.sample_time, policy=policy,
                              force=to_float64_array(forces[r.axis])) for r in refs])
        res = call_service(self.node, self.sim, req, self.timeout)
        if not res.success:
            raise RuntimeError(f"{policy} on {refs[0].id}: {res.message}")
        names = {r.axis for r in refs}
        axes = [a for a in res.result.axes if a.axis in names]
        measures = {"peak": max(a.peak_error_constant_velocity for a in axes),
                    "true": max(a.peak_true_error_constant_velocity for a in axes),
                    "ma": max(a.moving_average_peak for a in axes),
                    "msd": max(a.moving_std_peak for a in axes)}
        for group, dofs in FOCUS.items():
            inside = [a for a in res.result.axes if a.axis in dofs]
            if inside:
                measures[f"ma_{group}"] = max(a.moving_average_peak for a in inside)
                measures[f"msd_{group}"] = max(a.moving_std_peak for a in inside)
        return measures, {a.axis: from_float64_field(a.error) for a in axes}

    def feedforward(self, refs: list, policy: str, may_refuse: bool = False):
        """The server's answer; a refusal is an error, unless ``may_refuse`` (a policy
        that does not serve this length): then None."""
        res = call_service(self.node, self.ff, GetFeedforward.Request(references=refs,
                                                                      policy=policy),
                           self.timeout)
        if not res.success:
            if may_refuse and "trained length" in res.message:
                return None
            raise RuntimeError(f"{policy or 'the default policy'} on {refs[0].id}: "
                               f"{res.message}")
        return res

    def run(self, set_name: str, ids: list[str], policies: list[str],
            expert: ExpertDataset | None, keep: set[str], out: Evaluation, axis: str = "",
            progress=None) -> Evaluation:
        """Trials of every policy (and the default, and the expert's own signal where the
        dataset has it) on the members ``ids`` of a set (``axis``: a one-axis class's),
        on every sim at once."""
        by_id = {r.id: r for r in expert.records} if expert is not None else {}
        index = {tid: i for i, tid in enumerate(self.set_ids(set_name))}
        free: queue.Queue[GraphEvaluator] = queue.Queue()
        for evaluator in (self, *self.others):
            free.put(evaluator)

        def one(task_id: str) -> Evaluation:
            evaluator = free.get()
            try:
                return evaluator.task_trials(set_name, index[task_id], task_id, axis,
                                             policies, by_id.get(task_id), task_id in keep)
            finally:
                free.put(evaluator)

        with ThreadPoolExecutor(1 + len(self.others)) as pool:
            for part in pool.map(one, ids):  # a failed task cancels those not started
                out.add(part)
                if progress is not None:
                    progress(next(iter(part.windows)))
        return out

    def task_trials(self, set_name: str, index: int, task_id: str, axis: str,
                    policies: list[str], record, keep: bool) -> Evaluation:
        """Every policy on member ``index`` of a set: the default (the request naming
        none), the others, and the expert's own signal of ``record`` (if not None)."""
        out = Evaluation()
        refs = self.task(set_name, index, axis)
        out.windows[task_id] = task_windows([trajectory_from_msg(r) for r in refs])
        out.lengths[task_id] = len(refs[0].position)
        seed = self.seed(*(r.axis for r in refs), task_id)
        answer = self.feedforward(refs, "")
        out.default = answer.feedforward.policy
        out.novelty[task_id] = answer.novelty
        plan = [(out.default, signals_of(answer))]
        plan += [(p, None) for p in policies if p != out.default]
        if record is not None:
            plan.append(("ilc", record.applied))
        for policy, forces in plan:
            if forces is None:
                answer = self.feedforward(refs, policy, may_refuse=True)
                if answer is None:  # a whole-signal student, longer than it was trained
                    out.refused.setdefault(policy, {})[task_id] = "length"
                    continue
                forces = signals_of(answer)
            measures, errors = self.trial(refs, forces, policy, seed)
            for name, value in measures.items():
                out.measure(name).setdefault(policy, {})[task_id] = value
            if keep:
                out.errors.setdefault(policy, {})[task_id] = errors
        return out


def _helper_node(node, i: int):
    """A node of its own for the evaluator of the i-th extra sim (call_service spins the
    node it is given: one node per thread)."""
    return Node(f"{node.get_name()}_evaluator_{i}", context=node.context)


def signals_of(answer) -> dict[str, np.ndarray]:
    """The feedforward per axis of a GetFeedforward answer."""
    return {s.axis: from_float64_field(s.force) for s in answer.feedforwards}
