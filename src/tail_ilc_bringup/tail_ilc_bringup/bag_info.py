"""``ros2 run tail_ilc_bringup info BAG``: what ``ros2 bag info`` shows: files, size,
storage, duration, start and end, messages per topic with types and serialization,
compression."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from mcap.reader import make_reader

from tail_ilc_common.bag_reader import bag_files, file_summary, read_topics, verify


def seconds(ns: int) -> str:
    """Integer nanoseconds as seconds with all nine decimals (no float rounding)."""
    sign = "-" if ns < 0 else ""
    return f"{sign}{abs(ns) // 10**9}.{abs(ns) % 10**9:09d}"


def stamp(ns: int) -> str:
    return time.strftime("%b %d %Y %H:%M:%S", time.gmtime(ns // 10**9)) + \
        f".{ns % 10**9:09d}"


def compression(file: Path) -> str:
    with open(file, "rb") as stream:
        try:
            summary = make_reader(stream).get_summary()
        except Exception:  # noqa: BLE001 - a killed writer's file has no summary
            return "unknown (no summary: file not closed)"
    kinds = {c.compression or "none" for c in (summary.chunk_indexes if summary else [])}
    return ", ".join(sorted(kinds)) + " (chunks)" if kinds else "none"


def info(path: str) -> str:
    """``ros2 bag info``'s view of a bag: exact integer times and counts from the
    files' summaries, every topic (also one with no message)."""
    files = bag_files(path)
    summaries = [file_summary(f) for f in files]
    topics = read_topics(path)
    counted = [s for s in summaries if s.message_count]
    start = min((s.start_ns for s in counted), default=0)
    end = max((s.end_ns for s in counted), default=0)
    size = sum(f.stat().st_size for f in files)
    lines = [f"Files:             {', '.join(f.name for f in files)}",
             f"Bag size:          {size / 2**20:.1f} MiB",
             "Storage id:        mcap",
             f"Duration:          {seconds(end - start)}s",
             f"Start:             {stamp(start)} ({seconds(start)})",
             f"End:               {stamp(end)} ({seconds(end)})",
             f"Messages:          {sum(s.message_count for s in summaries)}",
             f"Compression:       {compression(files[0])}",
             f"Topic information: {len(topics)} topics"]
    for t in sorted(topics.values(), key=lambda t: t.name):
        lines.append(f"  Topic: {t.name} | Type: {t.type} | Count: {t.count} | "
                     "Serialization Format: cdr")
    read = verify(path)  # every chunk decompressed and its CRC checked
    lines.append(f"Integrity:         {read} messages read back, chunk CRCs checked")
    if not all(s.from_summary for s in summaries):
        lines.append("(a file has no summary, its writer was killed: counted record by "
                     "record)")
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
