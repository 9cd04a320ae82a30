"""The drawn sets of a planar class, kept on disk between starts.

Drawing checks every candidate task's timing and rest positions (about 0.7 s for the
default class); the draw depends only on the class file, the stroke and the code that draws
and samples, so the sets are written once as JSON to the project's disk cache
(``tail_ilc_core.disk_cache``) named by a sha256 of those three, and read back on the
next start.
"""
from __future__ import annotations

from pathlib import Path

from tail_ilc_core.disk_cache import cache_key, read_cached, write_cached
from tail_ilc_core.trajectory import MotionProfile

CODE = ("planar_class.py", "generate.py", "fourth_order.py")  # what the draw depends on


def class_key(config: dict, stroke) -> str:
    """sha256 of the class's configuration, the stroke and the drawing code."""
    here = Path(__file__).resolve().parent
    return cache_key([config, list(map(float, stroke))], [here / name for name in CODE])


def member_to_json(member) -> dict:
    return {"id": member.id, "kind": member.kind, "duration": member.duration,
            "axes": {name: {"start_position": p.start_position, "start_time": p.start_time,
                            "moves": [m.as_tuple() for m in p.moves],
                            "dwell_times": list(p.dwell_times), "scanning": p.scanning}
                     for name, p in member.axes.items()}}


def member_from_json(data: dict, member_type, plan_type):
    return member_type(str(data["id"]), str(data["kind"]), float(data["duration"]), {
        name: plan_type(float(p["start_position"]), float(p["start_time"]),
                        tuple(MotionProfile(*map(float, m)) for m in p["moves"]),
                        tuple(map(float, p["dwell_times"])), bool(p["scanning"]))
        for name, p in data["axes"].items()})


def load_sets(key: str, member_type, plan_type) -> dict[str, list] | None:
    """The cached sets of ``key``, or None (none cached, or unreadable)."""
    data = read_cached(f"planar_class-{key}.json")
    try:
        return {name: [member_from_json(m, member_type, plan_type) for m in members]
                for name, members in data.items()}
    except (AttributeError, ValueError, KeyError, TypeError):  # None, or not the sets
        return None


def save_sets(key: str, sets: dict[str, list]) -> None:
    """Write the sets of ``key`` (whole, by a rename); failures are ignored."""
    write_cached(f"planar_class-{key}.json", {
        name: [member_to_json(m) for m in members] for name, members in sets.items()})
