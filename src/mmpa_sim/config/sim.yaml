# The sim node's own options (`ros2 run mmpa_sim sim`); the plant, the controller and the
# trial limits it simulates are mmpa_model's config/mmpa.yaml, declared on the node too.
# Generated from the declarations in mmpa_model/sim_node_settings.py by `make config`:
# edit them there, not this file. "/**": every node name, so a renamed node
# (__node:=...) reads this file too.
"/**":
  ros__parameters:
    # publish_pose_wrench: publish every trial's pose and wrench on ~/pose, ~/wrench
    #   (standard geometry_msgs PoseStamped, WrenchStamped); true or false
    publish_pose_wrench: false
    # pose_wrench_rate: their rate within a trial (decimated from the sample rate)
    #   [Hz]; in [1, 100000]
    pose_wrench_rate: 1000.0
    # exposure_slit: width of the exposure slit in the scan direction: the moving
    #   average and moving standard deviation of the true error are over slit / scan
    #   speed in each scanning window [m]; in [1e-05, 1]
    exposure_slit: 0.008
    # cpu_nice: nice value of the node's threads; 10 beside a serving feedforward
    #   server: trials yield the cores to its answers; in [0, 19] (read-only)
    cpu_nice: 0
    # compute_threads: threads of the trial kernel (numba) and BLAS in the node; 1
    #   leaves the other cores to the graph (0 = library default); in [0, 64]
    #   (read-only)
    compute_threads: 1
    # max_waiting_trials: requests of ~/run_trial waiting for the simulator at most;
    #   one more is answered busy (trial_queue.py); in [0, 1000] (read-only)
    max_waiting_trials: 4
    # priority_clients: comma-separated node names (patterns: *) whose
    #   ~/run_trial_priority requests go first; while another node holds a client of
    #   it, that service has no priority (WARN); a string (read-only)
    priority_clients: ilc_expert,ilc_expert_dataset,tail_ilc_demo*
