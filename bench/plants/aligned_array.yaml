# A plant of other terms for bench/tracking.py (and `make demo SIM_PARAMS=...`): a magnet
# array aligned with x and y (fundamentals in x and in y), a 32 mm pitch, a fifth
# harmonic, a cross term in (x + 2 y), Fy -> Fx coupling, the levitation force leaking
# into x and y, another mass error and damping. Only what differs from mmpa_model's
# config/mmpa.yaml.
"/**":
  ros__parameters:
    magnet_pitch: 0.032
    mass_error: -0.04
    damping: [3.5, 5.0, 2.0, 0.02, 0.02, 0.02]
    wrench_error_terms: [
      0.0, 0.0, 1.0, 0.0, 0.005, 0.2,     # Fx -> Fx, x
      0.0, 0.0, 5.0, 0.0, 0.0008, 1.4,    # its fifth harmonic
      0.0, 0.0, 1.0, 2.0, 0.0015, -0.7,   # Fx -> Fx, x + 2 y
      1.0, 1.0, 0.0, 1.0, 0.0045, 2.5,    # Fy -> Fy, y
      1.0, 1.0, 0.0, 3.0, 0.001, 0.1,     # its third harmonic
      0.0, 1.0, 1.0, 1.0, 0.002, 0.9,     # Fy -> Fx
      0.0, 2.0, 1.0, 0.0, 0.0025, -1.9,   # levitation -> Fx
      1.0, 2.0, 1.0, 1.0, 0.002, 0.6,     # levitation -> Fy
      3.0, 0.0, 1.0, 0.0, 0.0004, 0.0]    # Fx -> Tx [m]
