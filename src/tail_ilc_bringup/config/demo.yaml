# Presets of `make demo` / `ros2 run tail_ilc_bringup demo --preset NAME`.
# default: the planar study: tasks of the planar class (config/planar_class.yaml of
# trajectory_server) on the plant of mmpa_model's config/mmpa.yaml, learned by the expert,
# the students trained on every 2nd training task (309 of 618) with fewer epochs than
# the paper's, every policy evaluated on the test set and the evaluation sets (a)-(e). paper: the paper's study (its 618 / 42 trajectory class on
# x and y, Table II) on a plant like the one it describes (config/paper_plant.yaml: the
# commutation ripple alone). smoke: the test suite's end-to-end run of the whole pipeline.
# datasets: key -> the class's set to learn, its axis ("" = the class's) and the
# build_dataset selection (count, stride); train / test: the datasets the students train
# and report on; evaluate: the tables of the report, dataset key -> title.
# `timeouts` (not a preset): the demo's own waits [s], the same for every preset.
timeouts:
  service: 30.0            # one service answer (trajectory, feedforward, trial)
  node_start: 60.0         # a node's service appearing after `ros2 run`
  subscriber: 10.0         # the recorder subscribing to a topic
default:
  class: planar_class.yaml
  plant: ""                # "" = mmpa_model's config/mmpa.yaml; or a file of this config/
  datasets:
    train: {set: train, stride: 2}
    test: {set: test}
    single: {set: single}
    planar: {set: planar}
    sequence: {set: sequence}
    durations: {set: durations}
    stroke: {set: stroke}
  train: [train]
  test: [test]
  evaluate:
    test: "(a) test set: the class's unseen tasks"
    single: "(b) single-axis moves of both signs from random starts, the other axis at a random offset"
    planar: "(c) planar moves: x and y at once, different profiles"
    sequence: "(d) step-and-scan: 3 to 5 scans back and forth with dwells, steps between them"
    durations: "(e) other durations: 1.5 s and 4 s"
    stroke: "(f) the whole stroke: moves of 0.3 to 0.46 m, to the edges and corners"
  tail_epochs: 1000
  tail_patience: 50        # stop 50 epochs after the best loss on held-out training tasks
  nn_epochs: 10
  net_epochs: 10           # nn_planar, seq_ilc and field_net
  sims: 2
  evaluate_train: 10       # training tasks evaluated through the sim per policy (Figure 5)
paper:
  class: trajectory_class.yaml
  plant: paper_plant.yaml
  datasets:
    train: {set: train}
    test: {set: test}
    random: {set: random}
    durations: {set: durations}
    train-y: {set: train, axis: y}
    test-y: {set: test, axis: y}
  train: [train, train-y]
  test: [test, test-y]
  evaluate:
    test: "(a) test set, x: the class's unseen trajectories"
    random: "(b) off the grid, x: drawn at random inside the class bounds"
    durations: "(c) other durations, x: 1.5 s and 4 s"
    test-y: "(d) test set, y"
  tail_epochs: 5000
  tail_patience: 0         # the paper's: every epoch
  nn_epochs: 60
  net_epochs: 20
  sims: 2
  evaluate_train: 42
smoke:
  class: planar_class.yaml
  plant: ""
  datasets:
    train: {set: train, count: 40}
    test: {set: test, count: 4}
    sequence: {set: sequence, count: 2}
    durations: {set: durations, count: 2}
  train: [train]
  test: [test]
  evaluate:
    test: "(a) test set"
    sequence: "(d) step-and-scan sequences"
    durations: "(e) other durations"
  tail_epochs: 30
  tail_patience: 10        # short, so the suite's run goes through early stopping too
  nn_epochs: 2
  net_epochs: 2
  sims: 2
  evaluate_train: 2
  lab_day: {served: 8, learned: 3, compare: 4, warm_cold: 2, until_warning: 8,
            adapt_pool: 10, adapt_tasks: 4, after: 4}   # --lab-day: a short day
