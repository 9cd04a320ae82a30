# Presets of `make demo` / `ros2 run tail_ilc_bringup demo --preset NAME`.
# default: finishes in well under 15 minutes on a 2-core machine; it reduces the
# training set (every 4th of the 618 training trajectories) and the epochs, and says so
# in the report. paper: the paper's full scale (618 / 42 trajectories, 5000 epochs).
default:
  train_stride: 4          # learn every 4th training trajectory (155 of 618)
  test_count: 42           # all test trajectories
  tail_epochs: 1500
  nn_epochs: 20
  sims: 2
  evaluate_train: 20       # training trajectories evaluated through the sim per policy
paper:
  train_stride: 1
  test_count: 42
  tail_epochs: 5000
  nn_epochs: 60
  sims: 2
  evaluate_train: 42
# smoke: the test suite's end-to-end run of the whole pipeline (about a minute).
smoke:
  train_stride: 40
  test_count: 6
  tail_epochs: 60
  nn_epochs: 2
  sims: 2
  evaluate_train: 4
