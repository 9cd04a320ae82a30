# One request the feedforward server (tail_ilc_ff) answered, as published on ~/served
# and recorded in its bag: what was asked, what came out, how long it took (the signal
# itself goes out on ~/feedforward, and into the bag when record_signals is set).
std_msgs/Header header          # stamp: when the answer went out
string trajectory_id            # id of the requested reference
string axis                     # axis of the reference
MotionProfile profile           # the reference's motion profile
uint32 n_samples                # length of the reference [samples]
string policy                   # policy used (after the default was applied)
bool success                    # the service's answer
string message                  # the service's message
float64 compute_time            # wall time spent on the request [s]
float64 novelty                 # distance of the reference from the training class (larger = less alike)
bool in_distribution            # novelty below the threshold fitted on the training set
# Added fields (not in the first interface contract):
string model_version            # which model answered (<model directory>@<refits kept>)
bool plant_warning              # the server's drift warning when it answered
