"""A rosbag2 directory in MCAP storage, written with the mcap library directly.

Why not rosbags' Writer: it keeps the open ~1 MiB chunk and its file buffer in memory and writes
the index only on close, so a SIGKILL after seconds of recording leaves an empty file. Here each
chunk is closed and the file flushed every ``flush_period_s`` (zstd chunk compression, the mode
Foxglove and PlotJuggler read), so a killed recorder loses at most that much; ``repair_bag``
rebuilds the summary and metadata.yaml of such a bag. Messages are the CDR bytes as received.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
from pathlib import Path
import time

from mcap.writer import CompressionType
from mcap.writer import Writer
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores
import yaml

from grf_modal.errors import BagError

METADATA = 'metadata.yaml'
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def ros2msg_schema(msgtype: str) -> bytes:
    """Return the ros2msg schema text (the type and its dependencies) of a Jazzy message type."""
    try:
        text, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
    except Exception as exc:   # rosbags raises its own error types for unknown types
        raise BagError(f'unknown message type {msgtype!r}: {exc}') from None
    return text.encode()


@dataclass
class _Topic:
    name: str
    msgtype: str
    channel_id: int
    count: int = 0
    qos: str = ''


def write_metadata(path: Path, files: list[dict], topics: list[dict], compression: str) -> None:
    """rosbag2 metadata.yaml (version 9) for an MCAP bag directory."""
    start = min((f['start'] for f in files if f['count']), default=0)
    end = max((f['end'] for f in files if f['count']), default=0)
    info = {
        'version': 9,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f['count'] for f in files),
        'topics_with_message_count': [
            {'topic_metadata': {'name': t['name'], 'type': t['type'],
                                'serialization_format': 'cdr',
                                'offered_qos_profiles': t.get('qos', ''),
                                'type_description_hash': ''},
             'message_count': t['count']} for t in topics],
        'compression_format': compression,
        'compression_mode': '',
        'relative_file_paths': [f['path'] for f in files],
        'files': [{'path': f['path'], 'starting_time': {'nanoseconds_since_epoch': f['start']},
                   'duration': {'nanoseconds': f['end'] - f['start']},
                   'message_count': f['count']} for f in files],
        'custom_data': {},
        'ros_distro': 'jazzy',
    }
    (path / METADATA).write_text(yaml.safe_dump({'rosbag2_bagfile_information': info},
                                                sort_keys=False))


@dataclass
class BagWriter:
    """Write serialized messages to ``path`` (a new directory) as <name>_0.mcap + metadata."""

    path: Path
    flush_period_s: float = 0.5
    chunk_size: int = 256 * 1024
    topics: dict = field(default_factory=dict)

    def __post_init__(self):
        self.path = Path(self.path)
        if self.path.exists():
            raise BagError(f'{self.path} exists; a bag needs a new directory')
        self.path.mkdir(parents=True)
        self.file_name = f'{self.path.name}_0.mcap'
        self._fh = (self.path / self.file_name).open('wb')
        self._writer = Writer(self._fh, chunk_size=self.chunk_size,
                              compression=CompressionType.ZSTD)
        self._writer.start(profile='ros2', library='grf_modal')
        self._last_flush = time.monotonic()
        self._start = None
        self._end = 0
        self._count = 0
        self._closed = False

    def add_topic(self, name: str, msgtype: str, qos: str = '') -> None:
        """Register a topic before writing to it."""
        if name in self.topics:
            return
        schema = self._writer.register_schema(name=msgtype, encoding='ros2msg',
                                              data=ros2msg_schema(msgtype))
        channel = self._writer.register_channel(topic=name, message_encoding='cdr',
                                                schema_id=schema)
        self.topics[name] = _Topic(name, msgtype, channel, qos=qos)

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Append one CDR-serialized message received at log_time_ns."""
        t = self.topics[topic]
        self._writer.add_message(channel_id=t.channel_id, log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns, sequence=t.count)
        t.count += 1
        self._count += 1
        self._start = log_time_ns if self._start is None else min(self._start, log_time_ns)
        self._end = max(self._end, log_time_ns)
        if time.monotonic() - self._last_flush >= self.flush_period_s:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and flush the file: what is written survives a SIGKILL."""
        self._writer.flush()
        self._last_flush = time.monotonic()

    def counts(self) -> dict[str, int]:
        return {name: t.count for name, t in self.topics.items()}

    def close(self) -> None:
        """Write the MCAP summary and metadata.yaml (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._writer.finish()
        self._fh.close()
        write_metadata(
            self.path,
            [{'path': self.file_name, 'start': self._start or 0, 'end': self._end,
              'count': self._count}],
            [{'name': t.name, 'type': t.msgtype, 'count': t.count, 'qos': t.qos}
             for t in self.topics.values()], compression='')
