# What the expert learned on one axis of a task (an entry of ExpertRecord.axes).
string axis                     # one of x y z rx ry rz
float64[] learned               # the converged ILC signal [N | N m]; in correction mode on top of mass feedforward
float64[] applied               # feedforward applied in the best trial [N | N m]
float64[] error                 # tracking error of the best trial [m | rad]
float64[] feedback              # feedback controller output in the best trial [N | N m]
float64[] peak_error_history    # peak error of this axis in the scanning windows, every trial [m | rad]
float64 certificate             # max over frequency of |Q (1 - J L)| against the true plant (< 1: converges)
