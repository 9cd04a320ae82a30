# Defaults of `ros2 run ilc_expert expert` and `ros2 run ilc_expert build_dataset`
# (override with --ros-args -p name:=value). Generated from the declarations in
# ilc_expert/settings.py by `make config`: edit them there, not this file.
"/**":
  ros__parameters:
    # sim_nodes: comma-separated names of the sims the expert uses (those of them that
    #   run; the default: the testbed's standard names); '' = every RunTrial service
    #   found in the node's namespace, whoever serves it (read-only)
    sim_nodes: mmpa_sim,mmpa_sim_2,mmpa_sim_3,mmpa_sim_4
    # mmpa_config: plant/controller params file the ILC designs from; '' =
    #   mmpa_model's config/mmpa.yaml (read-only)
    mmpa_config: ''
    # mode: correction: learn on top of mass feedforward; total: learn the whole
    #   feedforward; correction or total (read-only)
    mode: correction
    # q_cutoff_hz: robustness filter Q cutoff (below the first |1 - J L| = 1 crossing)
    #   [Hz]; in [1, 4000] (read-only)
    q_cutoff_hz: 300.0
    # q_order: Butterworth order of Q (zero phase: effective order 2N); in [1, 12]
    #   (read-only)
    q_order: 4
    # learning_gain: alpha in f_{k+1} = Q (f_k + alpha L e_k); in [0.01, 1.99]
    #   (read-only)
    learning_gain: 1.0
    # pad_samples: edge padding of the FFT filtering [samples]; in [64, 1e+06]
    #   (read-only)
    pad_samples: 4096
    # edge_taper_samples: L e tapered to zero over this at both ends (no edge
    #   transients) [samples]; in [0, 100000] (read-only)
    edge_taper_samples: 128
    # max_trials: build_dataset: trials per trajectory at most (a goal names its own);
    #   in [1, 1000]
    max_trials: 12
    # tolerance: build_dataset: stop when the peak error improves less (a goal names
    #   its own) [m]; in [0, 1]
    tolerance: 1.0e-10
    # patience: trials without improvement > tolerance before stopping; in [1, 100]
    patience: 2
    # force: run even when the convergence certificate is >= 1 (read-only)
    force: false
    # trial_timeout: a sim that does not answer within this is taken as gone [s]; in
    #   [0.1, 3600]
    trial_timeout: 10.0
    # sim_wait: a goal waits this long while no sim answers at all (a sim starting
    #   with the graph); for a busy sim it waits in turn as long as it takes [s]; in
    #   [0, 3600]
    sim_wait: 30.0
    # max_waiting_goals: goals waiting for a sim at most; another is rejected (busy);
    #   in [1, 10000] (read-only)
    max_waiting_goals: 64
    # noise_seed: trial k of trajectory i gets noise seeded by (noise_seed, i, k): the
    #   dataset does not depend on which sim ran what; -1 = each sim's own noise
    #   sequence; in [-1, 4.61169e+18]
    noise_seed: 0
    # feedforward_service: a goal with warm_start asks this server for trial 0's
    #   feedforward (read-only)
    feedforward_service: tail_ilc_ff/get_feedforward
    # feedforward_timeout: a warm start waits this long for the server's answer, then
    #   starts cold [s]; in [0.1, 600]
    feedforward_timeout: 10.0
    # result_timeout: a finished goal's result is kept this long for a client that
    #   asks late (rclpy's default: 900) [s]; in [1, 86400] (read-only)
    result_timeout: 10
    # cpu_nice: nice value of the expert node's threads; 10 beside a serving
    #   feedforward server: learning yields the cores to its answers
    #   (tail_ilc_common/cpu_priority.py); in [0, 19] (read-only)
    cpu_nice: 0
    # append_min_trials: a learned task joins a goal's dataset after at least this
    #   many trials (admission.py); in [2, 1000] (read-only)
    append_min_trials: 3
    # append_noise_factor: ... and when its best peak error is within this many times
    #   the sensor noise rms the sim reports (converged: about 4-5); in [1, 10000]
    #   (read-only)
    append_noise_factor: 20.0
    # datasets_dir: a goal's dataset NAME is appended to <datasets_dir>/NAME
    #   (read-only)
    datasets_dir: datasets
