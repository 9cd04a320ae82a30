# A plant of other values for bench/tracking.py (and `make demo SIM_PARAMS=...`): a 21 mm
# magnet pitch whose terms run in directions off x, y and the diagonals and reach the
# 5th harmonic, an array rotated by -1.5 mrad, a 27.3 mm coil grid with its own terms,
# other coil tolerances and seed, a stiffer cable slab pulling from the other side, other
# mode gradients, another mass error and damping. Only what differs from config/mmpa.yaml.
"/**":
  ros__parameters:
    magnet_pitch: 0.021
    mass_error: -0.025
    damping: [3.0, 2.5, 2.0, 0.02, 0.02, 0.02]
    wrench_error_terms: [
      0.0, 0.0, 2.0, 1.0, 0.004, 0.3,     # Fx -> Fx, (2 x + y)
      0.0, 0.0, 1.0, -3.0, 0.002, -1.2,   # Fx -> Fx, (x - 3 y)
      0.0, 0.0, 4.0, 2.0, 0.0008, 2.0,    # its harmonic
      1.0, 1.0, 1.0, 2.0, 0.0035, 0.8,    # Fy -> Fy, (x + 2 y)
      1.0, 1.0, 5.0, 0.0, 0.0007, -0.4,   # Fy -> Fy, 5th harmonic in x
      0.0, 1.0, 2.0, -1.0, 0.0015, 1.1,   # Fy -> Fx
      0.0, 2.0, 1.0, 2.0, 0.0025, -0.9,   # levitation -> Fx
      1.0, 2.0, 3.0, -1.0, 0.002, 0.5,    # levitation -> Fy
      2.0, 2.0, 2.0, 1.0, 0.002, 0.0]     # levitation ripple
    array_offset: [-0.00045, 0.00015]
    array_rotation: -0.0015
    coil_pitch: 0.0273
    coil_error_terms: [
      0.0, 0.0, 1.0, 0.0, 0.002, -0.3,
      1.0, 1.0, 0.0, 1.0, 0.0012, 1.6,
      1.0, 1.0, 0.0, 3.0, 0.0005, 0.2,
      0.0, 2.0, 0.0, 1.0, 0.001, 2.4,
      1.0, 2.0, 1.0, 0.0, 0.0007, -2.0]
    coil_gain_tolerance: 0.004
    coil_position_tolerance: 0.00006
    coil_seed: 4242
    cable_stiffness: [1.8, 0.7]
    cable_neutral: [0.3, -0.32]
    cable_drag: [0.03, 0.06]
    mode_input_gradient: [-0.6, 0.5, 1.1, -0.4]
