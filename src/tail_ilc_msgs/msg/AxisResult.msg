# The outcome of one trial on one axis. Arrays are sample-aligned with the reference.

string axis                          # one of x y z rx ry rz
float64[] error                      # tracking error e = r - y_measured [m | rad]
float64[] feedforward                # feedforward applied [N | N m]
float64[] feedback                   # feedback controller output [N | N m]
float64 peak_error_constant_velocity # max |e| in the constant-velocity window [m | rad]
float64 rms_error_constant_velocity  # rms of e in the constant-velocity window [m | rad]
float64 peak_error                   # max |e| over the whole trial [m | rad]

# Added fields (not in the first interface contract):
float64[] measured_position          # measured position y (with sensor noise) [m | rad]
float64[] total_force                # feedforward + feedback [N | N m]
float64 peak_true_error_constant_velocity  # max |r - y_true| (the mover, no sensor noise) in the scanning windows [m | rad]
float64 moving_average_peak      # max |MA| of the true error over the exposure time, inside the scanning windows [m | rad]
float64 moving_std_peak          # max MSD (moving standard deviation) of the true error, likewise [m | rad]
float64 noise_rms                # rms of the sensor noise this axis ran with [m | rad]: the floor the error converges to
