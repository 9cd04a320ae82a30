# A day in the lab (`ros2 run tail_ilc_bringup lab_day`, `make demo` with --lab-day,
# bench/in_service.py): the trained model serves new tasks of the study's class, learns
# some of them warm-started and refits itself; the plant changes, the server's drift
# monitor warns, the expert relearns a few tasks on the new plant and the model refits
# with the old tasks down-weighted. The drift and refit settings are the feedforward
# server's (tail_ilc_ff config/server.yaml), the ILC's the expert's (config/expert.yaml).
tasks_seed: 1821        # the lab's new tasks: the study's class drawn with this seed (no set of it uses it)
served: 50              # tasks served on the plant as trained
learned: 10             # of them, learned warm-started and appended to the dataset
compare: 40             # new tasks served before and after those are added (same noise)
warm_cold: 20           # held-out tasks learned cold and warm: trials to floor_factor x the noise floor
floor_factor: 1.1
floor_seeds: 10         # trials at rest that measure a task's noise floor
learn_trials: 12        # max trials of a learned task (the expert's max_trials)
change:                 # the plant change: a payload and a mover of other magnets
  mass_factor: 1.06            # true mass x this
  wrench_amplitude_factor: 1.3 # every wrench-error term's amplitude x this
  wrench_phase_shift_rad: 0.3  # and its phase + this
until_warning: 40       # tasks served on the changed plant at most, waiting for the warning
adapt_pool: 60          # tasks the adapting step chooses from (new tasks of the class)
adapt_tasks: 10         # the most informative of them, relearned warm-started on the changed plant
adapt_trials: 3         # trials each (trial 0 applies the served signal): 30 in all
after: 40               # tasks served after adapting, against the ILC re-learned on each
