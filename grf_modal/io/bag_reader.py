"""Read bags (ours or rosbag2's, split or not) with rosbags, in bounded memory.

Reading bags (ours or rosbag2's, split or not) with rosbags: raw messages in log-time order, and
force_plate/wrench as recording blocks, both in bounded memory.
"""
from __future__ import annotations

import heapq
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores

from grf_modal.errors import BagError
from grf_modal.errors import CodecError
from grf_modal.errors import DataError
from grf_modal.io.bag_repair import McapRecords
from grf_modal.io.recording import Block
from grf_modal.io.recording import Recording
from grf_modal.io.recording import RecordingStream
from grf_modal.io.wrench_cdr import unpack_stamp_fz
from grf_modal.stamps import NS

WRENCH_TOPIC = 'force_plate/wrench'


def _bag_dir(path: Path) -> Path:
    return path if path.is_dir() else path.parent


def open_reader(path) -> AnyReader:
    """Open an AnyReader over a bag directory; BagError with the reason otherwise."""
    path = _bag_dir(Path(path))
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY))
        reader.open()
    except Exception as exc:   # rosbags raises several error types for broken bags
        raise BagError(f'{path}: cannot open bag ({exc}); if a recorder died writing it, '
                       'run grf-modal bag-repair on it') from None
    return reader


def iter_raw(path, topics=None):
    """Yield (topic, msgtype, log_time_ns, cdr bytes) in log-time order."""
    reader = open_reader(path)
    try:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, stamp, data in reader.messages(connections=conns):
            yield conn.topic, conn.msgtype, stamp, data
    finally:
        reader.close()


def labelled_arrays(path, topic: str):
    """Yield (dims, data) of a bag's Float64MultiArray messages on topic, in log-time order.

    dims as (label, size, offset), for grf_modal.io.codec's decoders; rosbags' CDR decoder.
    """
    from rosbags.typesys import get_typestore
    from rosbags.typesys import Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    for _, msgtype, _, data in RawBag(path, [topic]):
        msg = store.deserialize_cdr(data, msgtype)
        yield [(d.label, int(d.size), int(d.stride)) for d in msg.layout.dim], msg.data


def one_line(text: str, limit: int = 160) -> str:
    """Return the first line of a library's message, at most limit characters.

    The first line of a library's message, at most limit characters: a reader's error can hold
    a whole message schema, a warning is one line.
    """
    lines = [x.strip() for x in str(text).splitlines() if x.strip()] or ['']
    first = lines[0] + (f' (+{len(lines) - 1} more lines)' if len(lines) > 1 else '')
    return first if len(first) <= limit else first[:limit - 3] + '...'


class RawBag:
    """The messages of a bag as (topic, msgtype, log_time_ns, cdr bytes), in log-time order.

    They are read one by one (memory does not grow with the bag). Where rosbags cannot open the
    bag (no metadata.yaml yet: a recorder still writing it or killed; a truncated file) or
    reads nothing although the MCAP holds messages (a metadata.yaml that disagrees with the
    file), the MCAP records are read directly up to the first broken one, of each file as long
    as it was when RawBag was made (a recorder still writing it does not make the read
    endless); warnings says so (one line, complete after the iteration).
    """

    def __init__(self, path, topics=None):
        self.path, self.topics = Path(path), topics
        p = self.path
        self.files = sorted(p.glob('*.mcap')) if p.is_dir() else [p] if p.is_file() else []
        self.sizes = [f.stat().st_size for f in self.files]
        self.warnings: list[str] = []
        self.done = 0

    def __iter__(self):
        self.warnings.clear()
        self.done = 0
        try:
            for record in iter_raw(self.path, self.topics):
                self.done += 1
                yield record
            if self.done or not self.files:
                return
            problem = 'rosbags read no message (does metadata.yaml disagree with the MCAP?)'
        except BagError as exc:
            if not self.files:
                raise
            problem = one_line(str(exc).replace(f'{_bag_dir(self.path)}: ', '', 1))
        sources = [McapRecords(f, size) for f, size in zip(self.files, self.sizes)]
        for record in heapq.merge(*map(self._salvaged, sources), key=lambda r: r[2]):
            self.done += 1
            yield record
        cut = any(s.truncated for s in sources)
        warning = (f'{self.path}: {problem}; read {self.done} messages from the MCAP records '
                   f'directly{" up to a truncated record" if cut else ""}; '
                   'grf-modal bag-repair rewrites its index and metadata.yaml')
        self.warnings.append(warning if self.done else warning.split('; read')[0])

    def connections(self) -> list[tuple[str, str]]:
        """Return (topic, msgtype) of every topic with messages.

        (topic, msgtype) of every topic with messages: from the bag's index, or where that
        cannot be read, from a pass over the MCAP records (keeping none of the messages).
        """
        try:
            reader = open_reader(self.path)
        except BagError:
            if not self.files:
                raise
            seen = {}
            for topic, msgtype, _, _ in self:
                seen.setdefault(topic, msgtype)
            return list(seen.items())
        try:
            return sorted({(c.topic, c.msgtype) for c in reader.connections if c.msgcount
                           and (self.topics is None or c.topic in self.topics)})
        finally:
            reader.close()

    def _salvaged(self, source: McapRecords):
        for m in source:
            known = source.topic_type(m.channel_id)
            if known is not None and (self.topics is None or known[0] in self.topics):
                yield known[0], known[1], m.log_time, m.data


REORDER = 4096       # messages held to put header stamps in order (a recorder's jitter)


def wrench_blocks(stream, path, *, topic: str = WRENCH_TOPIC, block: int = 65536):
    """Read force_plate/wrench of a bag in blocks (a RecordingStream's reader).

    Blocks of force_plate/wrench (or topic) of a bag (a RecordingStream's reader): header
    stamps (s), force (N). Header stamps are put in order within REORDER messages; a bag cut
    mid-chunk gives what precedes the cut, with a warning.
    """
    name = topic.lstrip('/')
    bag = RawBag(path)
    try:
        reader = open_reader(path)
        topics = sorted({c.topic for c in reader.connections})
        stream.total = sum(c.msgcount for c in reader.connections
                           if c.topic.lstrip('/') == name)
        reader.close()
    except BagError:
        topics = None             # unreadable index: the MCAP records say which topics exist
    if topics is not None and name not in {t.lstrip('/') for t in topics}:
        raise DataError(f'{path}: no topic {topic!r} (topics: {", ".join(topics)})')
    heap: list = []
    out_t, out_f, seen = [], [], False
    for rec_topic, msgtype, _, data in bag:
        if rec_topic.lstrip('/') != name:
            continue
        seen = True
        try:
            stamp, fz = unpack_stamp_fz(data)
        except CodecError:
            stream.warnings.append(f'{path}: a {msgtype} message on {rec_topic} does not '
                                   'decode as a WrenchStamped; skipped')
            continue
        heapq.heappush(heap, (stamp, bag.done, fz))
        if len(heap) > REORDER:
            _take(heap, out_t, out_f)
        stream.done = bag.done
        if len(out_t) >= block:
            yield _block(out_t, out_f)
    while heap:
        _take(heap, out_t, out_f)
    if out_t:
        yield _block(out_t, out_f)
    stream.warnings.extend(bag.warnings)
    if not seen:
        raise DataError(f'{path}: no topic {topic!r}')


def _take(heap, out_t, out_f):
    stamp, _, fz = heapq.heappop(heap)
    out_t.append(stamp)
    out_f.append(fz)


def _block(out_t, out_f) -> Block:
    t = np.array(out_t, dtype=np.int64)
    f = np.array(out_f, dtype=float)
    out_t.clear()
    out_f.clear()
    return Block(t // NS + (t % NS) * 1e-9, f)


def read_wrench_bag(path, **options) -> Recording:
    """force_plate/wrench (or topic) of a bag as a Recording (see wrench_blocks)."""
    return RecordingStream.of(wrench_blocks, path, **options).collect()
