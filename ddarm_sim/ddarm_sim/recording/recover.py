"""``ddarm bag recover``: a bag a killed recorder left without its summary, rewritten
from its readable records, and its metadata.yaml regenerated (ROS-free).
"""

from __future__ import annotations

from pathlib import Path

from mcap.records import Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from ddarm_sim.recording.bag import (
    BagError,
    BagFile,
    BagSummary,
    McapRecords,
    info,
    mcap_files,
    require_magic,
    summary_of,
)
from ddarm_sim.recording.writer import FileStats, TopicInfo, bag_metadata, file_name, write_metadata_yaml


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
        for record in McapRecords(fin):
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
