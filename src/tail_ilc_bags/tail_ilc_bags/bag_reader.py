"""Reading rosbag2 MCAP bags (a bag directory, or a bare .mcap file, by any writer):
the files, the topics with their types and offered QoS, and the serialized messages in
time order. A file without a summary (its writer was killed) is read record by record:
every complete chunk is recovered."""
from __future__ import annotations

import heapq
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap.stream_reader import CRCValidationError
from zstandard import ZstdError


@dataclass
class BagMessage:
    topic: str
    type: str
    data: bytes
    log_time_ns: int


@dataclass
class BagTopic:
    name: str
    type: str
    qos: list[dict]
    count: int
    hash: str = ""          # the channel's topic_type_hash (RIHS01), when it has one


MAGIC = b"\x89MCAP0\r\n"


class CorruptBag(ValueError):
    """A file that is not MCAP, a chunk whose CRC or compression is broken, a
    metadata.yaml that is not rosbag2's: the message says which file and where."""


def bag_files(path: str | Path) -> list[Path]:
    """The .mcap files of a bag directory (metadata.yaml order) or the file itself;
    metadata.yaml must list each .mcap file of the directory once, and nothing else
    (CorruptBag naming what does not match)."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no such bag directory or file")
    meta = path / "metadata.yaml"
    if meta.exists():
        try:
            info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
            names = [str(p) for p in info["relative_file_paths"]]
        except (yaml.YAMLError, TypeError, KeyError) as exc:
            raise CorruptBag(f"{meta}: not rosbag2 metadata (no rosbag2_bagfile_information."
                             f"relative_file_paths: {exc!r})") from exc
        root = path.resolve()
        files = []
        for name in names:
            file = (path / name).resolve()
            if Path(name).is_absolute() or not file.is_relative_to(root):
                raise CorruptBag(f"{meta}: relative_file_paths entry {name!r} is outside "
                                 "the bag directory")
            if file in {f.resolve() for f in files}:
                raise CorruptBag(f"{meta}: relative_file_paths lists {name!r} twice")
            if not file.is_file():
                raise CorruptBag(f"{meta}: relative_file_paths lists {name!r}, which is not "
                                 "in the bag directory")
            files.append(path / name)
        unlisted = sorted(f.name for f in path.glob("*.mcap")
                          if f.resolve() not in {g.resolve() for g in files})
        if not files or unlisted:
            raise CorruptBag(f"{meta}: relative_file_paths lists {len(files)} files; not "
                             f"listed: {', '.join(unlisted) or 'none'} (metadata.yaml does "
                             "not describe this bag)")
        return files
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"{path}: no .mcap file and no metadata.yaml")
    return files


def check_magic(file: Path) -> None:
    """CorruptBag unless the file starts with the MCAP magic."""
    with open(file, "rb") as stream:
        head = stream.read(len(MAGIC))
    if head != MAGIC:
        raise CorruptBag(f"{file}: not an MCAP file (it starts with {head[:8]!r})")


def _corrupt(file: Path, exc: Exception) -> CorruptBag:
    record = getattr(exc, "record", None)
    where = ""
    if record is not None and hasattr(record, "message_start_time"):
        where = (f" in the chunk of messages logged {record.message_start_time} to "
                 f"{record.message_end_time} ns ({record.uncompressed_size} bytes)")
    return CorruptBag(f"{file}: corrupt data{where}: {exc}")


def _records(file: Path) -> Iterator[tuple]:
    """(schema, channel, message) of one file, chunk CRCs checked where the file has
    them; streamed record by record when there is no summary (a killed writer's file:
    every complete chunk, then the cut end). CorruptBag for broken data."""
    check_magic(file)
    with open(file, "rb") as stream:
        reader = make_reader(stream, validate_crcs=True)
        try:
            summary = reader.get_summary()
        except (McapError, ValueError, EOFError, struct.error, OSError):
            summary = None  # no (readable) summary: stream it
        if summary is not None:
            try:
                yield from reader.iter_messages(log_time_order=True)
            except (CRCValidationError, McapError, ValueError, ZstdError, EOFError,
                    struct.error) as exc:
                raise _corrupt(file, exc) from exc
            return
    with open(file, "rb") as stream:
        reader = NonSeekingReader(stream, validate_crcs=True)
        try:
            yield from reader.iter_messages(log_time_order=False)
        except (CRCValidationError, ZstdError) as exc:
            raise _corrupt(file, exc) from exc
        except (McapError, ValueError, EOFError, struct.error):
            return  # the cut end of a killed writer's file


def _qos(channel) -> list[dict]:
    text = channel.metadata.get("offered_qos_profiles", "")
    try:
        value = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        value = []
    return value if isinstance(value, list) else []


def read_messages(path: str | Path, topics: set[str] | None = None) -> Iterator[BagMessage]:
    """Every message of the bag in log-time order (files merged)."""
    def one(file):
        for schema, channel, message in _records(file):
            if topics is None or channel.topic in topics:
                yield (message.log_time, channel.topic, schema.name if schema else "",
                       message.data)
    for t, topic, type_name, data in heapq.merge(*(one(f) for f in bag_files(path)),
                                                  key=lambda r: r[0]):
        yield BagMessage(topic, type_name, data, t)


@dataclass
class FileSummary:
    """What a file's summary says (or, without one, a scan of its records finds)."""

    topics: dict[str, BagTopic]      # every channel, also those with no message
    message_count: int
    start_ns: int                    # first message's log time (0 if none)
    end_ns: int                      # last message's log time
    from_summary: bool


def file_summary(file: Path) -> FileSummary:
    """The channels, message counts and time span of one MCAP file, exact integers:
    from its summary (statistics, channels, schemas) when it has one, by reading every
    record otherwise (a killed writer's file)."""
    check_magic(file)
    with open(file, "rb") as stream:
        try:
            summary = make_reader(stream).get_summary()
        except (McapError, ValueError, EOFError, struct.error, OSError):
            summary = None
    if summary is not None and summary.statistics is not None:
        stats = summary.statistics
        topics = {}
        for cid, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            topics[channel.topic] = BagTopic(channel.topic, schema.name if schema else "",
                                             _qos(channel),
                                             int(stats.channel_message_counts.get(cid, 0)),
                                             channel.metadata.get("topic_type_hash", ""))
        count = int(stats.message_count)
        return FileSummary(topics, count, int(stats.message_start_time) if count else 0,
                           int(stats.message_end_time) if count else 0, True)
    topics, times = {}, []
    for schema, channel, message in _records(file):
        topic = topics.get(channel.topic)
        if topic is None:
            topic = topics[channel.topic] = BagTopic(
                channel.topic, schema.name if schema else "", _qos(channel), 0,
                channel.metadata.get("topic_type_hash", ""))
        topic.count += 1
        times.append(int(message.log_time))
    return FileSummary(topics, len(times), min(times, default=0), max(times, default=0),
                       False)


def read_topics(path: str | Path) -> dict[str, BagTopic]:
    """Topics of the bag with type, offered QoS and message count (from the files'
    summaries; every channel, also one without messages)."""
    return merged_topics([file_summary(file) for file in bag_files(path)])


def merged_topics(summaries: list[FileSummary]) -> dict[str, BagTopic]:
    """The topics of a bag's files (their summaries), counts summed over the files."""
    out: dict[str, BagTopic] = {}
    for summary in summaries:
        for name, t in summary.topics.items():
            if name in out:
                out[name].count += t.count
            else:
                out[name] = BagTopic(t.name, t.type, t.qos, t.count, t.hash)
    return out


def verify(path: str | Path) -> int:
    """Read every message of the bag with the chunks' CRCs checked; the number read
    (CorruptBag naming the file and the chunk otherwise)."""
    return sum(1 for file in bag_files(path) for _ in _records(file))
