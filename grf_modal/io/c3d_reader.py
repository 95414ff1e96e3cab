"""C3D force platforms (the pure-Python `c3d` package): the vertical force of a plate's Fz
analog channel, scale and offsets applied: (raw - ANALOG:OFFSET) * ANALOG:SCALE * GEN_SCALE.

Which channel: FORCE_PLATFORM:CHANNEL (the 3rd row is Fz of each plate). Units: ANALOG:UNITS of
that channel ('N' or 'kN'); other or missing units are refused unless ``units`` is given.
Vertical sign: C3D plates usually measure Fz along their own axis pointing into the floor, so
loading reads negative; the sign is taken from the data (the direction of the largest loads)
unless ``vertical_sign`` (+1 or -1) is given. Several plates are summed unless ``plate`` picks
one (0-based).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from grf_modal.errors import DataError
from grf_modal.io.recording import Recording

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


def read_c3d(path, *, plate: int | None = None, units: str | None = None,
             vertical_sign: int | None = None) -> Recording:
    import c3d
    path = Path(path)
    try:
        with path.open('rb') as fh:
            reader = c3d.Reader(fh)
            fz_channels = _plates(reader, path)
            rate = float(reader.analog_rate)
            frames = [analog for _, _, analog in reader.read_frames(copy=True)]
            labels = [str(x).strip() for x in reader.analog_labels]
            group = reader.get('ANALOG')
            scale = np.asarray(group.get('SCALE').float_array, dtype=float).ravel()
            offset = np.asarray(group.get('OFFSET').int16_array, dtype=float).ravel()
            gen_scale = float(group.get('GEN_SCALE').float_value)
            try:
                unit_rows = [str(u).strip().upper() for u in
                             reader.get('ANALOG').get('UNITS').string_array]
            except (AttributeError, KeyError):
                unit_rows = []
    except (ValueError, OSError, EOFError, AssertionError) as exc:
        raise DataError(f'{path}: not a readable C3D file ({exc})') from None
    if not frames:
        raise DataError(f'{path}: no analog frames')
    raw = np.concatenate(frames, axis=1)               # (channels, samples), as stored
    analog = (raw - offset[:, None]) * (scale[:, None] * gen_scale)
    picked = list(range(len(fz_channels))) if plate is None else [plate]
    if any(p < 0 or p >= len(fz_channels) for p in picked):
        raise DataError(f'{path}: plate {plate} does not exist ({len(fz_channels)} plates)')
    total = np.zeros(analog.shape[1])
    for p in picked:
        ch = int(fz_channels[p])
        unit = (units or (unit_rows[ch] if ch < len(unit_rows) else '')).upper()
        if unit not in UNIT_SCALE:
            raise DataError(f'{path}: channel {labels[ch]!r} has units {unit or "(none)"!r}; '
                            "pass --units N or --units kN to read it")
        total += analog[ch] * UNIT_SCALE[unit]
    sign = vertical_sign
    if sign is None:
        big = total[np.abs(total) >= 0.5 * np.max(np.abs(total))]
        if big.size == 0 or np.max(np.abs(total)) == 0:
            raise DataError(f'{path}: no load on the plate to tell the vertical sign; pass '
                            '--vertical-sign 1 or -1')
        sign = 1 if np.median(big) > 0 else -1
    if sign not in (1, -1):
        raise DataError(f'vertical_sign must be +1 or -1, got {sign}')
    t = np.arange(total.size) / rate
    return Recording(t=t, fz=sign * total, source=str(path))
