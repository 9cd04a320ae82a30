# The moving-magnet planar actuator (MMPA) and its feedback controller: the plant model
# every package designs and simulates from (mmpa_model.parameters.load_parameters), and
# the defaults of `ros2 run mmpa_sim sim` (override with --ros-args -p name:=value; the
# node's own options are in mmpa_sim's config/sim.yaml). No published
# parameter set of the TU/e MMPA exists; these are values typical of precision planar
# stages. DOF order everywhere: x y z rx ry rz (m, rad; N, N m).
# Generated from the declarations in mmpa_model/parameters.py by `make config`: edit
# them there, not this file.
"/**":
  ros__parameters:
    # sample_time: sample time Ts (8.33 kHz) [s]; in (0, 0.1) s
    sample_time: 0.00012
    # delay_samples: computation delay [samples]; an integer in 0..10
    delay_samples: 1
    # --- nominal rigid body (what the engineer knows) ---
    # mass: nominal mover mass [kg]; > 0 kg
    mass: 8.0
    # plate_size: mover plate length, width, height (the inertias) [m]; 3 sizes > 0 m
    plate_size: [0.24, 0.24, 0.03]
    # negative_stiffness: levitation negative stiffness per DOF (> 0 = unstable) [N/m
    #   | N m/rad]; 6 finite values
    negative_stiffness: [0.0, 0.0, 20000.0, 60.0, 60.0, 0.0]
    # --- what the true plant has on top (the gap ILC learns) ---
    # mass_error: true mass / nominal - 1; in (-0.5, 0.5)
    mass_error: 0.03
    # inertia_error: true inertia / nominal - 1; in (-0.5, 0.5)
    inertia_error: 0.04
    # damping: viscous (eddy-current) damping per DOF [N s/m | N m s/rad]; 6 finite
    #   values >= 0
    damping: [2.0, 2.0, 2.0, 0.02, 0.02, 0.02]
    # mode_frequencies: internal flexible-mode frequencies [Hz]; in (0, Nyquist) Hz
    mode_frequencies: [720.0, 1150.0]
    # mode_damping: flexible-mode relative damping; one value in (0, 1) per mode
    mode_damping: [0.008, 0.005]
    # mode_input: modal participation of the actuation, 6 per mode (output * input <
    #   0: non-collocated); 6 values per mode
    mode_input: [
      0.3, 0.15, 0.5, 0.4, 0.4, 0.05,
      0.1, 0.25, 0.05, 0.05, 0.05, 0.5]
    # mode_output: modal participation in the sensors, 6 per mode; 6 values per mode
    mode_output: [
      -0.6, -0.4, -0.8, -0.8, -0.8, -0.1,
      -0.3, -0.6, -0.1, -0.1, -0.1, -0.8]
    # mode_input_gradient: change of each mode's modal input over the stroke: mode j's
    #   input is mode_input_j (1 + g_jx x + g_jy y) (the force acts where the active
    #   coils are); g_x, g_y per mode [1/m]; 2 values per mode, |g| <= 10 1/m
    mode_input_gradient: [
      0.8, 0.3,
      -0.5, 0.9]
    # --- position-dependent wrench error: w_true = (I + E(x, y)) w_cmd, w_cmd
    # including the levitation force m g in z (wrench_error.py) ---
    # magnet_pitch: magnet pitch tau of the wrench error [m]; > 0 m
    magnet_pitch: 0.025
    # commutation_eps: shorthand for two wrench-error terms: force gains 1 + eps cos(2
    #   pi x / pitch) on Fx, its y twin on Fy; in [0, 0.2)
    commutation_eps: 0.0
    # wrench_error_terms: the terms of E(x, y), 6 numbers each: out_dof, in_dof, n_x,
    #   n_y, amplitude, phase: amplitude cos(2 pi (n_x x + n_y y) / pitch + phase) in
    #   entry (out, in); DOF 0..5 = x y z rx ry rz; amplitude [-], [m] for a
    #   force-to-torque entry; phase [rad]. The default: a Halbach array rotated 45
    #   degrees (fundamentals in x + y and x - y, a third harmonic), Fx -> Fy and Fx
    #   -> Tz coupling, and the levitation force leaking into x, y and z; 6 numbers
    #   per term, |E| small (parse_terms names a bad term)
    wrench_error_terms: [
      0.0, 0.0, 1.0, 1.0, 0.004, 0.0,
      0.0, 0.0, 1.0, -1.0, 0.003, 0.9,
      0.0, 0.0, 3.0, 3.0, 0.001, 0.4,
      1.0, 1.0, 1.0, 1.0, 0.003, 1.7,
      1.0, 1.0, 1.0, -1.0, 0.004, -0.6,
      1.0, 1.0, 3.0, -3.0, 0.001, 2.2,
      1.0, 0.0, 1.0, -1.0, 0.002, 1.2,
      5.0, 0.0, 1.0, 1.0, 0.0005, 0.3,
      0.0, 2.0, 1.0, 1.0, 0.002, 0.7,
      1.0, 2.0, 1.0, -1.0, 0.002, 2.1,
      2.0, 2.0, 1.0, 1.0, 0.003, 0.0]
    # array_offset: offset of the magnet array from the frame the commutation assumes:
    #   its terms are evaluated at R(-theta) (q - offset) [m]; x, y within +-0.1 m
    array_offset: [0.0003, -0.0002]
    # array_rotation: rotation theta of the magnet array against that frame: its
    #   terms' wavevectors turn by theta, and so does the force it exerts (F =
    #   R(theta) F_cmd) [rad]; |.| <= 0.1 rad
    array_rotation: 0.001
    # --- the stator's coils (coil_array.py): their grid's commutation error, their
    # own gains and placements ---
    # coil_pitch: pitch of the stator's coil grid (not a multiple of the magnet
    #   pitch); the coils under the plate carry the wrench, each fading in over two
    #   pitches (coil_array.py) [m]; >= 0.002 m, below the plate's sides, at most
    #   40000 coils under the stroke
    coil_pitch: 0.03
    # coil_error_terms: the commutation error of the coil grid: terms of E in the form
    #   of wrench_error_terms (out_dof, in_dof, n_x, n_y, amplitude, phase), with the
    #   coil pitch for tau, in the stator's frame; 6 numbers per term, |E| small
    #   (parse_terms names a bad term)
    coil_error_terms: [
      0.0, 0.0, 1.0, 0.0, 0.0015, 0.4,
      0.0, 0.0, 2.0, 0.0, 0.0006, -1.1,
      1.0, 1.0, 0.0, 1.0, 0.0015, 2.0,
      1.0, 1.0, 1.0, 1.0, 0.0004, 0.3,
      0.0, 2.0, 1.0, 0.0, 0.0008, 1.3,
      1.0, 2.0, 0.0, 1.0, 0.0008, -0.5,
      2.0, 2.0, 1.0, 1.0, 0.001, 0.8]
    # coil_gain_tolerance: standard deviation of each coil's gain error g_ij; in [0,
    #   0.05]
    coil_gain_tolerance: 0.003
    # coil_position_tolerance: standard deviation of each coil's placement error (x
    #   and y) [m]; in [0, 0.001] m
    coil_position_tolerance: 2.0e-05
    # coil_seed: the coils' errors: coil (i, j) draws from (coil_seed, i, j); in
    #   0..2^32-1
    coil_seed: 7
    # --- the cable slab (cable_slab.py): F = -k (q - n) - d tanh(v / v_d) ---
    # cable_stiffness: the cable slab's stiffness toward its neutral point, x y [N/m];
    #   2 values in [0, 1000] N/m
    cable_stiffness: [1.0, 1.5]
    # cable_neutral: where the slab pulls no force, x y [m]; x, y within +-10 m
    cable_neutral: [-0.35, 0.05]
    # cable_drag: the slab's drag against the motion, x y [N]; 2 values in [0, 100] N
    cable_drag: [0.05, 0.04]
    # cable_drag_velocity: speed over which the drag turns round (tanh) [m/s]; in
    #   [1e-5, 1] m/s
    cable_drag_velocity: 0.005
    # stroke: x_min, x_max, y_min, y_max: references outside are refused; the
    #   trajectory server reads it too [m]; [x_min, x_max, y_min, y_max] with min <
    #   max, within +-10 m
    stroke: [-0.25, 0.25, -0.25, 0.25]
    # force_to_torque_lever: Fx -> Ty and Fy -> -Tx lever arm [m]; |.| < 0.1 m
    force_to_torque_lever: 0.0005
    # noise_rms: sensor noise rms per DOF [m | rad]; 6 finite values >= 0
    noise_rms: [3.0e-10, 3.0e-10, 3.0e-10, 2.0e-09, 2.0e-09, 2.0e-09]
    # seed: noise seed: trial n of a node uses (seed, node name, n); in 0..2^62
    seed: 1
    # --- feedback: rigid-body decoupling + PID with 2nd-order lowpass per DOF ---
    # crossover: feedback bandwidth per DOF [Hz]; > 0 and < 0.2 / sample_time Hz
    crossover: [100.0, 100.0, 80.0, 80.0, 80.0, 80.0]
    # integrator_ratio: crossover / integrator corner; > 1
    integrator_ratio: 10.0
    # derivative_ratio: crossover / derivative (lead) corner; > 1
    derivative_ratio: 3.0
    # lowpass_ratio: lowpass corner / crossover; > 1
    lowpass_ratio: 5.0
    # lowpass_damping: lowpass relative damping; in (0, 2)
    lowpass_damping: 0.5
    # notch: notches at notch_frequencies in every DOF's controller; true or false
    notch: false
    # notch_frequencies: the flexible modes to notch (from an FRF measurement) [Hz];
    #   one or more frequencies in (0, Nyquist) Hz
    notch_frequencies: [720.0]
    # notch_depth: |N| at the notch frequency (0.1 = -20 dB); in [0, 1)
    notch_depth: 0.1
    # notch_width: relative damping of the notch's poles (its width); in (0, 2)
    notch_width: 0.2
    # --- the trial simulator's limits ---
    # divergence_limit: |error| that stops a trial as diverged [m | rad]; > 0
    divergence_limit: 0.001
    # max_samples: cap on the samples of one trial; in 2..1e8 (safety limit)
    max_samples: 200000
