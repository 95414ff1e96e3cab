"""OpenSim .mot/.sto GRF files: a header ending in 'endheader', then tab-separated columns.

The vertical axis of OpenSim is y: the vertical force of each plate is the column whose name ends
in 'force_vy' (e.g. ground_force_vy, 1_ground_force_vy, r_ground_force_vy). Several plates (or a
left/right split) are summed unless ``column`` picks one. Force is taken as N; a header line
'units=kN' (not standard, but seen) scales by 1000.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from grf_modal.errors import DataError
from grf_modal.io.recording import Recording


def read_mot(path, *, column: str | None = None, vertical_suffix: str = 'force_vy') -> Recording:
    path = Path(path)
    lines = path.read_text(errors='replace').splitlines()
    try:
        end = next(i for i, line in enumerate(lines) if line.strip().lower() == 'endheader')
    except StopIteration:
        raise DataError(f'{path}: no endheader line: not an OpenSim .mot/.sto file') from None
    scale = 1.0
    for line in lines[:end]:
        if line.replace(' ', '').lower() == 'units=kn':
            scale = 1000.0
    names = lines[end + 1].split()
    if 'time' not in names:
        raise DataError(f'{path}: no time column (columns: {" ".join(names)})')
    if column is not None:
        if column not in names:
            raise DataError(f'{path}: no column {column!r}; pass --column with one of '
                            f'{" ".join(n for n in names if n != "time")}')
        picked = [column]
    else:
        picked = [n for n in names if n.endswith(vertical_suffix)]
        if not picked:
            raise DataError(f'{path}: no column ending in {vertical_suffix!r}; pass --column '
                            'to name the vertical force')
    try:
        data = np.array([[float(v) for v in line.split()] for line in lines[end + 2:]
                         if line.strip()])
    except ValueError as exc:
        raise DataError(f'{path}: bad data row ({exc})') from None
    if data.ndim != 2 or data.shape[1] != len(names):
        raise DataError(f'{path}: rows do not have {len(names)} columns')
    t = data[:, names.index('time')]
    fz = sum(data[:, names.index(n)] for n in picked) * scale
    return Recording(t=t, fz=np.asarray(fz, dtype=float), source=str(path))
