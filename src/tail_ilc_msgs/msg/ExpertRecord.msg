# One task learned by the expert (ilc_expert build_dataset): an entry of the expert
# dataset, as recorded on /ilc_expert/dataset. A task is every axis of one trial (the
# moving ones and the held ones), learned at once. A bag of these is a dataset
# (expert_dataset.loader.load_expert_dataset reads it).
std_msgs/Header header          # stamp: when the task was learned
string dataset                  # the set it belongs to: train | test | all | an evaluation set
string mode                     # correction (learned on top of mass feedforward) | total
string id                       # the task's id (its references share it)
Trajectory[] references         # every axis of the trial: signals, profile, scanning windows
AxisRecord[] axes               # what was learned on each axis, in the order of references
float64[] peak_error_history    # peak error in the scanning windows over every axis, every trial [m | rad]
uint32 trials                   # trials run
uint32 best_trial               # index of the best trial (the one kept)
bool converged                  # true: stopped on the tolerance, not on max_trials
float64 q_cutoff_hz             # cutoff of the zero-phase lowpass Q [Hz]
uint32 q_order                  # order of the Butterworth prototype of Q (applied forward and backward)
float64 learning_gain           # gain alpha of the learning filter L = alpha J_hat^-1 [-]
uint32 max_trials               # trial budget of the build
float64 tolerance               # stop when the peak error improves by less than this [m | rad]
string sim                      # the sim node that ran the trials
string provenance               # how it was learned, a JSON object: source, time, plant_id, design_model, trials, ...
