# Defaults of `ros2 run tail_ilc_ff server` (override with --ros-args -p name:=value).
"/**":  # every node name: a renamed node (__node:=...) reads this file too
  ros__parameters:
    model: ""                  # model directory (from `ros2 run tail_ilc_ff train`); "" = none yet
    default_policy: ""         # policy when a request leaves it empty; "" = per axis, the whole feedforward training measured best
    max_novelty: 1000.0        # refuse a reference this many times beyond the trained sizes (a 0.8 m move: ~2; acceleration 1e300: 1e299)
    publish_feedforward: true  # publish every served signal on ~/feedforward
    record: true               # record every answered request (~/served) into a bag
    record_dir: ""             # that bag; "" = $TAIL_ILC_BAGS (default bags/) + <UTC time>_tail_ilc_ff
    record_signals: false      # also record every served signal (167 KB each; large under load)
    max_samples: 0             # longest reference served [samples] (read-only); 0 = the plant's max_samples (mmpa_model config/mmpa.yaml)
    compute_threads: 1         # BLAS/torch threads; 1 leaves the other cores to the rest of the graph (0 = library default)
    compute_workers: 2         # requests computed at once (each with compute_threads); a long one never holds up the rest
    switch_interval: 0.0005    # [s] Python's thread switch interval (read-only; Python's default 0.005): how long the executor and the answers wait for the interpreter a computing request holds (bench/load.py: the tail under load)
    max_pending_requests: 32   # requests in the server at most (computing or waiting their turn); one more is answered "busy: ..."
    # Learning in service (tail_ilc_ff refit.py, drift.py):
    dataset: ""                # expert dataset directory the model refits from as it grows (the expert's goals append to it); "" = no refit
    refit_period: 5.0          # [s] how often the dataset is looked at for new tasks
    adapt_since: 0.0           # [s since the epoch] tasks learned before this are of an old plant (down-weighted); setting it refits at once
    stale_weights: [0.1, 0.01, 0.001, 0.0]  # candidate least-squares weights of such a task
    prior_tasks: [0.0, 0.3, 1.0, 3.0, 10.0]  # candidate pulls of each coefficient towards the current model's, in old tasks' worth (leave-one-out on the new tasks chooses both)
    min_new_tasks: 3           # new tasks needed before a refit (they check it, leave-one-out)
    refit_tolerance: 0.01      # a refit is kept when its leave-one-out error is at most (1 + this) x the current model's
    refit_dir: ""              # where kept refits are written (<refit_dir>/v<version>); "" = <model>.refits
    trial_metrics_topics: "mmpa_sim/trial_metrics"  # comma-separated TrialMetrics topics of the sims whose trials are watched
    drift_factor: 2.0          # warn when the served tasks' measured / expected peak error exceeds this
    drift_trials: 5            # in the median of this many trials
