# Presets of `make demo` / `ros2 run tail_ilc_bringup demo --preset NAME`.
# default: finishes in about 10 minutes on a 2-core machine; it reduces the training set
# (every 4th of the 618 training trajectories) and the epochs, and says so in the
# report. paper: the paper's full scale (618 / 42 trajectories, 5000 epochs).
# Every preset learns and evaluates: train and test on each of `axes`, and on x the
# evaluation sets of the class off the grid (`random`) and of other durations.
# `timeouts` (not a preset): the demo's own waits [s], the same for every preset.
timeouts:
  service: 30.0            # one service answer (trajectory, feedforward, trial)
  node_start: 60.0         # a node's service appearing after `ros2 run`
  subscriber: 10.0         # the recorder subscribing to a topic
default:
  axes: [x, y]
  train_stride: 4          # learn every 4th training trajectory (155 of 618)
  test_count: 42           # all test trajectories
  random_count: 40         # trajectories drawn inside the class bounds, off the grid
  durations_count: 20      # trajectories of other durations
  tail_epochs: 1500
  nn_epochs: 20
  sims: 2
  evaluate_train: 20       # training trajectories evaluated through the sim per policy
paper:
  axes: [x, y]
  train_stride: 1
  test_count: 42
  random_count: 40
  durations_count: 20
  tail_epochs: 5000
  nn_epochs: 60
  sims: 2
  evaluate_train: 42
# smoke: the test suite's end-to-end run of the whole pipeline (a few minutes).
smoke:
  axes: [x, y]
  train_stride: 40
  test_count: 6
  random_count: 4
  durations_count: 4
  tail_epochs: 60
  nn_epochs: 2
  sims: 2
  evaluate_train: 4
