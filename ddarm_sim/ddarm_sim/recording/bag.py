"""rosbag2-compatible MCAP bags (Jazzy layout, metadata version 9), ROS-free.

A bag is a directory ``<bag>/`` with ``<bag>_0.mcap`` (and ``<bag>_1.mcap``, .. when it is
split into files of a stated log-time duration, as rosbag2 splits) and ``metadata.yaml``
listing them. Inside each MCAP file (profile ``ros2``): one schema per type (encoding
``ros2msg``: the root .msg text, then each dependency after a line of 80 '=' and ``MSG:
pkg/Type``), one channel per topic (encoding ``cdr``, metadata ``offered_qos_profiles`` and
``topic_type_hash``), messages with the CDR bytes exactly as received, and a
``rosbag2`` metadata record (``serialized_metadata``) written at open and at close.
The same QoS text goes into metadata.yaml and the channel (a mismatch makes rosbags
read zero messages, silently). See shared/reference/ROSBAG2-MCAP.md.
"""

from __future__ import annotations

import dataclasses
import re
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from ddarm_description.errors import DDArmError, DDArmWarning

PRIMITIVES = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
}
SEPARATOR = "=" * 80
INFINITE = {"sec": 9223372036, "nsec": 854775807}


def _share_dir(package: str) -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(package))


def _msg_file(type_name: str) -> Path:
    """share/<pkg>/msg/<Type>.msg for ``pkg/msg/Type`` or ``pkg/Type``."""
    parts = type_name.split("/")
    return _share_dir(parts[0]) / "msg" / f"{parts[-1]}.msg"


def _dependencies(text: str, package: str) -> list[str]:
    """Field types of a .msg text that are messages, as pkg/Type, in field order."""
    deps = []
    for line in text.splitlines():
        parts = line.split("#", 1)[0].split()
        if len(parts) < 2 or "=" in parts[1]:  # blank, comment or constant
            continue
        base = re.sub(r"(\[.*\]|<=\d+)$", "", parts[0])
        if base in PRIMITIVES or re.sub(r"<=\d+$", "", base) in PRIMITIVES:
            continue
        deps.append(base if "/" in base else f"{package}/{base}")
    return deps


def message_definition(type_name: str) -> str:
    """The ros2msg schema text for e.g. ``sensor_msgs/msg/JointState``."""
    pkg = type_name.split("/")[0]
    root = _msg_file(type_name).read_text()
    seen: list[str] = []

    def visit(dep: str) -> None:
        if dep in seen:
            return
        seen.append(dep)
        dpkg, dname = dep.split("/")
        for sub in _dependencies(_msg_file(f"{dpkg}/msg/{dname}").read_text(), dpkg):
            visit(sub)

    for dep in _dependencies(root, pkg):
        visit(dep)
    text = root
    for dep in seen:
        dpkg, dname = dep.split("/")
        text += f"\n{SEPARATOR}\nMSG: {dep}\n" + _msg_file(f"{dpkg}/msg/{dname}").read_text()
    return text


def qos_profiles_yaml(profiles: list[dict]) -> str:
    """offered_qos_profiles as rosbag2 writes it (version 9: string enums)."""
    return yaml.safe_dump(profiles, sort_keys=False, default_flow_style=False)


def qos_dict(reliability: str, durability: str, history: str = "unknown", depth: int = 0) -> dict:
    return {
        "history": history,
        "depth": depth,
        "reliability": reliability,
        "durability": durability,
        "deadline": dict(INFINITE),
        "lifespan": dict(INFINITE),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


@dataclass
class TopicInfo:
    name: str
    type: str
    qos_yaml: str
    type_hash: str
    channel_id: int = -1
    count: int = 0


@dataclass
class FileStats:
    """One MCAP file of a bag: its name in the bag directory and what it holds."""

    name: str
    start_ns: int | None = None
    end_ns: int = 0
    count: int = 0

    def add(self, log_time_ns: int) -> None:
        self.count += 1
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns, log_time_ns)
        self.end_ns = max(self.end_ns, log_time_ns)


def file_name(bag_name: str, index: int) -> str:
    """The bag's ``index``-th MCAP file, as rosbag2 names its split files."""
    return f"{bag_name}_{index}.mcap"


class BagWriter:
    """Writes one bag; ``flush()`` makes everything so far survive a kill. A context
    manager: the bag is closed (metadata written) however the block ends.

    ``split_s`` > 0 splits the bag into files as rosbag2's ``--max-bag-duration`` does:
    file i holds the messages logged from ``i * split_s`` after the bag's first one (a
    message logged late, with an earlier time, goes in the file being written). The MCAP
    writer keeps an index of every chunk it wrote until its file is closed (~1 KB a
    chunk, tests/bench/bag_index_memory.py), so splitting is what keeps a long
    recording's memory bounded."""

    def __init__(self, path: Path, split_s: float = 0.0) -> None:
        self.path = Path(path)
        self.topics: dict[str, TopicInfo] = {}
        self.start_ns: int | None = None
        self.end_ns = 0
        if not split_s >= 0:
            raise ValueError(f"split_s must be >= 0 (0: one file), got {split_s}")
        self.split_ns = int(round(split_s * 1e9)) if split_s > 0 else None
        if self.path.exists():
            raise FileExistsError(f"bag directory {self.path} exists (rosbag2 refuses too)")
        self.path.mkdir(parents=True)
        self.files: list[FileStats] = []
        self.closed = False
        self._open_file()

    @property
    def file(self) -> Path:
        """The MCAP file being written."""
        return self.path / self.files[-1].name

    def _open_file(self) -> None:
        """Start the next file: its own writer, every topic known so far registered again
        (in the same order, so a topic keeps its channel id from file to file)."""
        self.files.append(FileStats(file_name(self.path.name, len(self.files))))
        self._stream = open(self.file, "wb")
        self.writer = Writer(self._stream, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        self.writer.start(profile="ros2", library="ddarm-recorder")
        self._schemas: dict[str, int] = {}
        for info in self.topics.values():
            self._register(info)
        self.writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(self._metadata())})

    def _finish_file(self) -> None:
        self.writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(self._metadata())})
        self.writer.finish()
        self._stream.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _register(self, info: TopicInfo) -> None:
        if info.type not in self._schemas:
            self._schemas[info.type] = self.writer.register_schema(
                info.type, "ros2msg", message_definition(info.type).encode()
            )
        info.channel_id = self.writer.register_channel(
            info.name,
            "cdr",
            self._schemas[info.type],
            {"offered_qos_profiles": info.qos_yaml, "topic_type_hash": info.type_hash},
        )

    def add_topic(self, name: str, type_name: str, qos_yaml: str, type_hash: str) -> TopicInfo:
        if name in self.topics:
            return self.topics[name]
        info = TopicInfo(name, type_name, qos_yaml, type_hash)
        self._register(info)
        self.topics[name] = info
        return info

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        info = self.topics[topic]
        if (
            self.split_ns is not None
            and self.start_ns is not None
            and self.files[-1].count
            and log_time_ns >= self.start_ns + len(self.files) * self.split_ns
        ):
            self._finish_file()
            self._open_file()
        self.writer.add_message(info.channel_id, log_time_ns, bytes(data), publish_time_ns, 0)
        info.count += 1
        self.files[-1].add(log_time_ns)
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns, log_time_ns)
        self.end_ns = max(self.end_ns, log_time_ns)

    def flush(self) -> None:
        self.writer.flush()
        self._stream.flush()

    def _metadata(self) -> dict:
        return bag_metadata(self.topics.values(), self.start_ns or 0, self.end_ns, self.files)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        self._finish_file()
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


def mcap_files(bag: Path) -> list[Path]:
    """The bag's MCAP files in order (``<bag>_0.mcap``, ``<bag>_1.mcap``, .. of a split
    bag): the bag directory's, or the file itself."""
    bag = Path(bag)
    if bag.is_file():
        return [bag]
    if not bag.exists():
        raise BagError(f"{bag}: no such bag (a directory with an .mcap file, or an .mcap file)")
    files = sorted(bag.glob("*.mcap"), key=_file_order)
    if not files:
        raise BagError(f"{bag}: no .mcap file in that directory")
    return files


def _file_order(path: Path) -> tuple[int, str]:
    """A split bag's files by their number (``_10`` after ``_9``), others by name."""
    m = re.search(r"_(\d+)\.mcap$", path.name)
    return (int(m.group(1)) if m else -1, path.name)


@dataclass(frozen=True)
class BagSummary:
    path: Path
    topics: dict[str, tuple[str, int]]  # name -> (type, count)
    start_ns: int
    end_ns: int
    files: tuple[str, ...] = ()  # its MCAP files, in order

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9

    def text(self) -> str:
        lines = [
            f"bag: {self.path}",
            f"duration: {self.duration_s:.3f} s",
            f"messages: {sum(c for _, c in self.topics.values())}",
            "topics:",
        ]
        if len(self.files) > 1:
            lines.insert(1, f"files: {len(self.files)} ({self.files[0]} .. {self.files[-1]})")
        for name, (type_name, count) in sorted(self.topics.items()):
            lines.append(f"  {name:40s} {type_name:36s} {count}")
        return "\n".join(lines)


#: what the mcap reader raises on a damaged file (a truncated record surfaces as a struct
#: or EOF error, not always as an McapError)
READ_ERRORS = (McapError, struct.error, EOFError, ValueError)
#: the first bytes of every MCAP file
MCAP_MAGIC = b"\x89MCAP0\r\n"


class BagError(DDArmError, ValueError):
    """A file that is not a readable bag: names the file and the problem."""


def damaged(path: Path, bag: Path, exc: Exception) -> BagError:
    """The error for an MCAP file the reader fails on."""
    return BagError(
        f"{path}: not a complete MCAP file ({type(exc).__name__}: {exc}); "
        f"if a recorder was killed, try `ddarm bag recover {bag}`"
    )


def require_magic(path: Path, consequence: str = "") -> None:
    """A BagError unless the file starts as every MCAP file does."""
    with open(path, "rb") as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"{path}: not an MCAP file (no MCAP magic at its start){consequence}")


def summary_of(path: Path, bag: Path):
    """The MCAP summary of one of the bag's files, or a BagError saying why there is none."""
    try:
        with open(path, "rb") as f:
            return make_reader(f).get_summary()
    except READ_ERRORS as exc:
        raise damaged(path, bag, exc) from exc


class BagTruncatedWarning(DDArmWarning):
    """A bag read without its summary (its writer was killed): what is missing is said."""


class _Records:
    """The records of an MCAP stream in file order, up to its first damaged one (a killed
    writer's truncated tail). Once read: ``end``, the end of the last record read;
    ``complete``, whether the stream reached its footer (a whole file, summary or not)."""

    def __init__(self, f) -> None:
        self.f = f
        self.end = 0
        self.complete = False

    def __iter__(self):
        records = StreamReader(self.f, skip_magic=False).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            except Exception:  # the truncated tail: keep what came before
                return
            self.end = self.f.tell()
            self.complete = self.complete or isinstance(record, Footer)
            yield record


@dataclass(frozen=True)
class Truncation:
    """What a truncated MCAP file still holds."""

    path: Path
    readable_bytes: int
    file_bytes: int
    messages: int
    end_ns: int | None

    def text(self) -> str:
        upto = f", logged up to {self.end_ns * 1e-9:.3f} s" if self.end_ns is not None else ""
        return (
            f"{self.path}: truncated (no summary: was its writer killed?): read {self.messages} messages"
            f"{upto}, from the first {self.readable_bytes} of its {self.file_bytes} bytes; what was "
            f"written after them is lost; `ddarm bag recover` rewrites it as a complete bag"
        )


class _McapFile:
    """One MCAP file of a bag for reading: a complete file through its summary; a truncated
    one (a killed writer's, no summary) through the records before its damaged tail, with a
    :class:`BagTruncatedWarning` saying how much it holds; a whole file without a summary
    (another writer's) record by record, without a warning. Its messages come in log-time
    order through a summary, else in written order (such a file has no index)."""

    def __init__(self, path: Path, bag: Path) -> None:
        self.bag = Path(bag)
        self.path = Path(path)
        self.truncation: Truncation | None = None
        self.indexed = True  # read through its summary and index
        summary = None
        try:
            summary = summary_of(self.path, self.bag)
        except BagError:
            pass
        if summary is not None:
            self.schemas, self.channels = dict(summary.schemas), dict(summary.channels)
            stats = summary.statistics
            if stats is not None:
                self.counts = {cid: stats.channel_message_counts.get(cid, 0) for cid in self.channels}
                self.start_ns = stats.message_start_time if stats.message_count else None
                self.end_ns = stats.message_end_time if stats.message_count else None
            else:  # a complete file without statistics (another writer's)
                self._count(record for _, _, record in self.messages())
            return
        require_magic(self.path)
        self.schemas, self.channels = {}, {}
        self.indexed = False
        with open(self.path, "rb") as f:
            stream = _Records(f)
            self._count(self._collect(stream))
        if stream.complete:  # whole, only without a summary (another writer's)
            return
        self.truncation = Truncation(
            self.path, stream.end, self.path.stat().st_size, sum(self.counts.values()), self.end_ns
        )
        warnings.warn(BagTruncatedWarning(self.truncation.text()), stacklevel=3)

    def _collect(self, records):
        """The schemas and channels of a stream of records kept; its messages passed on."""
        for record in records:
            if isinstance(record, Schema):
                self.schemas.setdefault(record.id, record)
            elif isinstance(record, Channel):
                self.channels.setdefault(record.id, record)
            elif isinstance(record, Message) and record.channel_id in self.channels:
                yield record

    def _count(self, messages) -> None:
        """Message counts per channel and the first and last log time, by reading them."""
        self.counts = dict.fromkeys(self.channels, 0)
        self.start_ns = self.end_ns = None
        for m in messages:
            self.counts[m.channel_id] = self.counts.get(m.channel_id, 0) + 1
            t = m.log_time
            self.start_ns = t if self.start_ns is None else min(self.start_ns, t)
            self.end_ns = t if self.end_ns is None else max(self.end_ns, t)

    def messages(self, topics: set[str] | None = None, end_ns: int | None = None, start_ns: int | None = None):
        """(schema, channel, message) of the given topics logged at or after ``start_ns``
        and before ``end_ns``."""
        wanted = lambda ch: topics is None or ch.topic in topics  # noqa: E731
        with open(self.path, "rb") as f:
            if self.indexed:
                try:
                    yield from make_reader(f).iter_messages(
                        topics=list(topics) if topics is not None else None,
                        starting_at=start_ns,
                        ending_before=end_ns,
                        log_time_order=True,
                    )
                except READ_ERRORS as exc:
                    raise damaged(self.path, self.bag, exc) from exc
                return
            for record in _Records(f):
                if (
                    isinstance(record, Message)
                    and record.channel_id in self.channels
                    and (end_ns is None or record.log_time < end_ns)
                    and (start_ns is None or record.log_time >= start_ns)
                ):
                    channel = self.channels[record.channel_id]
                    if wanted(channel):
                        yield self.schemas.get(channel.schema_id), channel, record


class BagFile:
    """A bag for reading: its files in order (one, or a split bag's several), each as
    ``_McapFile`` reads it; topics, counts and times over all of them, and its messages file
    after file. A topic keeps one channel (and its schema) for the whole bag: the first
    file's ids, a later file's records mapped onto them where its writer numbered them
    differently."""

    def __init__(self, bag: Path) -> None:
        self.bag = Path(bag)
        self.files = [_McapFile(path, self.bag) for path in mcap_files(self.bag)]
        self.path = self.files[0].path
        truncated = [f.truncation for f in self.files if f.truncation is not None]
        self.truncation: Truncation | None = truncated[-1] if truncated else None
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.counts: dict[int, int] = {}
        self._maps: list[dict[int, int] | None] = []  # per file: its channel id -> the bag's (None: the same)
        by_topic: dict[str, int] = {}
        by_schema: dict[tuple, int] = {}
        for f in self.files:
            channel_map: dict[int, int] = {}
            for cid, ch in f.channels.items():
                if ch.topic not in by_topic:
                    schema = f.schemas.get(ch.schema_id)
                    sid = ch.schema_id
                    if schema is not None:
                        key = (schema.name, schema.encoding, schema.data)
                        if key not in by_schema:
                            by_schema[key] = sid if sid not in self.schemas else max(self.schemas) + 1
                            self.schemas[by_schema[key]] = dataclasses.replace(schema, id=by_schema[key])
                        sid = by_schema[key]
                    new = cid if cid not in self.channels else max(self.channels) + 1
                    by_topic[ch.topic] = new
                    self.channels[new] = dataclasses.replace(ch, id=new, schema_id=sid)
                channel_map[cid] = by_topic[ch.topic]
                self.counts[by_topic[ch.topic]] = self.counts.get(by_topic[ch.topic], 0) + f.counts.get(cid, 0)
            self._maps.append(None if all(k == v for k, v in channel_map.items()) else channel_map)
        starts = [f.start_ns for f in self.files if f.start_ns is not None]
        self.start_ns = min(starts) if starts else None
        self.end_ns = max(f.end_ns for f in self.files if f.end_ns is not None) if starts else None

    def __str__(self) -> str:
        return str(self.bag)

    @property
    def length_s(self) -> float:
        """From its first message's log time to its last one's."""
        return 0.0 if self.start_ns is None else (self.end_ns - self.start_ns) * 1e-9

    def topics(self) -> dict[str, tuple[str, int]]:
        """name -> (type, message count)."""
        return {
            ch.topic: (self.schemas[ch.schema_id].name if ch.schema_id in self.schemas else "", self.counts.get(cid, 0))
            for cid, ch in self.channels.items()
        }

    def messages(self, topics: set[str] | None = None, end_ns: int | None = None, start_ns: int | None = None):
        """(schema, channel, message) of the given topics logged at or after ``start_ns``
        and before ``end_ns``: file after file, each in log-time order when it is indexed."""
        for f, channel_map in zip(self.files, self._maps):
            if (end_ns is not None and f.start_ns is not None and f.start_ns >= end_ns) or (
                start_ns is not None and f.end_ns is not None and f.end_ns < start_ns
            ):
                continue  # nothing of that window in it
            for _, channel, message in f.messages(topics, end_ns, start_ns):
                cid = channel.id if channel_map is None else channel_map[channel.id]
                if channel_map is not None and cid != message.channel_id:
                    message = dataclasses.replace(message, channel_id=cid)
                bag_channel = self.channels[cid]
                yield self.schemas.get(bag_channel.schema_id), bag_channel, message

    def decoded(self, topics: set[str] | None = None, end_ns: int | None = None, start_ns: int | None = None):
        """(topic, log_time_ns, decoded message) via mcap_ros2, no ROS needed. A message
        whose bytes do not decode as its topic's type (malformed CDR, recorded as a
        publisher sent it) is skipped; one :class:`MalformedMessagesWarning` at the end
        counts them by topic."""
        from mcap_ros2.decoder import DecoderFactory

        factory, decoders = DecoderFactory(), {}
        skipped: dict[str, int] = {}
        for schema, channel, message in self.messages(topics, end_ns, start_ns):
            decoder = decoders.get(channel.id)
            if decoder is None:
                decoder = decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
            try:
                msg = decoder(message.data)
            except Exception:  # mcap_ros2 raises what its parser meets: struct, Unicode, Index errors
                skipped[channel.topic] = skipped.get(channel.topic, 0) + 1
                continue
            yield channel.topic, message.log_time, msg
        if skipped:
            warnings.warn(
                MalformedMessagesWarning(
                    f"{self.path}: skipped messages that do not decode as their topic's type: "
                    + ", ".join(f"{n} on {t}" for t, n in sorted(skipped.items()))
                ),
                stacklevel=2,
            )


def info(bag: Path) -> BagSummary:
    """Topics, types, counts and duration: from the MCAP summary (statistics), or counted
    in a truncated file (with a warning)."""
    f = BagFile(bag)
    return BagSummary(Path(bag), f.topics(), f.start_ns or 0, f.end_ns or 0, tuple(x.path.name for x in f.files))


def recover(bag: Path) -> BagSummary:
    """Rewrite the readable records of each file a killed writer left without its summary
    (in a split bag, the last one); regenerate metadata.yaml over every file."""
    bag = Path(bag)
    if not bag.is_dir():
        raise BagError(f"{bag}: `bag recover` takes a bag directory (the one holding metadata.yaml and the .mcap)")
    files = mcap_files(bag)
    for i, src in enumerate(files):
        require_magic(src, ": nothing to recover")
        try:
            summary_of(src, bag)
            if len(files) > 1:
                continue  # a complete file of a split bag: kept as it is
        except BagError:
            pass
        target = bag / (file_name(bag.name, i) if len(files) == 1 else src.name)
        _rewrite(src, target)
        if src != target and src.exists():
            src.unlink()
    whole = BagFile(bag)
    infos = {
        cid: TopicInfo(
            ch.topic,
            whole.schemas[ch.schema_id].name if ch.schema_id in whole.schemas else "",
            ch.metadata.get("offered_qos_profiles", ""),
            ch.metadata.get("topic_type_hash", ""),
            count=whole.counts.get(cid, 0),
        )
        for cid, ch in whole.channels.items()
    }
    stats = [FileStats(f.path.name, f.start_ns, f.end_ns or 0, sum(f.counts.values())) for f in whole.files]
    write_metadata_yaml(bag, bag_metadata(infos.values(), whole.start_ns or 0, whole.end_ns or 0, stats))
    return info(bag)


def _rewrite(src: Path, target: Path) -> None:
    """The records of ``src`` up to its damaged tail, as a complete file ``target``."""
    tmp = src.with_suffix(".recovering")
    schemas: dict[int, Schema] = {}
    with open(src, "rb") as fin, open(tmp, "wb") as fout:
        writer = Writer(fout, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="ddarm-recover")
        new_schema: dict[int, int] = {}
        new_channel: dict[int, int] = {}
        for record in _Records(fin):
            if isinstance(record, Schema) and record.id not in schemas:
                schemas[record.id] = record
                new_schema[record.id] = writer.register_schema(record.name, record.encoding, record.data)
            elif isinstance(record, Channel) and record.id not in new_channel:
                new_channel[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, new_schema[record.schema_id], record.metadata
                )
            elif isinstance(record, Message) and record.channel_id in new_channel:
                writer.add_message(
                    new_channel[record.channel_id], record.log_time, record.data, record.publish_time, record.sequence
                )
            elif isinstance(record, Metadata):  # the rosbag2 record the writer opened with
                writer.add_metadata(record.name, record.metadata)
        writer.finish()
    tmp.replace(target)


class MalformedMessagesWarning(DDArmWarning):
    """A bag holds messages whose bytes are not their topic's type (a foreign or broken
    publisher's, recorded as sent): readers skip them."""


def read_messages(bag: Path | BagFile, topics: set[str] | None = None, end_ns: int | None = None):
    """Decoded messages (topic, log_time_ns, msg) via mcap_ros2, no ROS needed; with
    ``end_ns``, only those logged before it (read from the start, no further). A truncated
    bag is read up to its damaged tail, with a :class:`BagTruncatedWarning` (once per
    BagFile: open one to read a bag several times)."""
    yield from (bag if isinstance(bag, BagFile) else BagFile(bag)).decoded(topics, end_ns)
