# The sim node's own options (`ros2 run mmpa_sim sim`); the plant, the controller and the
# trial limits it simulates are mmpa_model's config/mmpa.yaml, declared on the node too.
"/**":  # every node name: a renamed node (__node:=...) reads this file too
  ros__parameters:
    publish_pose_wrench: false      # every trial's pose (PoseStamped) and wrench (WrenchStamped) on ~/pose, ~/wrench
    pose_wrench_rate: 1000.0        # [Hz] their rate within a trial (decimated from 8.33 kHz)
    exposure_slit: 0.008            # [m] the exposure slit's width in the scan direction: MA / MSD of the true error over slit / scan speed
    cpu_nice: 0                     # nice value of its threads (0..19); 10 when it learns beside a serving feedforward server: trials yield the cores to its answers
    max_waiting_trials: 4           # requests of ~/run_trial waiting at most; one more is answered busy (trial_queue.py)
    priority_clients: ilc_expert,ilc_expert_dataset,tail_ilc_demo*  # nodes (patterns: *) whose ~/run_trial_priority requests go first (none while another node holds a client of it)
