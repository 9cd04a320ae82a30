"""``--qos-profile-overrides-path FILE`` of ``ros2 bag play`` and ``ros2 bag record``: a
YAML mapping of topic -> QoS profile, read as ros2bag (jazzy) reads it
(``convert_yaml_to_qos_profile``): history, reliability, durability and liveliness by
their short names, depth (10 when not given) and avoid_ros_namespace_conventions as
values, deadline,
lifespan and liveliness_lease_duration as {sec, nsec}; any other key, a negative value
or a duration without both fields is refused naming it."""
from __future__ import annotations

from pathlib import Path

import yaml
from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

POLICIES = {"history": HistoryPolicy, "reliability": ReliabilityPolicy,
            "durability": DurabilityPolicy, "liveliness": LivelinessPolicy}
DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")
VALUES = ("depth", "avoid_ros_namespace_conventions")


def _duration(value) -> Duration:
    if not value:
        return Duration()
    try:
        out = Duration(seconds=value["sec"], nanoseconds=value["nsec"])
    except (KeyError, TypeError):
        raise ValueError("Time overrides must include both seconds (sec) and nanoseconds "
                         "(nsec).") from None
    if out < Duration(seconds=0):
        raise ValueError("Time duration may not be a negative value.")
    return out


def qos_profile(values: dict) -> QoSProfile:
    """One topic's profile (rosbag2's interpret_dict_as_qos_profile)."""
    if not isinstance(values, dict):
        raise ValueError(f"a QoS profile is a mapping of policies, not {values!r}")
    kwargs = {}
    for key, value in values.items():
        if key in DURATIONS:
            kwargs[key] = _duration(value)
        elif key in POLICIES:
            try:
                kwargs[key] = POLICIES[key].get_from_short_key(str(value))
            except KeyError:
                raise ValueError(f"`{key}`: {value!r} is not one of "
                                 f"{', '.join(POLICIES[key].short_keys())}") from None
        elif key in VALUES:
            if value < 0:
                raise ValueError(f"`{key}` may not be a negative value.")
            kwargs[key] = value
        else:
            raise ValueError(f"Unexpected key `{key}` for QoS profile.")
    return QoSProfile(**{"depth": 10, **kwargs})   # (rclpy needs a depth: 10 unless given)


def read_overrides(path: str | Path | None) -> dict[str, QoSProfile]:
    """topic -> QoSProfile of the file (none without one); ValueError naming the file."""
    if not path:
        return {}
    try:
        doc = yaml.safe_load(Path(path).read_text()) or {}
        if not isinstance(doc, dict):
            raise ValueError("not a mapping of topic -> QoS profile")
        return {str(topic): qos_profile(values) for topic, values in doc.items()}
    except (OSError, yaml.YAMLError, ValueError) as exc:
        raise ValueError(f"--qos-profile-overrides-path {path}: {exc}") from exc
