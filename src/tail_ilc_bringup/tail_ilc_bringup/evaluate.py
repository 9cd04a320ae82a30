"""Every policy on a set of trajectories, through the ROS graph: the feedforward from
``/tail_ilc_ff/get_feedforward`` (or the expert's own from its dataset), a trial on
``/mmpa_sim/run_trial``, the peak error in the constant-velocity window.

Every policy on a trajectory sees the same sensor noise (seeded by ``noise_seed``, the
axis and the trajectory id: common random numbers), so the policies' errors differ by
what the policies do, not by the draw of the noise, and a rerun reproduces them. The
request that names no policy is made too: what the server answers to it is the default,
recorded under the name it answers with (``Evaluation.default``)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ilc_expert.dataset import ExpertDataset
from tail_ilc_common.conversions import from_float64_field, to_float64_array
from tail_ilc_common.seeds import trial_noise_seed
from tail_ilc_common.service_call import call_service
from tail_ilc_msgs.msg import FeedforwardSignal
from tail_ilc_msgs.srv import GetFeedforward, GetTrajectorySet, RunTrial


@dataclass
class Evaluation:
    """The results of one set on one axis."""

    peaks: dict[str, dict[str, float]] = field(default_factory=dict)   # policy -> id -> m
    errors: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)  # kept ids only
    novelty: dict[str, float] = field(default_factory=dict)             # id -> novelty
    windows: dict[str, tuple[float, float]] = field(default_factory=dict)
    lengths: dict[str, int] = field(default_factory=dict)                # id -> samples
    refused: dict[str, dict[str, str]] = field(default_factory=dict)   # policy -> id -> why
    default: str = ""            # what the server served when no policy was named

    @property
    def ids(self) -> list[str]:
        return list(self.windows)


class GraphEvaluator:
    def __init__(self, node, timeout: float = 30.0, noise_seed: int = 0):
        self.node, self.timeout = node, timeout
        self.noise_seed = noise_seed  # -1: the sim's own noise sequence
        self.sets = node.create_client(GetTrajectorySet, "trajectory_server/get_set")
        self.ff = node.create_client(GetFeedforward, "tail_ilc_ff/get_feedforward")
        self.sim = node.create_client(RunTrial, "mmpa_sim/run_trial")

    def trajectory(self, set_name: str, index: int, axis: str = ""):
        res = call_service(self.node, self.sets, GetTrajectorySet.Request(
            name=set_name, offset=index, count=1, with_signals=True, axis=axis), self.timeout)
        if not res.success:
            raise RuntimeError(res.message)
        return res.trajectories[0]

    def set_ids(self, set_name: str) -> list[str]:
        res = call_service(self.node, self.sets, GetTrajectorySet.Request(name=set_name),
                           self.timeout)
        if not res.success:
            raise RuntimeError(res.message)
        return list(res.ids)

    def seed(self, *parts: int | str) -> int:
        """The noise seed of a trial named by ``parts`` (-1 if noise_seed is -1)."""
        return trial_noise_seed(self.noise_seed, *parts)

    def trial(self, ref, force: np.ndarray, policy: str,
              seed: int = -1) -> tuple[float, np.ndarray]:
        req = RunTrial.Request(references=[ref], policy=policy, noise_seed=seed, feedforward=[
            FeedforwardSignal(axis=ref.axis, sample_time=ref.sample_time, policy=policy,
                              force=to_float64_array(force))])
        res = call_service(self.node, self.sim, req, self.timeout)
        if not res.success:
            raise RuntimeError(f"{policy} on {ref.id}: {res.message}")
        axis = res.result.axes[0]
        return axis.peak_error_constant_velocity, from_float64_field(axis.error)

    def feedforward(self, ref, policy: str, may_refuse: bool = False):
        """The server's answer; a refusal is an error, unless ``may_refuse`` (a policy
        that does not serve this length): then None."""
        res = call_service(self.node, self.ff, GetFeedforward.Request(reference=ref,
                                                                      policy=policy),
                           self.timeout)
        if not res.success:
            if may_refuse and "trained length" in res.message:
                return None
            raise RuntimeError(f"{policy or 'the default policy'} on {ref.id}: {res.message}")
        return res

    def run(self, set_name: str, ids: list[str], policies: list[str],
            expert: ExpertDataset | None, keep: set[str], out: Evaluation, axis: str = "",
            progress=None) -> Evaluation:
        """Trials of every policy (and the default, and the expert's own signal where the
        dataset has it) on the members ``ids`` of a set, on ``axis``."""
        by_id = {r.id: r for r in expert.records} if expert is not None else {}
        index = {tid: i for i, tid in enumerate(self.set_ids(set_name))}
        for traj_id in ids:
            ref = self.trajectory(set_name, index[traj_id], axis)
            out.windows[ref.id] = (ref.constant_velocity_start, ref.constant_velocity_end)
            out.lengths[ref.id] = len(ref.position)
            seed = self.seed(ref.axis, ref.id)
            answer = self.feedforward(ref, "")
            out.default = answer.feedforward.policy
            out.novelty[ref.id] = answer.novelty
            plan = [(out.default, from_float64_field(answer.feedforward.force))]
            plan += [(p, None) for p in policies if p != out.default]
            if ref.id in by_id:
                plan.append(("ilc", by_id[ref.id].applied))
            for policy, force in plan:
                if force is None:
                    answer = self.feedforward(ref, policy, may_refuse=True)
                    if answer is None:  # a whole-signal student, longer than it was trained
                        out.refused.setdefault(policy, {})[ref.id] = "length"
                        continue
                    force = from_float64_field(answer.feedforward.force)
                peak, error = self.trial(ref, force, policy, seed)
                out.peaks.setdefault(policy, {})[ref.id] = peak
                if ref.id in keep:
                    out.errors.setdefault(policy, {})[ref.id] = error
            if progress is not None:
                progress(ref.id)
        return out
