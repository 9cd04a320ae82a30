"""The trajectory server's parameters, declared once (``config/server.yaml`` is
generated from these declarations by ``make config``; the node declares its ROS
parameters from them with ``tail_ilc_common.params.specs_from``)."""
from __future__ import annotations

from dataclasses import dataclass

from tail_ilc_core.declared import declare

HEADER = """\
Defaults of `ros2 run trajectory_server server` (override with --ros-args -p name:=value).
Generated from the declarations in trajectory_server/server_settings.py by `make config`:
edit them there, not this file."""


@dataclass(frozen=True)
class ServerSettings:
    """What ``ros2 run trajectory_server server`` reads (server_node.py)."""

    settling_time: float = declare(0.2, "at rest after the move when a request says "
                                   "duration = 0 (the shortest trajectory that holds the "
                                   "move)", "s", ros_range=(0.0, 3600.0))
    default_sample_time: float = declare(0.00012, "used when a request says sample_time = 0",
                                         "s", ros_range=(1e-7, 1.0))
    max_samples: int = declare(10_000_000, "cap on the length of one trajectory", "samples",
                               ros_range=(2, 10**9), read_only=True)
    max_signals_per_request: int = declare(64, "cap on count when get_set is asked for "
                                           "signals (a memory bound)", ros_range=(1, 10000),
                                           read_only=True)
    min_scan_window: float = declare(0.02, "a constant-velocity phase shorter than this is "
                                     "no scanning window", "s", ros_range=(0.0, 3600.0))
    class_config: str = declare("", "trajectory class file; '' = config/planar_class.yaml "
                                "(the paper's: config/trajectory_class.yaml)", read_only=True)
    mmpa_config: str = declare("", "plant params file whose stroke bounds x and y; '' = "
                               "mmpa_model's config/mmpa.yaml", read_only=True)
    publish_setpoints: bool = declare(True, "publish every handed-out trajectory on "
                                      "~/setpoints")
    setpoints_depth: int = declare(10, "QoS depth of ~/setpoints (reliable, volatile)",
                                   ros_range=(1, 1000), read_only=True)

