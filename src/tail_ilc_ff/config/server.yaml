# Defaults of `ros2 run tail_ilc_ff server` (override with --ros-args -p name:=value).
# Generated from the declarations in tail_ilc_ff/serving/server_settings.py by `make config`:
# edit them there, not this file.
"/**":
  ros__parameters:
    # model: model directory (from `ros2 run tail_ilc_ff train`); '' = none yet
    #   (requests are refused until it is set); once serving, it may be set to another
    #   model under models_root, never to ''
    model: ''
    # models_root: a model set at run time must lie under this directory (its refits
    #   too); '' = the directory holding the model the server started with (read-only)
    models_root: ''
    # default_policy: policy of a request that leaves it empty; '' = per axis, the
    #   whole feedforward training measured best (read-only)
    default_policy: ''
    # max_novelty: a reference this many times beyond the trained sizes in some
    #   derivative is refused as absurd (a 0.8 m move: ~2; acceleration 1e300: 1e299);
    #   in [1, 1e+12] (read-only)
    max_novelty: 1000.0
    # publish_feedforward: publish every served signal on ~/feedforward
    publish_feedforward: true
    # record: record every answered request (~/served) into a bag (read-only)
    record: true
    # record_dir: that bag; '' = $TAIL_ILC_BAGS (default bags/) + <UTC
    #   time>_tail_ilc_ff (read-only)
    record_dir: ''
    # record_signals: also record every served signal (167 KB each; large under load)
    #   (read-only)
    record_signals: false
    # max_samples: longest reference served; 0 = the plant's max_samples (mmpa_model
    #   config/mmpa.yaml) [samples]; in [0, 1e+08] (read-only)
    max_samples: 0
    # compute_threads: BLAS and torch threads; 1 leaves the other cores to the rest of
    #   the graph (0 = the libraries' default); in [0, 64] (read-only)
    compute_threads: 1
    # compute_workers: requests computed at once (each with compute_threads); a long
    #   one never holds up the rest; in [1, 64] (read-only)
    compute_workers: 2
    # switch_interval: Python's thread switch interval (sys.setswitchinterval;
    #   Python's default 0.005): how long the executor and the answers wait for the
    #   interpreter a computing request holds (bench/load.py: the tail under load)
    #   [s]; in [1e-05, 0.1] (read-only)
    switch_interval: 0.0005
    # max_pending_requests: requests in the server at most (computing or waiting their
    #   turn); one more is answered "busy: ..."; in [1, 1024] (read-only)
    max_pending_requests: 32
    # --- Learning in service (refit.py, drift.py) ---
    # dataset: expert dataset directory the model refits from as it grows (the
    #   expert's goals append to it); '' = no refit (read-only)
    dataset: ''
    # refit_period: how often the dataset is looked at for new tasks [s]; in [0.1,
    #   3600] (read-only)
    refit_period: 5.0
    # adapt_since: tasks learned before this are of an old plant (down-weighted) when
    #   the tasks after it show the change (refit_guard.py); setting it refits at once
    #   [s since the epoch]; in [0, 1e+11]
    adapt_since: 0.0
    # stale_weights: candidate least-squares weights of such a task (read-only)
    stale_weights: [0.1, 0.01, 0.001, 0.0]
    # prior_tasks: candidate pulls of each coefficient towards the current model's, in
    #   old tasks' worth (leave-one-out on the new tasks chooses both) (read-only)
    prior_tasks: [0.0, 0.3, 1.0, 3.0, 10.0]
    # min_new_tasks: new tasks needed before a refit (they check it, leave-one-out);
    #   in [2, 100000] (read-only)
    min_new_tasks: 3
    # refit_tolerance: a refit is kept when its leave-one-out error is at most (1 +
    #   this) x the current model's (honest tasks of the plant the model knows move it
    #   by a few %, either way); in [0, 1] (read-only)
    refit_tolerance: 0.05
    # refit_old_tolerance: ... and when the tasks the model knew, held out, track
    #   within (1 + this) x the refit without the new tasks (refit_guard.py); in [0,
    #   1] (read-only)
    refit_old_tolerance: 0.05
    # disagreement_factor: a new task off by more than this x the model's held-out
    #   level, under the model and under the other new tasks, is quarantined;
    #   adapt_since is followed when the new tasks are off by it; in [1.5, 100000]
    #   (read-only)
    disagreement_factor: 5.0
    # refit_dir: where kept refits are written (<refit_dir>/v<version>); '' =
    #   <model>.refits (read-only)
    refit_dir: ''
    # trial_metrics_topics: comma-separated TrialMetrics topics of the sims whose
    #   trials are watched (read-only)
    trial_metrics_topics: mmpa_sim/trial_metrics
    # drift_factor: warn when the served tasks' measured / expected peak error exceeds
    #   this; in [1.01, 1e+06] (read-only)
    drift_factor: 2.0
    # drift_trials: in the median of this many trials; in [1, 10000] (read-only)
    drift_trials: 5
