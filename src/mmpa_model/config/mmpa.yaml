# The moving-magnet planar actuator (MMPA) and its feedback controller: the plant model
# every package designs and simulates from (mmpa_model.parameters.load_parameters), and
# the defaults of `ros2 run mmpa_sim sim` (override with --ros-args -p name:=value; the
# node's own publishing options are in mmpa_sim's config/sim.yaml). No published
# parameter set of the TU/e MMPA exists; these are values typical of precision planar
# stages. DOF order everywhere: x y z rx ry rz (m, rad; N, N m).
"/**":  # every node name: a renamed node (__node:=...) reads this file too
  ros__parameters:
    sample_time: 0.00012            # [s], 8.33 kHz
    delay_samples: 1                # computation delay [samples]
    # --- nominal rigid body (what the engineer knows) ---
    mass: 8.0                       # [kg]
    plate_size: [0.24, 0.24, 0.03]  # mover plate length x width x height [m] -> inertias
    negative_stiffness: [0.0, 0.0, 20000.0, 60.0, 60.0, 0.0]  # [N/m | N m/rad]; > 0 = unstable
    # --- what the true plant has on top (the gap ILC learns) ---
    mass_error: 0.03                # true mass / nominal - 1
    inertia_error: 0.04             # true inertia / nominal - 1
    damping: [2.0, 2.0, 2.0, 0.02, 0.02, 0.02]  # eddy-current damping [N s/m | N m s/rad]
    mode_frequencies: [720.0, 1150.0]            # internal flexible modes [Hz]
    mode_damping: [0.008, 0.005]                 # relative damping [-]
    # Modal participation per mode and DOF: actuation into the mode (input) and the
    # mode seen by the sensors (output); output * input < 0 = non-collocated.
    mode_input: [0.30, 0.15, 0.50, 0.40, 0.40, 0.05,
                 0.10, 0.25, 0.05, 0.05, 0.05, 0.50]
    mode_output: [-0.60, -0.40, -0.80, -0.80, -0.80, -0.10,
                  -0.30, -0.60, -0.10, -0.10, -0.10, -0.80]
    # Position-dependent wrench error: w_true = (I + E(x, y)) w_cmd, w_cmd including the
    # levitation force m g in z (mmpa_model/wrench_error.py). Each term of E, 6 numbers:
    # out_dof, in_dof, n_x, n_y, amplitude, phase: amplitude cos(2 pi (n_x x + n_y y) / pitch
    # + phase) in entry (out, in); DOF 0..5 = x y z rx ry rz; amplitude [-], [m] for a
    # force-to-torque entry; phase [rad]. This set: a Halbach array rotated 45 degrees
    # (fundamentals in x + y and x - y, a third harmonic), Fx -> Fy and Fx -> Tz coupling,
    # and the levitation force leaking into x, y and z (a force at constant velocity).
    magnet_pitch: 0.025             # magnet pitch tau [m]
    commutation_eps: 0.0            # shorthand: gains 1 + eps cos(2 pi x / pitch) on Fx, y twin on Fy [-]
    wrench_error_terms: [
      0.0, 0.0, 1.0,  1.0, 0.004, 0.0,    # Fx -> Fx, (x + y)
      0.0, 0.0, 1.0, -1.0, 0.003, 0.9,    # Fx -> Fx, (x - y)
      0.0, 0.0, 3.0,  3.0, 0.001, 0.4,    # Fx -> Fx, third harmonic of (x + y)
      1.0, 1.0, 1.0,  1.0, 0.003, 1.7,    # Fy -> Fy, (x + y)
      1.0, 1.0, 1.0, -1.0, 0.004, -0.6,   # Fy -> Fy, (x - y)
      1.0, 1.0, 3.0, -3.0, 0.001, 2.2,    # Fy -> Fy, third harmonic of (x - y)
      1.0, 0.0, 1.0, -1.0, 0.002, 1.2,    # Fx -> Fy
      5.0, 0.0, 1.0,  1.0, 0.0005, 0.3,   # Fx -> Tz [m]
      0.0, 2.0, 1.0,  1.0, 0.002, 0.7,    # Fz (levitation) -> Fx
      1.0, 2.0, 1.0, -1.0, 0.002, 2.1,    # Fz (levitation) -> Fy
      2.0, 2.0, 1.0,  1.0, 0.003, 0.0]    # Fz -> Fz (levitation ripple)
    stroke: [-0.25, 0.25, -0.25, 0.25]    # [x_min, x_max, y_min, y_max] [m]; the trajectory server reads it too
    force_to_torque_lever: 0.0005   # Fx -> Ty and Fy -> -Tx lever arm [m]
    noise_rms: [3.0e-10, 3.0e-10, 3.0e-10, 2.0e-9, 2.0e-9, 2.0e-9]  # sensor noise [m | rad]
    seed: 1                         # noise seed: trial n of a node uses (seed, node name, n)
    # --- feedback: rigid-body decoupling + PID with 2nd-order lowpass per DOF ---
    crossover: [100.0, 100.0, 80.0, 80.0, 80.0, 80.0]  # target bandwidth [Hz]
    integrator_ratio: 10.0          # crossover / integrator corner [-]
    derivative_ratio: 3.0           # crossover / derivative (lead) corner [-]
    lowpass_ratio: 5.0              # lowpass corner / crossover [-]
    lowpass_damping: 0.5            # lowpass relative damping [-]
    notch: false                    # notches at notch_frequencies in every DOF's controller
    notch_frequencies: [720.0]      # [Hz] the flexible modes to notch (from an FRF measurement)
    notch_depth: 0.1                # |N| at the notch frequency [-] (0.1 = -20 dB)
    notch_width: 0.2                # relative damping of the notch's poles [-] (its width)
    # --- the trial simulator's limits ---
    divergence_limit: 0.001         # a trial whose |error| exceeds this is stopped [m | rad]
    max_samples: 200000             # cap on the samples of one trial
    compute_threads: 1              # threads of the trial kernel and BLAS in the node; 1 leaves
                                    # the other cores to the graph (0 = library default)
