"""The project CSV: a header row with time_s,fz_N[,fx_N,fy_N] (any order, more columns allowed).

Force columns may carry units _N or _kN (converted to N); fz is vertical, positive = loading.
"""
from __future__ import annotations

import csv
from pathlib import Path
import re

import numpy as np

from grf_modal.errors import DataError
from grf_modal.io.recording import Block
from grf_modal.io.recording import Recording
from grf_modal.io.recording import RecordingStream
from grf_modal.io.text_rows import RowReader
from grf_modal.io.text_rows import recording_rows

_SCALES = {'N': 1.0, 'kN': 1000.0}


def _column(header, axis):
    for unit, scale in _SCALES.items():
        name = f'{axis}_{unit}'
        if name in header:
            return header.index(name), scale
    return None, 1.0


def _header(path: Path, fh) -> list[str]:
    try:
        first = fh.readline().decode()
    except UnicodeDecodeError:
        raise DataError(f'{path}: not a text CSV file') from None
    if not first.strip():
        raise DataError(f'{path}: empty file')
    return [h.strip() for h in next(csv.reader([first]))]


def csv_plates(path: Path) -> list[str]:
    """Name the vertical force columns of a project CSV (fz_N, fz_belt1_N, ...), in order."""
    with Path(path).open('rb') as fh:
        header = _header(path, fh)
    return [h for h in header if re.fullmatch(r'fz(_\w+?)?_k?N', h)]


def csv_blocks(stream, path, *, vertical: str = 'fz', column: str | None = None,
               strict: bool = False):
    """Read a project CSV in blocks (a RecordingStream's reader).

    Blocks of a project CSV (a RecordingStream's reader); DataError names a missing column.
    column picks the vertical force of one plate, e.g. fz_belt1 (or fz_belt1_N) of a split-belt
    treadmill's CSV, or sums several joined by '+' (fz_belt1_N+fz_belt2_N); default fz_N (or
    fz_kN). A row that does not parse (a corrupt line, a
    missing value) is skipped and reported in the stream's warnings, one line for all of them
    (`skipped 1 bad row (line 203)`); strict=True refuses the file at the first.
    """
    path = Path(path)
    with path.open('rb') as fh:
        header = _header(path, fh)
        if 'time_s' not in header:
            raise DataError(f'{path}: missing column time_s (header: {",".join(header)})')
        names = [vertical] if column is None else \
            [c.removesuffix('_N').removesuffix('_kN') for c in column.split('+')]
        found = [_column(header, n) for n in names]
        for n, (i, _) in zip(names, found):
            if i is None:
                raise DataError(f'{path}: missing column {n}_N (header: {",".join(header)})')
        extra = {axis: _column(header, axis) for axis in ('fx', 'fy') if axis not in names}
        extra = {axis: col for axis, col in extra.items() if col[0] is not None}
        columns = [header.index('time_s')] + [i for i, _ in found] + [i for i, _ in extra.values()]
        scales = np.array([1.0] + [s for _, s in found] + [s for _, s in extra.values()])
        rows = RowReader(fh, columns, first_line=2, delimiter=',', name=str(path), strict=strict)
        k = 1 + len(found)
        for data in recording_rows(stream, rows, 'time_s'):
            data = data * scales
            cols = dict(zip(extra, data[:, k:].T))
            fz = data[:, 1] if k == 2 else data[:, 1:k].sum(axis=1)
            yield Block(data[:, 0], fz, cols.get('fx'), cols.get('fy'))


def read_csv(path, **options) -> Recording:
    """Read the whole of a project CSV (see csv_blocks)."""
    return RecordingStream.of(csv_blocks, path, **options).collect()


def write_csv(path, t, fz) -> None:
    """Write time_s,fz_N (the format read_csv reads)."""
    arr = np.column_stack([t, fz])
    np.savetxt(path, arr, delimiter=',', header='time_s,fz_N', comments='', fmt='%.6f')
