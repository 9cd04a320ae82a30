"""``ros2 bag info BAG`` (``ros2 run tail_ilc_bags info``): the layout of rosbag2
jazzy's format_bag_metadata.cpp (files, size, storage, ROS distro, duration, start and
end in local time, messages, topics with type, count and serialization, services), with
exact integer times and counts from the files' summaries; then this project's lines: the
recorder's received/written/lost counts (metadata.yaml custom_data), the compression,
and an integrity read of every chunk."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import yaml
from mcap.reader import make_reader

from tail_ilc_bags.bag_reader import (
    bag_files,
    file_summary,
    merged_topics,
    read_topics,
    verify,
)

INDENT = " " * 19  # rosbag2: the longest field name ("Topic information: ") less one


def seconds(ns: int) -> str:
    """Integer nanoseconds as seconds with all nine decimals (no float rounding)."""
    sign = "-" if ns < 0 else ""
    return f"{sign}{abs(ns) // 10**9}.{abs(ns) % 10**9:09d}"


def stamp(ns: int) -> str:
    """rosbag2's time point: local time '%b %e %Y %H:%M:%S.nnnnnnnnn (sec.nsec)'."""
    local = time.localtime(ns // 10**9)
    return (time.strftime("%b ", local) + f"{local.tm_mday:2d}" + time.strftime(" %Y %H:%M:%S",
            local) + f".{ns % 10**9:09d} ({seconds(ns)})")


def file_size(n: int) -> str:
    """rosbag2's format_file_size: B without decimals, then KiB..TiB with one."""
    size, units = float(n), ["B", "KiB", "MiB", "GiB", "TiB"]
    index = 0
    while size >= 1024 and index < 4:
        size /= 1024
        index += 1
    return f"{size:.{0 if index == 0 else 1}f} {units[index]}"


def metadata(path: Path) -> dict:
    """metadata.yaml's bag information (empty for a lone .mcap file or none)."""
    meta = path / "metadata.yaml"
    if not path.is_dir() or not meta.exists():
        return {}
    return yaml.safe_load(meta.read_text()).get("rosbag2_bagfile_information") or {}


def compression(file: Path) -> str:
    with open(file, "rb") as stream:
        try:
            summary = make_reader(stream).get_summary()
        except Exception:  # noqa: BLE001 - a killed writer's file has no summary
            return "unknown (no summary: file not closed)"
    kinds = {c.compression or "none" for c in (summary.chunk_indexes if summary else [])}
    return ", ".join(sorted(kinds)) + " (chunks)" if kinds else "none"


def info(path: str) -> str:
    """``ros2 bag info``'s text for a bag, then the project's own lines."""
    files = bag_files(path)
    summaries = [file_summary(f) for f in files]
    topics = merged_topics(summaries)
    meta = metadata(Path(path))
    counted = [s for s in summaries if s.message_count]
    start = min((s.start_ns for s in counted), default=0)
    end = max((s.end_ns for s in counted), default=0)
    topic_lines = [f"Topic: {t.name} | Type: {t.type} | Count: {t.count} | "
                   "Serialization Format: cdr" for t in topics.values()]
    lines = ["", "Files:             " + f"\n{INDENT}".join(f.name for f in files),
             f"Bag size:          {file_size(sum(f.stat().st_size for f in files))}",
             "Storage id:        mcap",
             f"ROS Distro:        {meta.get('ros_distro') or 'unknown'}",
             f"Duration:          {seconds(end - start)}s",
             f"Start:             {stamp(start)}",
             f"End:               {stamp(end)}",
             f"Messages:          {sum(s.message_count for s in summaries)}",
             "Topic information: " + f"\n{INDENT}".join(topic_lines),
             "Service:           0",
             "Service information: ", ""]
    counts = json.loads((meta.get("custom_data") or {}).get("tail_ilc.recorder.counts",
                                                             "{}"))
    for topic, c in counts.items():
        lines.append(f"Recorded:          {topic}: received {c['received']}, written "
                     f"{c['written']}, lost in transport {c['lost']}")
    unrecorded = json.loads((meta.get("custom_data") or {}).get(
        "tail_ilc.recorder.unrecorded", "{}"))
    if unrecorded:
        lines.append(f"Not recorded:      {len(unrecorded)} topic(s) seen: " + "; ".join(
            f"{t} ({why})" for t, why in sorted(unrecorded.items())))
    lines.append(f"Compression:       {compression(files[0])}")
    read = verify(path)  # every chunk decompressed and its CRC checked
    lines.append(f"Integrity:         {read} messages read back, chunk CRCs checked")
    if not all(s.from_summary for s in summaries):
        lines.append("(a file has no summary, its writer was killed: counted record by "
                     "record)")
    return "\n".join(lines)


def topic_names(path: str) -> str:
    """``ros2 bag info -t``: only the topic names."""
    return "\n".join(read_topics(path))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="ros2 bag info", description=__doc__)
    p.add_argument("bag_path", help="Bag to open (directory or .mcap file)")
    p.add_argument("-s", "--storage", default="", choices=["", "mcap"],
                   help="Storage implementation of bag. By default attempts to detect "
                   "automatically.")
    p.add_argument("-t", "--topic-name", action="store_true",
                   help="Only display topic names.")
    args = p.parse_args(argv if argv is not None else sys.argv[1:])
    try:
        print(topic_names(args.bag_path) if args.topic_name else info(args.bag_path))
    except (OSError, ValueError, yaml.YAMLError) as exc:
        print(f"info: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
