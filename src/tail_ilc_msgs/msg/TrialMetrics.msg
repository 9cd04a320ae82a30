# The metrics of one trial (a TrialResult without its signals), as ilc_expert
# build_dataset records every trial on /ilc_expert/trial_metrics: a few hundred bytes
# instead of megabytes. Arrays run over the simulated axes, in the order of axes.
std_msgs/Header header                     # stamp: when the trial finished
string trajectory_id                       # id of the reference trajectory
uint32 trial                               # trial index, 0 = first trial
string policy                              # feedforward policy used (ilc, mass, ...)
string sim                                 # the sim node that ran it
string[] axes                              # the simulated axes (x y z rx ry rz)
float64[] peak_error_constant_velocity     # max |e| in the constant-velocity window [m | rad]
float64[] rms_error_constant_velocity      # rms of e in the constant-velocity window [m | rad]
float64[] peak_error                       # max |e| over the whole trial [m | rad]
int64 noise_seed                           # the sensor-noise seed the trial used
float64 compute_time                       # wall time of the simulation [s]
string served_id                           # the served answer its feedforward was, '' for none (what the feedforward server's drift monitor matches)
