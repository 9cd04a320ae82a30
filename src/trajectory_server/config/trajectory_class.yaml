# The trajectory class of the paper's simulation study (arXiv 2303.14402, Sec. IV):
# a full grid over the five parameters of a 4th-order profile,
# 11 x 5 x 3 x 2 x 2 = 660 trajectories, split with a fixed seed into 618 train and
# 42 test. Every member must scan (constant velocity) for min_constant_velocity inside
# the trial; trajectory_server refuses a class file that breaks this.
axis: x
sample_time: 120.0e-6        # [s], 8.33 kHz
duration: 2.5                # [s], 20833 samples
start_time: 0.1              # [s], the move starts here
min_constant_velocity: 0.2   # [s]
grid:                        # linearly spaced, min and max included
  displacement:     {min: 0.15, max: 0.30, count: 11}    # [m]
  max_velocity:     {min: 0.20, max: 0.40, count: 5}     # [m/s]
  max_acceleration: {min: 5.0, max: 10.0, count: 3}      # [m/s^2]
  max_jerk:         {min: 250.0, max: 500.0, count: 2}   # [m/s^3]
  max_snap:         {min: 2.0e4, max: 5.0e4, count: 2}   # [m/s^4]
split:
  test_count: 42
  seed: 2303
evaluation_sets:             # drawn uniformly inside the grid's bounds, off the grid
  random:    {count: 40, seed: 4101}                          # the class's duration
  durations: {count: 20, seed: 4102, durations: [1.5, 4.0]}   # other trial lengths [s]
