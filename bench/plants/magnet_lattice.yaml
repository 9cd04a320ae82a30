# The plant of one magnet lattice: mmpa_model's config/mmpa.yaml without what a real
# MMPA has beyond it (the array aligned, no coil-grid terms, perfect coils, no cable
# slab, the modes' input the same over the stroke). For bench/tracking.py and `make demo
# SIM_PARAMS=bench/plants/magnet_lattice.yaml`. Only what differs from config/mmpa.yaml.
"/**":
  ros__parameters:
    array_offset: [0.0, 0.0]
    array_rotation: 0.0
    coil_error_terms: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    coil_gain_tolerance: 0.0
    coil_position_tolerance: 0.0
    cable_stiffness: [0.0, 0.0]
    cable_drag: [0.0, 0.0]
    mode_input_gradient: [0.0, 0.0, 0.0, 0.0]
