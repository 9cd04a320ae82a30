"""The feedforward server's parameters, declared once (``config/server.yaml`` is
generated from these declarations by ``make config``; the node declares its ROS
parameters from them with ``tail_ilc_common.params.specs_from``)."""
from __future__ import annotations

from dataclasses import dataclass

from tail_ilc_core.declared import declare

HEADER = """\
Defaults of `ros2 run tail_ilc_ff server` (override with --ros-args -p name:=value).
Generated from the declarations in tail_ilc_ff/serving/server_settings.py by `make config`:
edit them there, not this file."""


@dataclass(frozen=True)
class ServerSettings:
    """What ``ros2 run tail_ilc_ff server`` reads (server_node.py)."""

    model: str = declare("", "model directory (from `ros2 run tail_ilc_ff train`); '' = "
                         "none yet (requests are refused until it is set); once serving, "
                         "it may be set to another model under models_root, never to ''")
    models_root: str = declare("", "a model set at run time must lie under this directory "
                               "(its refits too); '' = the directory holding the model the "
                               "server started with", read_only=True)
    default_policy: str = declare("", "policy of a request that leaves it empty; '' = per "
                                  "axis, the whole feedforward training measured best",
                                  read_only=True)
    max_novelty: float = declare(1000.0, "a reference this many times beyond the trained "
                                 "sizes in some derivative is refused as absurd (a 0.8 m "
                                 "move: ~2; acceleration 1e300: 1e299)",
                                 ros_range=(1.0, 1e12), read_only=True)
    publish_feedforward: bool = declare(True, "publish every served signal on ~/feedforward")
    record: bool = declare(True, "record every answered request (~/served) into a bag",
                           read_only=True)
    record_dir: str = declare("", "that bag; '' = $TAIL_ILC_BAGS (default bags/) + <UTC "
                              "time>_tail_ilc_ff", read_only=True)
    record_signals: bool = declare(False, "also record every served signal (167 KB each; "
                                   "large under load)", read_only=True)
    max_samples: int = declare(0, "longest reference served; 0 = the plant's max_samples "
                               "(mmpa_model config/mmpa.yaml)", "samples",
                               ros_range=(0, 10**8), read_only=True)
    compute_threads: int = declare(1, "BLAS and torch threads; 1 leaves the other cores to "
                                   "the rest of the graph (0 = the libraries' default)",
                                   ros_range=(0, 64), read_only=True)
    compute_workers: int = declare(2, "requests computed at once (each with "
                                   "compute_threads); a long one never holds up the rest",
                                   ros_range=(1, 64), read_only=True)
    switch_interval: float = declare(0.0005, "Python's thread switch interval "
                                     "(sys.setswitchinterval; Python's default 0.005): how "
                                     "long the executor and the answers wait for the "
                                     "interpreter a computing request holds (bench/load.py: "
                                     "the tail under load)", "s", ros_range=(1e-5, 0.1),
                                     read_only=True)
    max_pending_requests: int = declare(32, "requests in the server at most (computing or "
                                        "waiting their turn); one more is answered "
                                        "\"busy: ...\"", ros_range=(1, 1024), read_only=True)
    dataset: str = declare("", "expert dataset directory the model refits from as it grows "
                           "(the expert's goals append to it); '' = no refit",
                           section="Learning in service (refit.py, drift.py)", read_only=True)
    refit_period: float = declare(5.0, "how often the dataset is looked at for new tasks",
                                  "s", ros_range=(0.1, 3600.0), read_only=True)
    adapt_since: float = declare(0.0, "tasks learned before this are of an old plant "
                                 "(down-weighted) when the tasks after it show the change "
                                 "(refit_guard.py); setting it refits at once",
                                 "s since the epoch", ros_range=(0.0, 1e11))
    stale_weights: tuple = declare((0.1, 0.01, 0.001, 0.0), "candidate least-squares "
                                   "weights of such a task", read_only=True)
    prior_tasks: tuple = declare((0.0, 0.3, 1.0, 3.0, 10.0), "candidate pulls of each "
                                 "coefficient towards the current model's, in old tasks' "
                                 "worth (leave-one-out on the new tasks chooses both)",
                                 read_only=True)
    min_new_tasks: int = declare(3, "new tasks needed before a refit (they check it, "
                                 "leave-one-out)", ros_range=(2, 100000), read_only=True)
    refit_tolerance: float = declare(0.05, "a refit is kept when its leave-one-out error is "
                                     "at most (1 + this) x the current model's (honest "
                                     "tasks of the plant the model knows move it by a few "
                                     "%, either way)",
                                     ros_range=(0.0, 1.0), read_only=True)
    refit_old_tolerance: float = declare(0.05, "... and when the tasks the model knew, held "
                                         "out, track within (1 + this) x the refit without "
                                         "the new tasks (refit_guard.py)",
                                         ros_range=(0.0, 1.0), read_only=True)
    disagreement_factor: float = declare(5.0, "a new task off by more than this x the "
                                         "model's held-out level, under the model and under "
                                         "the other new tasks, is quarantined; adapt_since "
                                         "is followed when the new tasks are off by it",
                                         ros_range=(1.5, 1e5), read_only=True)
    refit_dir: str = declare("", "where kept refits are written (<refit_dir>/v<version>); "
                             "'' = <model>.refits", read_only=True)
    trial_metrics_topics: str = declare("mmpa_sim/trial_metrics", "comma-separated "
                                        "TrialMetrics topics of the sims whose trials are "
                                        "watched", read_only=True)
    drift_factor: float = declare(2.0, "warn when the served tasks' measured / expected "
                                  "peak error exceeds this", ros_range=(1.01, 1e6),
                                  read_only=True)
    drift_trials: int = declare(5, "in the median of this many trials",
                                ros_range=(1, 10000), read_only=True)

