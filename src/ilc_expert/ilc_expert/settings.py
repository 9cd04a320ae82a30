"""The expert's ROS parameters: specs, and their translation into ILC settings."""
from __future__ import annotations

import time

from ilc_expert.frequency_ilc import ILCSettings
from mmpa_model.parameters import MMPAParameters, load_parameters
from tail_ilc_common.params import ParamSpec

PARAMS = {
    "sim_nodes": ParamSpec("comma-separated sim node names; '' = discover RunTrial services "
                           "in the node's namespace", read_only=True),
    "mmpa_config": ParamSpec("plant/controller params file; '' = mmpa_model's config/mmpa.yaml",
                             read_only=True),
    "mode": ParamSpec("correction (on top of mass feedforward) or total", read_only=True),
    "q_cutoff_hz": ParamSpec("robustness filter cutoff [Hz]", 1.0, 4000.0, read_only=True),
    "q_order": ParamSpec("Butterworth order of Q", 1, 12, read_only=True),
    "learning_gain": ParamSpec("learning gain alpha", 0.01, 1.99, read_only=True),
    "pad_samples": ParamSpec("FFT edge padding [samples]", 64, 10**6, read_only=True),
    "edge_taper_samples": ParamSpec("L e tapered to zero over this at both ends [samples]",
                                    0, 10**5, read_only=True),
    "max_trials": ParamSpec("build_dataset: trials per trajectory at most", 1, 1000),
    "tolerance": ParamSpec("build_dataset: stop when the peak error improves less [m]",
                           0.0, 1.0),
    "patience": ParamSpec("trials without improvement before stopping", 1, 100),
    "force": ParamSpec("run even when the certificate is >= 1", read_only=True),
    "trial_timeout": ParamSpec("seconds before a silent sim counts as gone", 0.1, 3600.0),
    "sim_wait": ParamSpec("seconds a goal waits while no sim answers at all (a goal waits "
                          "for a busy sim as long as it takes)", 0.0, 3600.0),
    "max_waiting_goals": ParamSpec("goals waiting for a sim at most; more are rejected",
                                   1, 10000, read_only=True),
    "noise_seed": ParamSpec("base of the trials' sensor-noise seeds, derived per (trajectory, "
                            "trial); -1 = each sim's own sequence", -1, 2**62),
    "feedforward_service": ParamSpec("GetFeedforward service a warm-started goal asks",
                                     read_only=True),
    "feedforward_timeout": ParamSpec("seconds a warm start waits for the server", 0.1, 600.0),
    "datasets_dir": ParamSpec("folder of the named datasets goals append to", read_only=True),
    "result_timeout": ParamSpec("seconds a finished goal's result is kept", 1, 86400,
                                read_only=True),
}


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
