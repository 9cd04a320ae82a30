# Defaults of `ros2 run trajectory_server server` (override with --ros-args -p name:=value).
"/**":  # every node name: a renamed node (__node:=...) reads this file too
  ros__parameters:
    settling_time: 0.2               # [s] at rest after the move when a request says duration = 0
    default_sample_time: 0.00012     # [s] used when a request says sample_time = 0
    max_samples: 10000000            # cap on the length of one trajectory [samples] (read-only)
    max_signals_per_request: 64      # cap on count when get_set is asked for signals
    min_scan_window: 0.02            # [s] a constant-velocity phase shorter than this is no scanning window
    class_config: ""                 # trajectory class file; "" = config/planar_class.yaml (the paper's: config/trajectory_class.yaml)
    mmpa_config: ""                  # plant params file whose stroke bounds x and y; "" = mmpa_model's config/mmpa.yaml
    publish_setpoints: true          # publish every handed-out trajectory on ~/setpoints
    setpoints_depth: 10              # QoS depth (reliable, volatile) of ~/setpoints
