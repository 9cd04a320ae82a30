# The outcome of one trial of the closed loop, all axes.

std_msgs/Header header   # stamp: when the trial finished
string trajectory_id     # id of the reference trajectory (of the first moving axis)
uint32 trial             # trial index, 0 = first trial
string policy            # feedforward policy used (ilc, tail_ilc, nn_ilc, mass, none, ...)
AxisResult[] axes        # one entry per simulated axis

# Added fields (not in the first interface contract):
float64 sample_time      # sampling period [s]
float64 constant_velocity_start  # first scanning window used for the metrics [s]
float64 constant_velocity_end    # [s]
int64 noise_seed         # the sensor-noise seed the trial used
float64 compute_time     # wall time of the simulation [s]
float64[] constant_velocity_windows  # every scanning window the metrics used: start0, end0, ... [s] (the union of the references')
float64 exposure_time            # the exposure of the MA / MSD, slit / scan speed (the median over the scanning windows) [s]
string plant_id                  # fingerprint of the plant's parameter values (12 hex digits): which plant ran the trial
string served_id                 # the served answer its feedforward was (FeedforwardSignal.served_id), '' for none
