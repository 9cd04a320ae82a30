# Defaults of `ros2 run trajectory_server server` (override with --ros-args -p name:=value).
# Generated from the declarations in trajectory_server/server_settings.py by `make config`:
# edit them there, not this file.
"/**":
  ros__parameters:
    # settling_time: at rest after the move when a request says duration = 0 (the
    #   shortest trajectory that holds the move) [s]; in [0, 3600]
    settling_time: 0.2
    # default_sample_time: used when a request says sample_time = 0 [s]; in [1e-07, 1]
    default_sample_time: 0.00012
    # max_samples: cap on the length of one trajectory [samples]; in [2, 1e+09]
    #   (read-only)
    max_samples: 10000000
    # max_signals_per_request: cap on count when get_set is asked for signals (a
    #   memory bound); in [1, 10000] (read-only)
    max_signals_per_request: 64
    # min_scan_window: a constant-velocity phase shorter than this is no scanning
    #   window [s]; in [0, 3600]
    min_scan_window: 0.02
    # class_config: trajectory class file; '' = config/planar_class.yaml (the paper's:
    #   config/trajectory_class.yaml) (read-only)
    class_config: ''
    # mmpa_config: plant params file whose stroke bounds x and y; '' = mmpa_model's
    #   config/mmpa.yaml (read-only)
    mmpa_config: ''
    # publish_setpoints: publish every handed-out trajectory on ~/setpoints
    publish_setpoints: true
    # setpoints_depth: QoS depth of ~/setpoints (reliable, volatile); in [1, 1000]
    #   (read-only)
    setpoints_depth: 10
