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
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Footer, Message, Schema
from mcap.stream_reader import StreamReader
from zstandard import ZstdError

from ddarm_description.errors import DDArmError, DDArmWarning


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


#: what the mcap reader raises on a damaged file: a truncated record surfaces as a struct
#: or EOF error, not always as an McapError; a seek before the start of a file cut to a
#: few bytes as an OSError; a flipped length or id as an IndexError or KeyError; a
#: damaged compressed chunk as zstandard's error
READ_ERRORS = (McapError, struct.error, EOFError, ValueError, OSError, IndexError, KeyError, ZstdError)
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


class McapRecords:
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
            stream = McapRecords(f)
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

    def messages(
        self, topics: set[str] | None = None, end_ns: int | None = None, start_ns: int | None = None, ordered=True
    ):
        """(schema, channel, message) of the given topics logged at or after ``start_ns``
        and before ``end_ns``; in log-time order (``ordered``) or in the file's."""
        wanted = lambda ch: topics is None or ch.topic in topics  # noqa: E731
        with open(self.path, "rb") as f:
            if self.indexed:
                try:
                    yield from make_reader(f).iter_messages(
                        topics=list(topics) if topics is not None else None,
                        starting_at=start_ns,
                        ending_before=end_ns,
                        log_time_order=ordered,
                    )
                except READ_ERRORS as exc:
                    raise damaged(self.path, self.bag, exc) from exc
                return
            for record in McapRecords(f):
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

    def messages(
        self, topics: set[str] | None = None, end_ns: int | None = None, start_ns: int | None = None, ordered=True
    ):
        """(schema, channel, message) of the given topics logged at or after ``start_ns``
        and before ``end_ns``: file after file, each in log-time order when it is indexed
        and ``ordered`` (the order of the log times' heap: a third of reading a bag), else
        in the order they were written."""
        for f, channel_map in zip(self.files, self._maps):
            if (end_ns is not None and f.start_ns is not None and f.start_ns >= end_ns) or (
                start_ns is not None and f.end_ns is not None and f.end_ns < start_ns
            ):
                continue  # nothing of that window in it
            for _, channel, message in f.messages(topics, end_ns, start_ns, ordered):
                cid = channel.id if channel_map is None else channel_map[channel.id]
                if channel_map is not None and cid != message.channel_id:
                    message = dataclasses.replace(message, channel_id=cid)
                bag_channel = self.channels[cid]
                yield self.schemas.get(bag_channel.schema_id), bag_channel, message

    def decoded(self, topics: set[str] | None = None, end_ns: int | None = None, start_ns: int | None = None):
        """(topic, log_time_ns, decoded message) via mcap_ros2, no ROS needed. A message
        whose bytes do not decode as its topic's type (malformed CDR, recorded as a
        publisher sent it; or a schema a damaged file no longer parses) is skipped; one
        :class:`MalformedMessagesWarning` at the end counts them by topic."""
        decode = Decoder()
        for schema, channel, message in self.messages(topics, end_ns, start_ns):
            msg = decode(schema, channel, message.data)
            if msg is not None:
                yield channel.topic, message.log_time, msg
        decode.warn(self.path)


class Decoder:
    """A bag's messages decoded via mcap_ros2, a decoder per channel; a message whose
    bytes do not decode as its topic's type (or whose schema does not parse) gives None
    and is counted, said once by ``warn``."""

    def __init__(self) -> None:
        from mcap_ros2.decoder import DecoderFactory

        self.factory = DecoderFactory()
        self.decoders: dict[int, Any] = {}
        self.skipped: dict[str, int] = {}

    def __call__(self, schema, channel, data: bytes):
        if channel.id not in self.decoders:
            try:
                self.decoders[channel.id] = self.factory.decoder_for(channel.message_encoding, schema)
            except Exception:  # a schema that does not parse (a damaged file): its messages are skipped
                self.decoders[channel.id] = None
        decoder = self.decoders[channel.id]
        if decoder is not None:
            try:
                return decoder(data)
            except Exception:  # mcap_ros2 raises what its parser meets: struct, Unicode, Index errors
                pass
        self.skipped[channel.topic] = self.skipped.get(channel.topic, 0) + 1
        return None

    def warn(self, path: Path) -> None:
        if self.skipped:
            warnings.warn(
                MalformedMessagesWarning(
                    f"{path}: skipped messages that do not decode as their topic's type: "
                    + ", ".join(f"{n} on {t}" for t, n in sorted(self.skipped.items()))
                ),
                stacklevel=3,
            )


def info(bag: Path) -> BagSummary:
    """Topics, types, counts and duration: from the MCAP summary (statistics), or counted
    in a truncated file (with a warning)."""
    f = BagFile(bag)
    return BagSummary(Path(bag), f.topics(), f.start_ns or 0, f.end_ns or 0, tuple(x.path.name for x in f.files))


class MalformedMessagesWarning(DDArmWarning):
    """A bag holds messages whose bytes are not their topic's type (a foreign or broken
    publisher's, recorded as sent): readers skip them."""


def read_messages(bag: Path | BagFile, topics: set[str] | None = None, end_ns: int | None = None):
    """Decoded messages (topic, log_time_ns, msg) via mcap_ros2, no ROS needed; with
    ``end_ns``, only those logged before it (read from the start, no further). A truncated
    bag is read up to its damaged tail, with a :class:`BagTruncatedWarning` (once per
    BagFile: open one to read a bag several times)."""
    yield from (bag if isinstance(bag, BagFile) else BagFile(bag)).decoded(topics, end_ns)
