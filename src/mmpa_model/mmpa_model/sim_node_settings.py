"""The sim node's own settings (``ros2 run mmpa_sim sim``), declared once: its
publishing, queueing and thread options, which are no part of the plant. They live here,
below the node and below every reader of a plant file, because a sim's params file
carries them beside the plant's parameters and ``load_parameters`` must tell the two
apart; mmpa_sim's config/sim.yaml is generated from them (``make config``) and the node
declares its ROS parameters from them (``tail_ilc_common.params.specs_from``)."""
from __future__ import annotations

from dataclasses import dataclass

from tail_ilc_core.declared import declare

HEADER = """\
The sim node's own options (`ros2 run mmpa_sim sim`); the plant, the controller and the
trial limits it simulates are mmpa_model's config/mmpa.yaml, declared on the node too.
Generated from the declarations in mmpa_model/sim_node_settings.py by `make config`:
edit them there, not this file. "/**": every node name, so a renamed node
(__node:=...) reads this file too."""


def _text(v, p) -> bool:
    return isinstance(v, str)


@dataclass(frozen=True)
class SimNodeSettings:
    publish_pose_wrench: bool = declare(
        False, "publish every trial's pose and wrench on ~/pose, ~/wrench (standard "
        "geometry_msgs PoseStamped, WrenchStamped)", "", "true or false",
        lambda v, p: isinstance(v, bool))
    pose_wrench_rate: float = declare(1000.0, "their rate within a trial (decimated from "
                                      "the sample rate)", "Hz", ros_range=(1.0, 1e5))
    exposure_slit: float = declare(
        0.008, "width of the exposure slit in the scan direction: the moving average and "
        "moving standard deviation of the true error are over slit / scan speed in each "
        "scanning window", "m", ros_range=(1e-5, 1.0))
    cpu_nice: int = declare(
        0, "nice value of the node's threads; 10 beside a serving feedforward server: "
        "trials yield the cores to its answers", "", ros_range=(0, 19), read_only=True)
    compute_threads: int = declare(
        1, "threads of the trial kernel (numba) and BLAS in the node; 1 leaves the other "
        "cores to the graph (0 = library default)", "", ros_range=(0, 64), read_only=True)
    max_waiting_trials: int = declare(
        4, "requests of ~/run_trial waiting for the simulator at most; one more is "
        "answered busy (trial_queue.py)", "", ros_range=(0, 1000), read_only=True)
    priority_clients: str = declare(
        "ilc_expert,ilc_expert_dataset,tail_ilc_demo*", "comma-separated node names "
        "(patterns: *) whose ~/run_trial_priority requests go first; while another node "
        "holds a client of it, that service has no priority (WARN)", "", "a string",
        _text, read_only=True)
