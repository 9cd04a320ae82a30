"""Every policy on a set of trajectories, through the ROS graph: the feedforward from
``/tail_ilc_ff/get_feedforward`` (or the expert's own from its dataset), a trial on
``/mmpa_sim/run_trial``, the peak error in the constant-velocity window.

Every policy on a trajectory sees the same sensor noise (seeded by ``noise_seed`` and the
trajectory id: common random numbers), so the policies' errors differ by what the
policies do, not by the draw of the noise, and a rerun reproduces them."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tail_ilc_common.conversions import from_float64_field, to_float64_array
from tail_ilc_common.dataset import ExpertDataset
from tail_ilc_common.seeds import trial_noise_seed
from tail_ilc_common.service_call import call_service
from tail_ilc_msgs.msg import FeedforwardSignal
from tail_ilc_msgs.srv import GetFeedforward, GetTrajectorySet, RunTrial


@dataclass
class Evaluation:
    peaks: dict[str, dict[str, float]] = field(default_factory=dict)   # policy -> id -> m
    errors: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)  # kept ids only
    novelty: dict[str, float] = field(default_factory=dict)             # id -> novelty
    windows: dict[str, tuple[float, float]] = field(default_factory=dict)


class GraphEvaluator:
    def __init__(self, node, timeout: float = 30.0, noise_seed: int = 0):
        self.node, self.timeout = node, timeout
        self.noise_seed = noise_seed  # -1: the sim's own noise sequence
        self.sets = node.create_client(GetTrajectorySet, "/trajectory_server/get_set")
        self.ff = node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward")
        self.sim = node.create_client(RunTrial, "/mmpa_sim/run_trial")

    def trajectory(self, set_name: str, index: int):
        res = call_service(self.node, self.sets, GetTrajectorySet.Request(
            name=set_name, offset=index, count=1, with_signals=True), self.timeout)
        if not res.success:
            raise RuntimeError(res.message)
        return res.trajectories[0]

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

    def run(self, set_name: str, indices: list[int], policies: list[str],
            expert: ExpertDataset | None, keep: set[str], out: Evaluation,
            progress=None) -> Evaluation:
        by_id = {r.id: r for r in expert.records} if expert is not None else {}
        for index in indices:
            ref = self.trajectory(set_name, index)
            out.windows[ref.id] = (ref.constant_velocity_start, ref.constant_velocity_end)
            plan = [(p, None) for p in policies]
            if ref.id in by_id:
                plan.append(("ilc", by_id[ref.id].applied))
            for policy, force in plan:
                if force is None:
                    res = call_service(self.node, self.ff, GetFeedforward.Request(
                        reference=ref, policy=policy), self.timeout)
                    if not res.success:
                        raise RuntimeError(f"{policy} on {ref.id}: {res.message}")
                    force = from_float64_field(res.feedforward.force)
                    out.novelty[ref.id] = res.novelty
                peak, error = self.trial(ref, force, policy, self.seed(ref.id))
                out.peaks.setdefault(policy, {})[ref.id] = peak
                if ref.id in keep:
                    out.errors.setdefault(policy, {})[ref.id] = error
            if progress is not None:
                progress(ref.id)
        return out
