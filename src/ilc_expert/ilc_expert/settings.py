"""The expert's parameters, declared once, and their translation into ILC settings."""
from __future__ import annotations

import time
from dataclasses import dataclass

from ilc_expert.frequency_ilc import ILCSettings
from mmpa_model.parameters import MMPAParameters, load_parameters
from tail_ilc_common.params import specs_from
from tail_ilc_core.declared import declare

HEADER = """\
Defaults of `ros2 run ilc_expert expert` and `ros2 run ilc_expert build_dataset`
(override with --ros-args -p name:=value). Generated from the declarations in
ilc_expert/settings.py by `make config`: edit them there, not this file."""


@dataclass(frozen=True)
class ExpertSettings:
    """The expert's parameters, each declared once (``config/expert.yaml`` is generated
    from these declarations; the nodes declare their ROS parameters from it)."""

    sim_nodes: str = declare("mmpa_sim,mmpa_sim_2,mmpa_sim_3,mmpa_sim_4",
                             "comma-separated names of the sims the expert uses (those of "
                             "them that run; the default: the testbed's standard names); "
                             "'' = every RunTrial service found in the node's namespace, "
                             "whoever serves it", read_only=True)
    mmpa_config: str = declare("", "plant/controller params file the ILC designs from; '' = "
                               "mmpa_model's config/mmpa.yaml", read_only=True)
    mode: str = declare("correction", "correction: learn on top of mass feedforward; total: "
                        "learn the whole feedforward", "", "correction or total",
                        lambda v, p: v in ("correction", "total"), read_only=True)
    q_cutoff_hz: float = declare(300.0, "robustness filter Q cutoff (below the first "
                                 "|1 - J L| = 1 crossing)", "Hz", ros_range=(1.0, 4000.0),
                                 read_only=True)
    q_order: int = declare(4, "Butterworth order of Q (zero phase: effective order 2N)",
                           ros_range=(1, 12), read_only=True)
    learning_gain: float = declare(1.0, "alpha in f_{k+1} = Q (f_k + alpha L e_k)",
                                   ros_range=(0.01, 1.99), read_only=True)
    pad_samples: int = declare(4096, "edge padding of the FFT filtering", "samples",
                               ros_range=(64, 10**6), read_only=True)
    edge_taper_samples: int = declare(128, "L e tapered to zero over this at both ends (no "
                                      "edge transients)", "samples", ros_range=(0, 10**5),
                                      read_only=True)
    max_trials: int = declare(12, "build_dataset: trials per trajectory at most (a goal "
                              "names its own)", ros_range=(1, 1000))
    tolerance: float = declare(1.0e-10, "build_dataset: stop when the peak error improves "
                               "less (a goal names its own)", "m", ros_range=(0.0, 1.0))
    patience: int = declare(2, "trials without improvement > tolerance before stopping",
                            ros_range=(1, 100))
    force: bool = declare(False, "run even when the convergence certificate is >= 1",
                          read_only=True)
    trial_timeout: float = declare(10.0, "a sim that does not answer within this is taken "
                                   "as gone", "s", ros_range=(0.1, 3600.0))
    sim_wait: float = declare(30.0, "a goal waits this long while no sim answers at all (a "
                              "sim starting with the graph); for a busy sim it waits in turn "
                              "as long as it takes", "s", ros_range=(0.0, 3600.0))
    max_waiting_goals: int = declare(64, "goals waiting for a sim at most; another is "
                                     "rejected (busy)", ros_range=(1, 10000), read_only=True)
    noise_seed: int = declare(0, "trial k of trajectory i gets noise seeded by (noise_seed, "
                              "i, k): the dataset does not depend on which sim ran what; -1 = "
                              "each sim's own noise sequence", ros_range=(-1, 2**62))
    feedforward_service: str = declare("tail_ilc_ff/get_feedforward", "a goal with "
                                       "warm_start asks this server for trial 0's "
                                       "feedforward", read_only=True)
    feedforward_timeout: float = declare(10.0, "a warm start waits this long for the "
                                         "server's answer, then starts cold", "s",
                                         ros_range=(0.1, 600.0))
    result_timeout: int = declare(10, "a finished goal's result is kept this long for a "
                                  "client that asks late (rclpy's default: 900)", "s",
                                  ros_range=(1, 86400), read_only=True)
    cpu_nice: int = declare(0, "nice value of the expert node's threads; 10 beside a serving "
                            "feedforward server: learning yields the cores to its answers "
                            "(tail_ilc_common/cpu_priority.py)", ros_range=(0, 19),
                            read_only=True)
    append_min_trials: int = declare(3, "a learned task joins a goal's dataset after at "
                                     "least this many trials (admission.py)",
                                     ros_range=(2, 1000), read_only=True)
    append_noise_factor: float = declare(20.0, "... and when its best peak error is within "
                                         "this many times the sensor noise rms the sim "
                                         "reports (converged: about 4-5)",
                                         ros_range=(1.0, 1e4), read_only=True)
    datasets_dir: str = declare("datasets", "a goal's dataset NAME is appended to "
                                "<datasets_dir>/NAME", read_only=True)


PARAMS = specs_from(ExpertSettings)


def ilc_settings(values: dict) -> ILCSettings:
    return ILCSettings(q_cutoff_hz=float(values["q_cutoff_hz"]), q_order=int(values["q_order"]),
                       learning_gain=float(values["learning_gain"]),
                       pad_samples=int(values["pad_samples"]),
                       edge_taper_samples=int(values["edge_taper_samples"]))


ILC_MANIFEST_KEYS = ("mode", "q_cutoff_hz", "q_order", "edge_taper_samples", "learning_gain",
                     "sample_time")
"""What a dataset's tasks must share to be learned from together (the ILC that made them)."""


def ilc_manifest(values: dict, params: MMPAParameters) -> dict:
    """The manifest entries of ILC_MANIFEST_KEYS for tasks learned with ``values``."""
    settings = ilc_settings(values)
    return {"mode": values["mode"], "q_cutoff_hz": settings.q_cutoff_hz,
            "q_order": settings.q_order, "edge_taper_samples": settings.edge_taper_samples,
            "learning_gain": settings.learning_gain, "sample_time": params.sample_time}


def provenance(source: str, result, trials: int, values: dict, **extra) -> dict:
    """How a task was learned: ``source`` (build_dataset, learn, adapt), when [s since
    the epoch], the plant that ran its best trial (``result``: that TrialResult), the
    model the ILC was designed on, and the trials it took."""
    return {"source": source, "time": time.time(),
            "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "plant_id": str(getattr(result, "plant_id", "")),
            "design_model": values["mmpa_config"] or "mmpa_model/config/mmpa.yaml",
            "trials": int(trials), **extra}


def model_parameters(values: dict) -> MMPAParameters:
    return load_parameters(values["mmpa_config"] or None)


def sim_names(values: dict) -> list[str]:
    return [s.strip() for s in str(values["sim_nodes"]).split(",") if s.strip()]
