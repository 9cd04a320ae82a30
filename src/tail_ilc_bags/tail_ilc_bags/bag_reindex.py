"""``ros2 bag reindex BAG_DIRECTORY``: a bag directory's metadata.yaml made again from its
MCAP files, as rosbag2's reindexer does (a bag whose recorder was killed has none, or
one that no longer lists its files): the files in split order, every channel with its
type, offered QoS, type hash and message count, each file's span; a file without a
summary (its writer was killed) is read record by record, every complete chunk counted.
The files themselves are not changed."""
from __future__ import annotations

import argparse
import re
import struct
import sys
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader

from tail_ilc_bags.bag_reader import CorruptBag, file_summary, merged_topics
from tail_ilc_bags.bag_writer import FileInfo, TopicInfo, bag_metadata, write_metadata


def split_order(file: Path) -> tuple:
    """rosbag2's file order: the split index after the last '_' (name_3.mcap), then the
    name."""
    match = re.search(r"_(\d+)\.mcap$", file.name)
    return (int(match.group(1)) if match else -1, file.name)


def recorded_custom_data(file: Path) -> dict[str, str]:
    """The custom_data of the rosbag2 record a writer leaves in a file it closed ({}
    when there is none: a killed writer's file)."""
    try:
        with open(file, "rb") as stream:
            for record in make_reader(stream).iter_metadata():
                if record.name == "rosbag2":
                    doc = yaml.safe_load(record.metadata.get("serialized_metadata", ""))
                    custom = doc.get("custom_data") if isinstance(doc, dict) else None
                    return {str(k): str(v) for k, v in (custom or {}).items()}
    except (McapError, ValueError, EOFError, struct.error, OSError, yaml.YAMLError):
        pass
    return {}


def reindex(directory: str | Path) -> dict:
    """Write ``directory``/metadata.yaml from its .mcap files; the document written."""
    directory = Path(directory)
    if not directory.is_dir():
        raise FileNotFoundError(f"{directory}: no such bag directory")
    files = sorted(directory.glob("*.mcap"), key=split_order)
    if not files:
        raise FileNotFoundError(f"{directory}: no .mcap file to reindex")
    summaries = [file_summary(f) for f in files]
    topics = [TopicInfo(t.name, t.type, t.qos, t.count, t.hash)
              for t in merged_topics(summaries).values()]
    infos = [FileInfo(f.name, s.start_ns, s.end_ns, s.message_count)
             for f, s in zip(files, summaries, strict=True)]
    custom = next((c for c in map(recorded_custom_data, files) if c), {})
    document = bag_metadata(topics, infos, custom)
    write_metadata(directory, document)
    return document


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="ros2 bag reindex", description="Reconstruct "
                                "metadata file for a bag")
    p.add_argument("bag_directory", help="bag to reindex")
    p.add_argument("-s", "--storage", default="mcap", choices=["mcap"],
                   help="storage identifier to be used for the input bag (here: mcap)")
    p.add_argument("--log-level", default="info", choices=["debug", "info", "warn", "error",
                                                            "fatal"],
                   help="Logging level.")
    args = p.parse_args(argv if argv is not None else sys.argv[1:])
    try:
        doc = reindex(args.bag_directory)["rosbag2_bagfile_information"]
    except (OSError, CorruptBag) as exc:
        print(f"reindex: {exc}", file=sys.stderr)
        return 1
    if args.log_level in ("debug", "info"):
        print(f"[INFO] [rosbag2_cpp]: Reindexed {args.bag_directory}: "
              f"{len(doc['relative_file_paths'])} file(s), {doc['message_count']} messages, "
              f"{len(doc['topics_with_message_count'])} topic(s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
