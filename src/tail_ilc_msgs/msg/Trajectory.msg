# A sampled setpoint trajectory for one axis: the (first) move starts at start_time;
# before it the setpoint rests at its start position (position[0]), after the last move
# at its end. A sequence of moves (GenerateSequence) has the profile of its first move.
# All arrays have the same length n; sample k is at time k * sample_time.

std_msgs/Header header          # stamp: when it was generated; frame_id: unused
string id                       # stable id, e.g. "train-0042", "test-0003", or a generated one
string axis                     # one of x y z rx ry rz
MotionProfile profile           # the requested bounds and displacement
float64 sample_time             # sampling period [s] (default 120e-6)
float64 start_time              # time at which the move starts [s], a whole number of samples
float64[] position              # setpoint [m | rad]
float64[] velocity              # first derivative [m/s | rad/s]
float64[] acceleration          # second derivative [m/s^2 | rad/s^2]
float64[] jerk                  # third derivative [m/s^3 | rad/s^3]
float64[] snap                  # fourth derivative, piecewise constant [m/s^4 | rad/s^4]
float64 constant_velocity_start # start of the (first) constant-velocity (scanning) window [s]
float64 constant_velocity_end   # its end [s] (see constant_velocity_windows for all of them)

# Added fields (not in the first interface contract):
float64[4] phase_durations      # t1 (const snap), t2 (const jerk), t3 (const acc), t4 (const vel) [s]
float64 snap_used               # snap amplitude actually used, <= profile.max_snap [m/s^4 | rad/s^4]
float64 move_time               # 8 t1 + 4 t2 + 2 t3 + t4 [s]
float64[] constant_velocity_windows  # every scanning window: start0, end0, start1, end1, ... [s]; a pair with
                                     # end <= start is empty (a held axis lists 0, 0): the list is never empty
