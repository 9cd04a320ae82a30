"""``ros2 run tail_ilc_bringup info BAG``: what ``ros2 bag info`` shows: files, size,
storage, duration, start and end, messages per topic with types and serialization,
compression."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from mcap.reader import make_reader

from tail_ilc_common.bag_reader import bag_files, read_messages, read_topics


def stamp(ns: int) -> str:
    return time.strftime("%b %d %Y %H:%M:%S", time.gmtime(ns / 1e9)) + f".{ns % 10**9:09d}"


def compression(file: Path) -> str:
    with open(file, "rb") as stream:
        try:
            summary = make_reader(stream).get_summary()
        except Exception:  # noqa: BLE001 - a killed writer's file has no summary
            return "unknown (no summary: file not closed)"
    kinds = {c.compression or "none" for c in (summary.chunk_indexes if summary else [])}
    return ", ".join(sorted(kinds)) + " (chunks)" if kinds else "none"


def info(path: str) -> str:
    files = bag_files(path)
    topics = read_topics(path)
    times = [m.log_time_ns for m in read_messages(path)]
    start, end = (min(times), max(times)) if times else (0, 0)
    size = sum(f.stat().st_size for f in files)
    lines = [f"Files:             {', '.join(f.name for f in files)}",
             f"Bag size:          {size / 2**20:.1f} MiB",
             "Storage id:        mcap",
             f"Duration:          {(end - start) / 1e9:.6f}s",
             f"Start:             {stamp(start)} ({start / 1e9:.9f})",
             f"End:               {stamp(end)} ({end / 1e9:.9f})",
             f"Messages:          {len(times)}",
             f"Compression:       {compression(files[0])}",
             "Topic information:"]
    for t in sorted(topics.values(), key=lambda t: t.name):
        lines.append(f"  Topic: {t.name} | Type: {t.type} | Count: {t.count} | "
                     "Serialization Format: cdr")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="ros2 run tail_ilc_bringup info", description=__doc__)
    p.add_argument("bag", help="bag directory or .mcap file")
    args = p.parse_args(argv if argv is not None else sys.argv[1:])
    try:
        print(info(args.bag))
    except (OSError, ValueError) as exc:
        print(f"info: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
