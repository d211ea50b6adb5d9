"""Writing a rosbag2-compatible MCAP bag (``BagWriter``, ROS-free), split into files as
rosbag2 splits, with its metadata.yaml (the layout: recording/bag.py).

The MCAP files are written by foxglove-sdk's writer (Rust, mcap-rust): ~1 us a message
against ~3.5 us for the pure-Python ``mcap`` writer, which was the largest share of the
container's time (tests/bench/README.md). What differs from rosbag2's own files: a
message's ``publish_time`` is its ``log_time`` (the writer takes one time; rosbag2 puts
the publisher's send time there, which no reader of DDArm's uses), its ``sequence``
counts the channel's messages from 1, and the Header names foxglove-sdk as its library.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from foxglove import Channel, Context, Schema, open_mcap
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from ddarm_sim.recording.schemas import message_definition


@dataclass
class TopicInfo:
    name: str
    type: str
    qos_yaml: str
    type_hash: str
    channel: Any = None  # its foxglove Channel, while the bag is written
    count: int = 0
    #: the channel's log(bytes, log_time, sink_id): the Rust channel's own (foxglove-sdk
    #: 0.30's ``Channel.base``), past the Python ``Channel.log``, which asks the channel for
    #: its encoding (a new str from Rust) at every message: 0.34 us a message against 0.58
    log: Any = None


@dataclass
class FileStats:
    """One MCAP file of a bag: its name in the bag directory and what it holds."""

    name: str
    start_ns: int | None = None
    end_ns: int = 0
    count: int = 0


def file_name(bag_name: str, index: int) -> str:
    """The bag's ``index``-th MCAP file, as rosbag2 names its split files."""
    return f"{bag_name}_{index}.mcap"


class BagWriter:
    """Writes one bag; ``flush()`` makes everything so far survive a kill. A context
    manager: the bag is closed (metadata written) however the block ends.

    ``split_s`` > 0 splits the bag into files as rosbag2's ``--max-bag-duration`` does:
    file i holds the messages logged from ``i * split_s`` after the bag's first one (a
    message logged late, with an earlier time, goes in the file being written). The MCAP
    writer keeps an index of every chunk it wrote until its file is closed (~250 B a
    chunk, tests/bench/bag_index_memory.py), so splitting is what keeps a long
    recording's memory bounded."""

    def __init__(self, path: Path, split_s: float = 0.0) -> None:
        self.path = Path(path)
        self.topics: dict[str, TopicInfo] = {}
        self.start_ns: int | None = None
        if not split_s >= 0:
            raise ValueError(f"split_s must be >= 0 (0: one file), got {split_s}")
        self.split_ns = int(round(split_s * 1e9)) if split_s > 0 else None
        if self.path.exists():
            raise FileExistsError(f"bag directory {self.path} exists (rosbag2 refuses too)")
        self.path.mkdir(parents=True)
        self.files: list[FileStats] = []
        self.closed = False
        self._context = Context()  # the bag's channels, and its writer (no other sink)
        self._open_file()

    @property
    def file(self) -> Path:
        """The MCAP file being written."""
        return self.path / self.files[-1].name

    def _open_file(self) -> None:
        """Start the next file: its own writer on the bag's context, which announces every
        channel known so far to it (a topic keeps its channel id from file to file)."""
        self.files.append(FileStats(file_name(self.path.name, len(self.files))))
        self.writer = open_mcap(self.file, context=self._context, writer_options=_options())
        self.writer.write_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(self._metadata())})

    def _finish_file(self) -> None:
        self.writer.write_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(self._metadata())})
        self.writer.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _register(self, info: TopicInfo) -> None:
        info.channel = Channel(
            info.name,
            message_encoding="cdr",
            schema=Schema(name=info.type, encoding="ros2msg", data=message_definition(info.type).encode()),
            metadata={"offered_qos_profiles": info.qos_yaml, "topic_type_hash": info.type_hash},
            context=self._context,
        )
        info.log = info.channel.base.log

    def add_topic(self, name: str, type_name: str, qos_yaml: str, type_hash: str) -> TopicInfo:
        if name in self.topics:
            return self.topics[name]
        info = TopicInfo(name, type_name, qos_yaml, type_hash)
        self._register(info)
        self.topics[name] = info
        return info

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        info = self.topics[topic]
        if (
            self.split_ns is not None
            and self.start_ns is not None
            and self.files[-1].count
            and log_time_ns >= self.start_ns + len(self.files) * self.split_ns
        ):
            self._finish_file()
            self._open_file()
        info.log(bytes(data), log_time_ns, None)
        info.count += 1
        f = self.files[-1]  # the file's and the bag's first and last log times
        f.count += 1
        if f.start_ns is None or log_time_ns < f.start_ns:
            f.start_ns = log_time_ns
            if self.start_ns is None or log_time_ns < self.start_ns:
                self.start_ns = log_time_ns
        if log_time_ns > f.end_ns:
            f.end_ns = log_time_ns

    @property
    def end_ns(self) -> int:
        """The latest log time written (0: none yet)."""
        return max(f.end_ns for f in self.files)

    def flush(self) -> None:
        """The chunk being written finished and everything so far on disk."""
        self.writer.flush()

    def _metadata(self) -> dict:
        return bag_metadata(self.topics.values(), self.start_ns or 0, self.end_ns, self.files)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        self._finish_file()
        for info in self.topics.values():
            info.channel.close()
        write_metadata_yaml(self.path, self._metadata())


def bag_metadata(topics, start_ns: int, end_ns: int, files: list[FileStats]) -> dict:
    topics = list(topics)
    total = sum(t.count for t in topics)
    duration = max(end_ns - start_ns, 0) if total else 0
    return {
        "version": 9,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start_ns},
        "message_count": total,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": t.qos_yaml,
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.name for f in files],
        "files": [
            {
                "path": f.name,
                "starting_time": {"nanoseconds_since_epoch": f.start_ns or 0},
                "duration": {"nanoseconds": max(f.end_ns - (f.start_ns or 0), 0) if f.count else 0},
                "message_count": f.count,
            }
            for f in files
        ],
        "custom_data": {},
        "ros_distro": "jazzy",
    }


def write_metadata_yaml(path: Path, meta: dict) -> None:
    with open(Path(path) / "metadata.yaml", "w") as f:
        yaml.safe_dump({"rosbag2_bagfile_information": meta}, f, sort_keys=False)


#: zstd's fastest level: a container run's messages written again took 1.27 us each
#: and 4165 KB at level 1, 1.61 us and 4095 KB at the default level 3 (1.00 us and
#: 10690 KB uncompressed)
ZSTD_LEVEL = 1


def _options() -> MCAPWriteOptions:
    """zstd chunks of 1 MiB (uncompressed), compressed on the calling thread (the zstd
    workers a chunk would get otherwise take the core the rest of a container runs on:
    no faster in a loop of writes, and a 5 ms stall at a chunk's end where one thread's
    longest was 0.9 ms)."""
    return MCAPWriteOptions(
        profile="ros2",
        compression=MCAPCompression.Zstd,
        compression_level=ZSTD_LEVEL,
        chunk_size=1 << 20,
        compression_threads=0,
    )
