"""The drawn sets of a planar class, kept on disk between starts.

Drawing checks every task by sampling it (about 3 s for the default class's 2100
tasks); the draw depends only on the class file, the stroke and the code that draws
and samples, so the sets are written once as JSON under the cache directory
(``$TAIL_ILC_CACHE``, else ``$XDG_CACHE_HOME/tail_ilc``, else ``~/.cache/tail_ilc``)
named by a sha256 of those three, and read back on the next start. A cache file that
cannot be read or written is ignored (the sets are drawn); nothing else depends on it.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

from tail_ilc_core.trajectory import MotionProfile

CODE = ("planar_class.py", "generate.py", "fourth_order.py")  # what the draw depends on


def cache_dir() -> Path:
    root = os.environ.get("TAIL_ILC_CACHE")
    if root:
        return Path(root)
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "tail_ilc"


def class_key(config: dict, stroke) -> str:
    """sha256 of the class's configuration, the stroke and the drawing code."""
    digest = hashlib.sha256(json.dumps([config, list(map(float, stroke))], sort_keys=True,
                                       default=str).encode())
    here = Path(__file__).resolve().parent
    for name in CODE:
        digest.update((here / name).read_bytes())
    return digest.hexdigest()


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
    path = cache_dir() / f"planar_class-{key}.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return {name: [member_from_json(m, member_type, plan_type) for m in members]
                for name, members in data.items()}
    except (OSError, ValueError, KeyError, TypeError):
        return None


def save_sets(key: str, sets: dict[str, list]) -> None:
    """Write the sets of ``key`` (whole, by a rename); failures are ignored."""
    directory = cache_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=directory, suffix=".tmp", delete=False,
                                         encoding="utf-8") as stream:
            json.dump({name: [member_to_json(m) for m in members]
                       for name, members in sets.items()}, stream)
        os.replace(stream.name, directory / f"planar_class-{key}.json")
    except OSError:
        pass
