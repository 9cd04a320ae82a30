# Defaults of `ros2 run ilc_expert expert` and `ros2 run ilc_expert build_dataset`
# (override with --ros-args -p name:=value).
"/**":  # every node name: a renamed node (__node:=...) reads this file too
  ros__parameters:
    sim_nodes: ""            # comma-separated sim names (mmpa_sim,mmpa_sim_2); "" = every RunTrial service found
    mmpa_config: ""          # plant/controller params file the ILC designs from; "" = mmpa_model's config/mmpa.yaml
    mode: correction         # correction: learn on top of mass feedforward; total: learn the whole feedforward
    q_cutoff_hz: 300.0       # robustness filter Q cutoff [Hz] (below the first |1 - J L| = 1 crossing)
    q_order: 4               # Butterworth order of Q (zero phase: effective order 2N)
    learning_gain: 1.0       # alpha in f_{k+1} = Q (f_k + alpha L e_k)
    pad_samples: 4096        # edge padding of the FFT filtering [samples]
    edge_taper_samples: 128  # L e tapered to zero over this at both ends (no edge transients) [samples]
    max_trials: 12           # build_dataset: trials per trajectory at most (a goal names its own)
    tolerance: 1.0e-10       # build_dataset: [m] stop when the peak error improves less (a goal names its own)
    patience: 2              # trials without improvement > tolerance before stopping
    force: false             # run even when the convergence certificate is >= 1
    trial_timeout: 10.0      # [s] a sim that does not answer within this is taken as gone
    sim_wait: 30.0           # [s] a goal waits this long while no sim answers (a sim starting with the graph);
                             # for a busy sim it waits in turn as long as it takes
    max_waiting_goals: 64    # goals waiting for a sim at most; another is rejected (busy)
    noise_seed: 0            # trial k of trajectory i gets noise seeded by (noise_seed, i, k): the dataset does
                             # not depend on which sim ran what; -1 = each sim's own noise sequence
    feedforward_service: tail_ilc_ff/get_feedforward  # a goal with warm_start asks this server for trial 0's feedforward
    feedforward_timeout: 10.0  # [s] a warm start waits this long for the server's answer, then starts cold
    result_timeout: 10       # [s] a finished goal's result is kept this long for a client that asks late (rclpy's default: 900)
    datasets_dir: datasets   # a goal's dataset NAME is appended to <datasets_dir>/NAME
