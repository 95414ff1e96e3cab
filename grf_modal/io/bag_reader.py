"""Reading bags (ours or rosbag2's, split or not) with rosbags: raw messages in log-time order,
and force_plate/wrench as a Recording."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores

from grf_modal.errors import BagError
from grf_modal.io.bag_repair import salvage_mcap
from grf_modal.errors import DataError
from grf_modal.io.recording import Recording

WRENCH_TOPIC = 'force_plate/wrench'


def _bag_dir(path: Path) -> Path:
    return path if path.is_dir() else path.parent


def open_reader(path) -> AnyReader:
    """An opened AnyReader over a bag directory; BagError with the reason otherwise."""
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


def one_line(text: str, limit: int = 160) -> str:
    """The first line of a library's message, at most limit characters: a reader's error can
    hold a whole message schema, a warning is one line."""
    lines = [x.strip() for x in str(text).splitlines() if x.strip()] or ['']
    first = lines[0] + (f' (+{len(lines) - 1} more lines)' if len(lines) > 1 else '')
    return first if len(first) <= limit else first[:limit - 3] + '...'


def read_raw(path, topics=None) -> tuple[list, list[str]]:
    """(records as iter_raw gives them, warnings). Where rosbags cannot open the bag (no
    metadata.yaml yet: a recorder still writing it or killed; a truncated file) or reads nothing
    although the MCAP holds messages (a metadata.yaml that disagrees with the file), the MCAP
    records are read directly up to the first broken one, with a warning saying so."""
    path = Path(path)
    files = sorted(path.glob('*.mcap')) if path.is_dir() else [path] if path.is_file() else []
    try:
        records = list(iter_raw(path, topics))
        if records or not files:
            return records, []
        problem = 'rosbags read no message (does metadata.yaml disagree with the MCAP?)'
    except BagError as exc:
        if not files:
            raise
        problem = one_line(str(exc).replace(f'{_bag_dir(path)}: ', '', 1))
    records, truncated = [], False
    for f in files:
        schemas, channels, messages, cut = salvage_mcap(f)
        truncated |= cut
        for m in messages:
            c = channels.get(m.channel_id)
            if c is None or (topics is not None and c.topic not in topics):
                continue
            msgtype = schemas[c.schema_id].name if c.schema_id in schemas else ''
            records.append((c.topic, msgtype, m.log_time, m.data))
    records.sort(key=lambda r: r[2])
    warning = (f'{path}: {problem}; read {len(records)} messages from the MCAP records '
               f'directly{" up to a truncated record" if truncated else ""}; '
               'grf-modal bag-repair rewrites its index and metadata.yaml')
    return records, [warning] if records else [warning.split('; read')[0]]


def read_wrench_bag(path, *, topic: str = WRENCH_TOPIC) -> Recording:
    """force_plate/wrench (or topic) of a bag as a Recording: header stamps (s), force.z (N)."""
    reader = open_reader(path)
    try:
        wanted = [c for c in reader.connections if c.topic.lstrip('/') == topic.lstrip('/')]
        if not wanted:
            names = sorted({c.topic for c in reader.connections})
            raise DataError(f'{path}: no topic {topic!r} (topics: {", ".join(names)})')
        t, fz = [], []
        for conn, _, data in reader.messages(connections=wanted):
            msg = reader.deserialize(data, conn.msgtype)
            t.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
            fz.append(msg.wrench.force.z)
    finally:
        reader.close()
    t, fz = np.asarray(t), np.asarray(fz)
    order = np.argsort(t, kind='stable')
    return Recording(t=t[order], fz=fz[order], source=str(path))
