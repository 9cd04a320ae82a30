# A feedforward signal for one axis, sample-aligned with the Trajectory it was made for.

std_msgs/Header header   # stamp: when it was computed
string trajectory_id     # id of the Trajectory it belongs to
string axis              # one of x y z rx ry rz
float64 sample_time      # sampling period [s]
float64[] force          # feedforward force [N] (x, y, z) or torque [N m] (rx, ry, rz)
string policy            # what the force is: ilc, mass, a student (basis_ff, nn_ilc, tail_ilc, ...), or a sum such as mass+basis_ff
string served_id         # the feedforward server's id of the answer this signal is ('' for other signals); a sim reports it with the trial it ran
