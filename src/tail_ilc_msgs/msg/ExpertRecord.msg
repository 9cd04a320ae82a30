# One trajectory learned by the expert (ilc_expert build_dataset): an entry of the expert
# dataset, as recorded on /ilc_expert/dataset. A bag of these is a dataset
# (tail_ilc_common.dataset.load_expert_dataset reads it).
std_msgs/Header header          # stamp: when the trajectory was learned
string dataset                  # the set it belongs to: train | test | all
string mode                     # correction (learned on top of mass feedforward) | total
Trajectory reference            # the reference: id, axis, profile, signals, scanning window
float64[] learned               # the converged ILC signal [N | N m]; in correction mode on top of mass feedforward
float64[] applied               # feedforward applied in the best trial [N | N m]
float64[] error                 # tracking error of the best trial [m | rad]
float64[] feedback              # feedback controller output in the best trial [N | N m]
float64[] peak_error_history    # peak constant-velocity error of every trial [m | rad]
uint32 trials                   # trials run
uint32 best_trial               # index of the best trial (the one kept)
bool converged                  # true: stopped on the tolerance, not on max_trials
float64 certificate             # max over frequency of |Q (1 - J L)| against the true plant (< 1: converges)
float64 q_cutoff_hz             # cutoff of the zero-phase lowpass Q [Hz]
uint32 q_order                  # order of the Butterworth prototype of Q (applied forward and backward)
float64 learning_gain           # gain alpha of the learning filter L = alpha J_hat^-1 [-]
uint32 max_trials               # trial budget of the build
float64 tolerance               # stop when the peak error improves by less than this [m | rad]
string sim                      # the sim node that ran the trials
