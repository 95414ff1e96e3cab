"""A rosbag2 directory in MCAP storage, written with the mcap library directly.

Why not rosbags' Writer: it keeps the open ~1 MiB chunk and its file buffer in memory and writes
the index only on close, so a SIGKILL after seconds of recording leaves an empty file. Here each
chunk is closed and the file flushed every ``flush_period_s`` (zstd chunk compression, the mode
Foxglove and PlotJuggler read), so a killed recorder loses at most that much; ``repair_bag``
rebuilds the summary and metadata.yaml of such a bag. Messages are the CDR bytes as received.
``BagWriterThread`` writes them in a thread of its own, so a disk that stalls holds the writer
and not the thread that takes the messages from the middleware.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from dataclasses import field
from pathlib import Path
import threading
import time

from mcap.writer import CompressionType
from mcap.writer import Writer
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores
import yaml

from grf_modal.errors import BagError
from grf_modal.errors import stopped_by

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

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one CDR-serialized message received at log_time_ns, sent at publish_time_ns.

        (publish_time_ns: the log time where not given.)
        """
        t = self.topics[topic]
        self._writer.add_message(channel_id=t.channel_id, log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns if publish_time_ns is None
                                 else publish_time_ns, sequence=t.count)
        t.count += 1
        self._count += 1
        self._start = log_time_ns if self._start is None else min(self._start, log_time_ns)
        self._end = max(self._end, log_time_ns)
        self.flush_if_due()

    def flush_if_due(self) -> None:
        """Flush if flush_period_s has passed since the last flush."""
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


class BagWriterThread:
    """Write a BagWriter's messages in a thread of its own, in the order they were put.

    put() only queues, so the caller (the recorder's stream thread) never waits for the disk.
    The thread wakes every DRAIN_S, writes everything queued and flushes when flush_period_s
    has passed, idle or not (waking per message would cost a thread switch per batch). At most
    max_queued messages wait (a disk stalled that long): more are refused, counted in
    ``dropped``. A SIGKILL loses what is queued (<= DRAIN_S) and the unflushed chunk.
    """

    DRAIN_S = 0.02

    def __init__(self, bag: BagWriter, max_queued: int = 100_000):
        self.bag = bag
        self.path = bag.path
        self.max_queued = max_queued
        self.dropped = 0                     # messages refused: max_queued were waiting
        self._queued = 0                     # messages put and not yet written
        self._queue: deque = deque()         # (topic, messages); append/popleft are atomic
        self._count_lock = threading.Lock()  # _queued and dropped: put() and the thread
        self._lock = threading.Lock()        # the bag: the thread, add_topic, counts, close
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self, on_error) -> None:
        """Start the thread; on_error(text) if writing raises (the thread then ends)."""
        self._thread = threading.Thread(target=self._run, args=(on_error,), daemon=True,
                                        name='bag_writer')
        self._thread.start()

    def add_topic(self, name: str, msgtype: str, qos: str = '') -> None:
        """Register a topic (BagWriter.add_topic) before putting messages of it."""
        with self._lock:
            self.bag.add_topic(name, msgtype, qos)

    def put(self, topic: str, messages: list[tuple[bytes, int]]) -> bool:
        """Queue messages of topic; False if refused (queue full).

        Each (CDR bytes, log time ns) or (CDR bytes, log time ns, publish time ns).
        """
        with self._count_lock:
            if self._queued + len(messages) > self.max_queued:
                self.dropped += len(messages)
                return False
            self._queued += len(messages)
        self._queue.append((topic, messages))
        return True

    def counts(self) -> dict[str, int]:
        """Return the messages written per topic."""
        with self._lock:
            return self.bag.counts()

    def close(self, timeout_s: float) -> bool:
        """Write what is queued, then the summary; False if the thread did not end in time."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                return False
        with self._lock:
            self.bag.close()
        return True

    def _run(self, on_error) -> None:
        try:
            while not self._stop.wait(self.DRAIN_S):
                self._drain()
            self._drain()
        except BaseException as exc:     # the bag can no longer be written
            on_error(stopped_by('in its bag writer', exc))

    def _drain(self) -> None:
        with self._lock:
            while self._queue:
                topic, messages = self._queue.popleft()
                for data, *times in messages:
                    self.bag.write(topic, data, *times)
                with self._count_lock:
                    self._queued -= len(messages)
            self.bag.flush_if_due()
