"""The project CSV: a header row with time_s,fz_N[,fx_N,fy_N] (any order, more columns allowed).

Force columns may carry units _N or _kN (converted to N); fz is vertical, positive = loading.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from grf_modal.errors import DataError
from grf_modal.io.recording import Recording

_SCALES = {'N': 1.0, 'kN': 1000.0}


def _column(header, axis):
    for unit, scale in _SCALES.items():
        name = f'{axis}_{unit}'
        if name in header:
            return header.index(name), scale
    return None, 1.0


def read_csv(path, *, vertical: str = 'fz', strict: bool = False) -> Recording:
    """Read a project CSV; DataError names a missing column. A row that does not parse (a
    corrupt line, a missing value) is skipped and reported in Recording.warnings, one line for
    all of them (`skipped 1 bad row (line 203)`); strict=True refuses the file at the first."""
    path = Path(path)
    try:
        with path.open(newline='') as fh:
            rows = list(csv.reader(fh))
    except UnicodeDecodeError:
        raise DataError(f'{path}: not a text CSV file') from None
    if not rows:
        raise DataError(f'{path}: empty file')
    header = [h.strip() for h in rows[0]]
    if 'time_s' not in header:
        raise DataError(f'{path}: missing column time_s (header: {",".join(header)})')
    i_fz, s_fz = _column(header, vertical)
    if i_fz is None:
        raise DataError(f'{path}: missing column {vertical}_N (header: {",".join(header)})')
    i_t = header.index('time_s')
    extra = {axis: _column(header, axis) for axis in ('fx', 'fy') if axis != vertical}
    data, bad = [], []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        try:
            values = [float(row[i_t]), float(row[i_fz]) * s_fz]
            values += [float(row[i]) * s if i is not None else np.nan
                       for i, s in extra.values()]
        except (ValueError, IndexError):
            if strict:
                raise DataError(f'{path}:{lineno}: bad row {",".join(row)!r}') from None
            bad.append(lineno)
            continue
        data.append(values)
    if not data:
        raise DataError(f'{path}: no data rows')
    arr = np.asarray(data)
    t = arr[:, 0]
    if np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0))
        raise DataError(f'{path}:{i + 3}: time_s does not increase ({t[i]} then {t[i + 1]})')
    cols = {axis: arr[:, 2 + k] for k, axis in enumerate(extra)}
    warnings = ()
    if bad:
        where = ', '.join(map(str, bad[:5])) + (f', ... ({len(bad) - 5} more)' if len(bad) > 5
                                                else '')
        warnings = (f'{path}: skipped {len(bad)} bad row{"s" if len(bad) > 1 else ""} '
                    f'(line{"s" if len(bad) > 1 else ""} {where})',)
    return Recording(t=t, fz=arr[:, 1], source=str(path), warnings=warnings,
                     fx=cols.get('fx') if extra.get('fx', (None,))[0] is not None else None,
                     fy=cols.get('fy') if extra.get('fy', (None,))[0] is not None else None)


def write_csv(path, t, fz) -> None:
    """Write time_s,fz_N (the format read_csv reads)."""
    arr = np.column_stack([t, fz])
    np.savetxt(path, arr, delimiter=',', header='time_s,fz_N', comments='', fmt='%.6f')
