# The planar task class of the default study: what a planar stage runs, drawn over its
# stroke (the plant's `stroke`, mmpa_model config/mmpa.yaml; trajectory_server reads the
# same file). A task is a trajectory for x and for y of one trial: one axis moving from
# anywhere in either direction with the other held at an offset (single), both moving at
# once (planar), or step-and-scan (sequence: scans back and forth on one axis, the other
# stepping in the dwells). trajectory_server refuses a class whose draws do not fit.
kind: planar
sample_time: 120.0e-6        # [s], 8.33 kHz
duration: 2.5                # [s], 20833 samples
start_time: 0.1              # [s], the (first) move starts here
min_constant_velocity: 0.03  # [s] every scan lasts at least this
stroke_margin: 0.01          # [m] kept free at the stroke's edges
profile:                     # bounds of every drawn move; log: log-uniform
  displacement:     {min: 0.04, max: 0.40}                # |displacement| [m], sign drawn
  max_velocity:     {min: 0.10, max: 1.0}                 # [m/s]
  max_acceleration: {min: 2.0, max: 20.0}                 # [m/s^2]
  max_jerk:         {min: 200.0, max: 2000.0, log: true}  # [m/s^3]
  max_snap:         {min: 1.0e4, max: 2.0e5, log: true}   # [m/s^4]
step: {min: 0.005, max: 0.04}     # |displacement| of a sequence's steps [m]
dwell: {min: 0.02, max: 0.1}      # margin around a step in a sequence's dwell [s]
kinds: {single: 0.4, planar: 0.4, sequence: 0.2}          # shares of a set
sequence_moves: {min: 2, max: 3}  # scans per sequence
sets:                        # the class: training and its unseen test set (the paper's sizes)
  train: {count: 618, seed: 1801}
  test: {count: 42, seed: 1802}
evaluation_sets:             # beyond the test set: one kind each, longer sequences, other lengths
  single: {count: 40, seed: 1811, kinds: {single: 1.0}}
  planar: {count: 40, seed: 1812, kinds: {planar: 1.0}}
  sequence: {count: 30, seed: 1813, kinds: {sequence: 1.0}, sequence_moves: {min: 3, max: 5},
             durations: [3.5]}
  durations: {count: 20, seed: 1814, durations: [1.5, 4.0]}
  stroke: {count: 30, seed: 1815, kinds: {single: 0.3, planar: 0.5, sequence: 0.2},
           displacement: {min: 0.3, max: 0.46}}     # long moves: to the edges and corners
