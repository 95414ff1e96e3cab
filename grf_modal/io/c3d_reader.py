"""C3D force platforms: the vertical force of a plate's Fz analog channel.

C3D force platforms (the pure-Python `c3d` package): the vertical force of a plate's Fz analog
channel, scale and offsets applied: (raw - ANALOG:OFFSET) * ANALOG:SCALE * GEN_SCALE.

Which channel: FORCE_PLATFORM:CHANNEL (the 3rd row is Fz of each plate). Units: ANALOG:UNITS of
that channel ('N' or 'kN'); other or missing units are refused unless ``units`` is given.
Vertical sign: C3D plates usually measure Fz along their own axis pointing into the floor, so
loading reads negative; the sign is taken from the data (the direction of the largest loads)
unless ``vertical_sign`` (+1 or -1) is given. Several plates are summed unless ``plate`` picks
one (0-based). Read in blocks of frames, in bounded memory.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from grf_modal.errors import DataError
from grf_modal.errors import UnloadedError
from grf_modal.io.recording import Block
from grf_modal.io.recording import Recording
from grf_modal.io.recording import RecordingStream

UNIT_SCALE = {'N': 1.0, 'KN': 1000.0}


def _plates(reader, path):
    try:
        group = reader.get('FORCE_PLATFORM')
        channels = np.asarray(group.get('CHANNEL').int16_array, dtype=int)
    except (AttributeError, KeyError, TypeError):
        raise DataError(f'{path}: no FORCE_PLATFORM:CHANNEL parameter; not a force-plate '
                        'C3D file') from None
    # C3D stores CHANNEL as (6, plates) in column-major order: the flat sequence is plate by
    # plate, Fx Fy Fz Mx My Mz (1-based channel numbers)
    channels = channels.ravel().reshape(-1, 6)
    return channels[:, 2] - 1                # the Fz channel (0-based) of each plate


FRAMES_PER_BLOCK = 4096


def c3d_plates(path: Path) -> list[str]:
    """Name the force plates of a C3D file: their indices ('0', '1', ...)."""
    import c3d
    try:
        with Path(path).open('rb') as fh:
            return [str(i) for i in range(len(_plates(c3d.Reader(fh), path)))]
    except (ValueError, OSError, EOFError, AssertionError) as exc:
        raise DataError(f'{path}: not a readable C3D file ({exc})') from None


class _Plates:
    """The vertical force of the picked plates, frame block by frame block (N, as stored)."""

    def __init__(self, path: Path, plate, units):
        import c3d
        self.path, self.c3d = path, c3d
        try:
            with path.open('rb') as fh:
                reader = c3d.Reader(fh)
                fz_channels = _plates(reader, path)
                self.rate = float(reader.analog_rate)
                self.frames = int(reader.last_frame - reader.first_frame + 1)
                labels = [str(x).strip() for x in reader.analog_labels]
                group = reader.get('ANALOG')
                scale = np.asarray(group.get('SCALE').float_array, dtype=float).ravel()
                self.offset = np.asarray(group.get('OFFSET').int16_array, dtype=float).ravel()
                self.scale = scale * float(group.get('GEN_SCALE').float_value)
                try:
                    unit_rows = [str(u).strip().upper() for u in group.get('UNITS').string_array]
                except (AttributeError, KeyError):
                    unit_rows = []
        except (ValueError, OSError, EOFError, AssertionError) as exc:
            raise DataError(f'{path}: not a readable C3D file ({exc})') from None
        picked = list(range(len(fz_channels))) if plate is None else [plate]
        if any(p < 0 or p >= len(fz_channels) for p in picked):
            raise DataError(f'{path}: plate {plate} does not exist ({len(fz_channels)} plates)')
        self.channels, self.units = [], []
        for p in picked:
            ch = int(fz_channels[p])
            unit = (units or (unit_rows[ch] if ch < len(unit_rows) else '')).upper()
            if unit not in UNIT_SCALE:
                raise DataError(f'{path}: channel {labels[ch]!r} has units '
                                f'{unit or "(none)"!r}; pass --units N or --units kN to read it')
            self.channels.append(ch)
            self.units.append(UNIT_SCALE[unit])

    def __iter__(self):
        """Blocks of the summed vertical force of the picked plates (N)."""
        try:
            with self.path.open('rb') as fh:
                frames = []
                for _, _, analog in self.c3d.Reader(fh).read_frames(copy=True):
                    frames.append(analog)
                    if len(frames) == FRAMES_PER_BLOCK:
                        yield self._force(frames)
                        frames = []
                if frames:
                    yield self._force(frames)
        except (ValueError, OSError, EOFError, AssertionError) as exc:
            raise DataError(f'{self.path}: not a readable C3D file ({exc})') from None

    def _force(self, frames):
        raw = np.concatenate(frames, axis=1)            # (channels, samples), as stored
        total = np.zeros(raw.shape[1])
        for ch, unit in zip(self.channels, self.units):
            total += (raw[ch] - self.offset[ch]) * self.scale[ch] * unit
        return total


def _vertical_sign(plates: _Plates, path) -> int:
    """Return the sign (+1 or -1) of the plate's vertical force.

    +1 or -1: the sign of the median of the samples within half of the largest |force| (two
    more reads of the file: the largest, then counts of those samples by sign).
    """
    top = max((float(np.max(np.abs(f))) for f in plates), default=0.0)
    if top == 0:
        raise UnloadedError(f'{path}: no load on the plate to tell the vertical sign; pass '
                            '--vertical-sign 1 or -1')
    pos = neg = 0
    low_pos, high_neg = np.inf, -np.inf         # the big samples nearest zero, by sign
    for f in plates:
        big = f[np.abs(f) >= 0.5 * top]
        p, q = big[big > 0], big[big < 0]
        pos, neg = pos + p.size, neg + q.size
        low_pos = min(low_pos, p.min(initial=np.inf))
        high_neg = max(high_neg, q.max(initial=-np.inf))
    if pos != neg:
        return 1 if pos > neg else -1
    return 1 if low_pos + high_neg > 0 else -1     # an even count: the middle two's mean


def c3d_blocks(stream, path, *, plate: int | None = None, units: str | None = None,
               vertical_sign: int | None = None):
    """Blocks of a C3D file's force plates (a RecordingStream's reader).

    Without vertical_sign the file is read twice more first, to take the sign from the data.
    """
    if vertical_sign not in (None, 1, -1):
        raise DataError(f'vertical_sign must be +1 or -1, got {vertical_sign}')
    plates = _Plates(Path(path), plate, units)
    sign = vertical_sign or _vertical_sign(plates, path)
    stream.total, n = plates.frames, 0
    for f in plates:
        stream.done = n = n + f.size
        yield Block((n - f.size + np.arange(f.size)) / plates.rate, sign * f)
    if not n:
        raise DataError(f'{path}: no analog frames')


def read_c3d(path, **options) -> Recording:
    """Read the whole of a C3D file's plate force (see c3d_blocks)."""
    return RecordingStream.of(c3d_blocks, path, **options).collect()
