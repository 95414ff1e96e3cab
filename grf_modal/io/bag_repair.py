"""Rebuild a bag whose recorder died, from its readable records.

Each MCAP is rewritten from its readable records (a stream read that stops at the first truncated
or corrupt record) with a fresh summary, then metadata.yaml is written from what was recovered.
Messages are copied as read: memory stays bounded whatever the bag's length.
"""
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


class _Prefix:
    """The first limit bytes of a binary file (a file still growing reads as it was)."""

    def __init__(self, fh, limit: int):
        self.fh, self.left = fh, limit

    def read(self, n: int = -1) -> bytes:
        n = self.left if n is None or n < 0 else min(n, self.left)
        data = self.fh.read(n)
        self.left -= len(data)
        return data


class McapRecords:
    """The messages readable from the start of an MCAP file, one by one.

    A stream read that stops at the first truncated or corrupt record. schemas and channels
    fill as their records come (before their messages); truncated says, after the end, whether
    one was broken. limit: read only that many bytes (the size of a file still being written,
    when first seen).
    """

    def __init__(self, src: Path, limit: int | None = None):
        self.src, self.limit = Path(src), limit
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.truncated = False

    def __iter__(self):
        with self.src.open('rb') as fh:
            try:
                source = fh if self.limit is None else _Prefix(fh, self.limit)
                for record in StreamReader(source, emit_chunks=False).records:
                    if isinstance(record, Message):
                        yield record
                    elif isinstance(record, Schema):
                        self.schemas[record.id] = record
                    elif isinstance(record, Channel):
                        self.channels[record.id] = record
            except (McapError, EOFError, ValueError, OSError, struct.error):
                self.truncated = True      # a truncated or corrupt record: keep what came before

    def topic_type(self, channel_id: int) -> tuple[str, str] | None:
        """(topic, message type) of a channel seen so far; None for an unknown channel."""
        c = self.channels.get(channel_id)
        if c is None:
            return None
        s = self.schemas.get(c.schema_id)
        return c.topic, s.name if s is not None else ''


def repair_bag(path) -> RepairReport:
    """Repair the bag directory (or single .mcap) at path in place."""
    path = Path(path)
    bag_dir = path if path.is_dir() else path.parent
    files = sorted(bag_dir.glob('*.mcap')) if path.is_dir() else [path]
    if not files:
        raise BagError(f'{path}: no .mcap file to repair')
    file_rows, topics, any_truncated = [], {}, False
    for src in files:
        source = McapRecords(src)
        tmp = src.with_suffix('.mcap.repair')
        count, start, end = 0, None, None
        with tmp.open('wb') as fh:
            w = Writer(fh, compression=CompressionType.ZSTD)
            w.start(profile='ros2', library='grf_modal bag-repair')
            schema_ids, channel_ids = {}, {}
            for m in source:        # written as read: memory does not grow with the bag
                c = source.channels.get(m.channel_id)
                if c is None:
                    continue
                if m.channel_id not in channel_ids:
                    s = source.schemas.get(c.schema_id)
                    if s is not None and s.id not in schema_ids:
                        schema_ids[s.id] = w.register_schema(s.name, s.encoding, s.data)
                    channel_ids[m.channel_id] = w.register_channel(
                        c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), c.metadata)
                w.add_message(channel_ids[m.channel_id], m.log_time, m.data, m.publish_time,
                              m.sequence)
                topic, msgtype = source.topic_type(m.channel_id)
                t = topics.setdefault(topic, {'name': topic, 'count': 0, 'type': msgtype})
                t['count'] += 1
                count += 1
                start = m.log_time if start is None else min(start, m.log_time)
                end = m.log_time if end is None else max(end, m.log_time)
            w.finish()
        any_truncated |= source.truncated
        tmp.replace(src)
        file_rows.append({'path': src.name, 'count': count, 'start': start or 0,
                          'end': end or 0})
    write_metadata(bag_dir, file_rows, list(topics.values()), compression='')
    return RepairReport(files=len(files), messages=sum(r['count'] for r in file_rows),
                        per_topic={k: v['count'] for k, v in topics.items()},
                        truncated=any_truncated)
