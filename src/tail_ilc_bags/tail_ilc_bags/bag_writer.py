"""rosbag2-compatible bags without rosbag2: a bag directory ``<dir>/<name>_<i>.mcap`` plus
``metadata.yaml`` (version 9), written with the ``mcap`` library.

MCAP ros2 profile: ``cdr`` messages, ``ros2msg`` schemas with every nested definition,
channel metadata ``offered_qos_profiles`` (YAML) and ``topic_type_hash`` (RIHS01), the
``rosbag2`` metadata record (``serialized_metadata``) inside every file, zstd chunk
compression, and a summary with statistics and chunk indexes. Chunks are written as they
fill and at least every ``flush_period`` seconds, so a writer killed with SIGKILL leaves
a file whose complete chunks a reader recovers. Files are split at ``max_file_bytes``.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer

from tail_ilc_bags.ros2msg import message_definition, type_hash

INFINITE_NS = 9223372036854775807   # RMW_DURATION_INFINITE


def duration(ns: int) -> dict:
    """A QoS duration in rosbag2's YAML form: {sec, nsec}."""
    return {"sec": int(ns) // 10**9, "nsec": int(ns) % 10**9}


def qos_profile(reliability: str = "reliable", durability: str = "volatile", depth: int = 10,
                *, history: str = "keep_last", liveliness: str = "automatic",
                deadline_ns: int = INFINITE_NS, lifespan_ns: int = INFINITE_NS,
                lease_ns: int = INFINITE_NS, avoid_ros_namespace_conventions: bool = False
                ) -> dict:
    """An offered QoS profile as rosbag2 (metadata version 9, Jazzy) writes it: the
    policies as rmw's strings (keep_last, reliable / best_effort, volatile /
    transient_local, automatic), durations as {sec, nsec}."""
    return {"history": history, "depth": int(depth), "reliability": reliability,
            "durability": durability,
            "deadline": duration(deadline_ns), "lifespan": duration(lifespan_ns),
            "liveliness": liveliness, "liveliness_lease_duration": duration(lease_ns),
            "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions)}


@dataclass
class TopicInfo:
    name: str
    type: str
    qos: list[dict]
    count: int = 0
    hash: str = ""


@dataclass
class FileInfo:
    path: str
    start_ns: int = 0
    end_ns: int = 0
    count: int = 0


@dataclass
class BagWriter:
    """Write serialized messages into a rosbag2 bag directory (MCAP storage)."""

    directory: Path
    chunk_size: int = 1 << 20           # bytes of uncompressed messages per chunk
    max_file_bytes: int = 0              # split threshold; 0 = one file
    max_file_ns: int = 0                 # split after this span of log time [ns]; 0 = never
    flush_period: float = 1.0            # [s] a partial chunk is written at least this often
    topics: dict[str, TopicInfo] = field(default_factory=dict)
    files: list[FileInfo] = field(default_factory=list)
    custom_data: dict[str, str] = field(default_factory=dict)  # metadata's custom_data

    def __post_init__(self) -> None:
        self.directory = Path(self.directory)
        if self.directory.exists() and any(self.directory.iterdir()):
            raise FileExistsError(f"{self.directory} exists and is not empty")
        self.directory.mkdir(parents=True, exist_ok=True)
        probe = self.directory / ".write_test"
        probe.write_bytes(b"")  # an unwritable directory fails here, at the start
        probe.unlink()
        self.name = self.directory.name
        self._writer = None
        self._channels: dict[str, int] = {}
        self._last_flush = time.monotonic()
        self._open_next()

    # ---- files -------------------------------------------------------------------
    def _open_next(self) -> None:
        if self._writer is not None:
            self._close_file()
        index = len(self.files)
        info = FileInfo(f"{self.name}_{index}.mcap")
        self.files.append(info)
        self._stream = open(self.directory / info.path, "wb")
        self._writer = Writer(self._stream, chunk_size=self.chunk_size,
                              compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="tail_ilc_common bag_writer")
        self._channels = {}
        self._schemas: dict[str, int] = {}
        for topic in self.topics.values():  # a split file lists every topic, as the first
            self._channel(topic)

    def _close_file(self) -> None:
        # rosbag2_storage_mcap decodes this record as BagMetadata at its top level
        # (version, storage_identifier, ...), not under rosbag2_bagfile_information
        self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(
            self.metadata(files=[self.files[-1]])["rosbag2_bagfile_information"],
            sort_keys=False)})
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        self._writer = None

    def _channel(self, topic: TopicInfo) -> int:
        if topic.name not in self._channels:
            if topic.type not in self._schemas:
                self._schemas[topic.type] = self._writer.register_schema(
                    name=topic.type, encoding="ros2msg",
                    data=message_definition(topic.type).encode())
            self._channels[topic.name] = self._writer.register_channel(
                topic=topic.name, message_encoding="cdr", schema_id=self._schemas[topic.type],
                metadata={"offered_qos_profiles": yaml.safe_dump(topic.qos, sort_keys=False),
                          "topic_type_hash": topic.hash})
        return self._channels[topic.name]

    # ---- public ------------------------------------------------------------------
    def add_topic(self, name: str, type_name: str, qos: list[dict] | None = None) -> None:
        """Declare a topic (its type must be installed: UnknownType otherwise)."""
        if name not in self.topics:
            message_definition(type_name)  # fail early for an unknown type
            self.topics[name] = TopicInfo(name, type_name, qos or [qos_profile()],
                                          hash=type_hash(type_name))
            self._channel(self.topics[name])  # listed in the file before its first message

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message received at ``log_time_ns`` and sent at
        ``publish_time_ns`` (the publisher's source timestamp; default the receipt)."""
        info = self.topics[topic]
        current = self.files[-1]
        if current.count and (
                (self.max_file_bytes and self._stream.tell() >= self.max_file_bytes)
                or (self.max_file_ns and log_time_ns - current.start_ns >= self.max_file_ns)):
            self._open_next()
            current = self.files[-1]
        self._writer.add_message(self._channel(info), log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns if publish_time_ns is None
                                 else publish_time_ns, sequence=info.count)
        info.count += 1
        current.count += 1
        current.start_ns = log_time_ns if current.count == 1 else min(current.start_ns,
                                                                        log_time_ns)
        current.end_ns = max(current.end_ns, log_time_ns)
        if time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()

    def flush(self) -> None:
        """Write the chunk in progress to the file (and the OS), so a kill loses nothing."""
        self._writer.flush()
        os.fsync(self._stream.fileno())
        self._last_flush = time.monotonic()

    def close(self) -> Path:
        """Finish the file (summary, rosbag2 record) and write metadata.yaml."""
        if self._writer is not None:
            self._close_file()
        write_metadata(self.directory, self.metadata())
        return self.directory

    def metadata(self, files: list[FileInfo] | None = None) -> dict:
        return bag_metadata(list(self.topics.values()), self.files if files is None
                            else files, self.custom_data)


def write_metadata(directory: Path, document: dict) -> Path:
    """``directory``/metadata.yaml written whole or not at all (a rename)."""
    tmp = Path(directory) / ".metadata.yaml.tmp"
    tmp.write_text(yaml.safe_dump(document, sort_keys=False))
    os.replace(tmp, Path(directory) / "metadata.yaml")
    return Path(directory) / "metadata.yaml"


def bag_metadata(topics: list[TopicInfo], files: list[FileInfo],
                 custom_data: dict[str, str]) -> dict:
    """metadata.yaml's document (rosbag2 version 9) of a bag's topics and files."""
    counted = [f for f in files if f.count]
    start = min((f.start_ns for f in counted), default=0)
    end = max((f.end_ns for f in counted), default=0)
    return {"rosbag2_bagfile_information": {
        "version": 9, "storage_identifier": "mcap",
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.count for f in files),
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type,
                                "serialization_format": "cdr",
                                "offered_qos_profiles": t.qos,
                                "type_description_hash": t.hash},
             "message_count": t.count} for t in topics],
        "compression_format": "", "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [{"path": f.path, "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                   "duration": {"nanoseconds": f.end_ns - f.start_ns},
                   "message_count": f.count} for f in files],
        "custom_data": {str(k): str(v) for k, v in custom_data.items()},
        "ros_distro": "jazzy"}}
