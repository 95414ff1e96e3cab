"""Rebuild a bag whose recorder died: rewrite each MCAP from its readable records (a stream
read that stops at the first truncated or corrupt record) with a fresh summary, then write
metadata.yaml from what was recovered."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import struct

from mcap.exceptions import McapError
from mcap.records import Channel
from mcap.records import Message
from mcap.records import Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType
from mcap.writer import Writer

from grf_modal.errors import BagError
from grf_modal.io.bag_writer import write_metadata


@dataclass(frozen=True)
class RepairReport:
    files: int
    messages: int
    per_topic: dict
    truncated: bool


def salvage_mcap(src: Path):
    """(schemas, channels, messages, truncated) readable from the start of src."""
    schemas, channels, messages = {}, {}, []
    truncated = False
    with src.open('rb') as fh:
        try:
            for record in StreamReader(fh, emit_chunks=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
        except (McapError, EOFError, ValueError, OSError, struct.error):
            truncated = True            # a truncated or corrupt record: keep what came before
    return schemas, channels, messages, truncated


def repair_bag(path) -> RepairReport:
    """Repair the bag directory (or single .mcap) at path in place."""
    path = Path(path)
    bag_dir = path if path.is_dir() else path.parent
    files = sorted(bag_dir.glob('*.mcap')) if path.is_dir() else [path]
    if not files:
        raise BagError(f'{path}: no .mcap file to repair')
    file_rows, topics, any_truncated = [], {}, False
    for src in files:
        schemas, channels, messages, truncated = salvage_mcap(src)
        any_truncated |= truncated
        tmp = src.with_suffix('.mcap.repair')
        with tmp.open('wb') as fh:
            w = Writer(fh, compression=CompressionType.ZSTD)
            w.start(profile='ros2', library='grf_modal bag-repair')
            schema_ids = {sid: w.register_schema(s.name, s.encoding, s.data)
                          for sid, s in schemas.items()}
            channel_ids = {}
            for cid, c in channels.items():
                channel_ids[cid] = w.register_channel(c.topic, c.message_encoding,
                                                      schema_ids.get(c.schema_id, 0),
                                                      c.metadata)
            for m in messages:
                if m.channel_id in channel_ids:
                    w.add_message(channel_ids[m.channel_id], m.log_time, m.data,
                                  m.publish_time, m.sequence)
                    c = channels[m.channel_id]
                    t = topics.setdefault(c.topic, {'name': c.topic, 'count': 0,
                                                    'type': schemas[c.schema_id].name
                                                    if c.schema_id in schemas else ''})
                    t['count'] += 1
            w.finish()
        tmp.replace(src)
        times = [m.log_time for m in messages]
        file_rows.append({'path': src.name, 'count': len(messages),
                          'start': min(times, default=0), 'end': max(times, default=0)})
    write_metadata(bag_dir, file_rows, list(topics.values()), compression='')
    return RepairReport(files=len(files), messages=sum(r['count'] for r in file_rows),
                        per_topic={k: v['count'] for k, v in topics.items()},
                        truncated=any_truncated)
