# The five parameters of a 4th-order (snap-limited) point-to-point motion profile
# (Lambrechts, Boerlage, Steinbuch, Control Engineering Practice 13 (2005) 145-157).
# Units follow the axis (REP-103): metres for x, y, z; radians for rx, ry, rz.

float64 displacement      # signed move distance, != 0 [m | rad]
float64 max_velocity      # bound on |velocity|, > 0 [m/s | rad/s]
float64 max_acceleration  # bound on |acceleration|, > 0 [m/s^2 | rad/s^2]
float64 max_jerk          # bound on |jerk|, > 0 [m/s^3 | rad/s^3]
float64 max_snap          # bound on |snap| (4th derivative), > 0 [m/s^4 | rad/s^4]
