"""OpenSim .mot/.sto GRF files: a header ending in 'endheader', then tab-separated columns.

The vertical axis of OpenSim is y: the vertical force of each plate is the column whose name ends
in 'force_vy' (e.g. ground_force_vy, 1_ground_force_vy, r_ground_force_vy). Several plates (or a
left/right split) are summed unless ``column`` picks one. Force is taken as N; a header line
'units=kN' (not standard, but seen) scales by 1000.
"""
from __future__ import annotations

from pathlib import Path

from grf_modal.errors import DataError
from grf_modal.io.recording import Block
from grf_modal.io.recording import Recording
from grf_modal.io.recording import RecordingStream
from grf_modal.io.text_rows import RowReader
from grf_modal.io.text_rows import recording_rows


def _names(path: Path, fh) -> tuple[list[str], list[str], int]:
    """Read the header: (its lines, the column names, the line number of the names)."""
    head, lineno = [], 0
    for raw in fh:
        lineno += 1
        line = raw.decode(errors='replace').strip()
        if line.lower() == 'endheader':
            break
        head.append(line)
    else:
        raise DataError(f'{path}: no endheader line: not an OpenSim .mot/.sto file')
    return head, fh.readline().decode(errors='replace').split(), lineno + 1


def mot_plates(path: Path, vertical_suffix: str = 'force_vy') -> list[str]:
    """Name the vertical force columns (one per plate) of an OpenSim GRF file, in order."""
    with Path(path).open('rb') as fh:
        return [n for n in _names(path, fh)[1] if n.endswith(vertical_suffix)]


def mot_blocks(stream, path, *, column: str | None = None,
               vertical_suffix: str = 'force_vy', strict: bool = False):
    """Blocks of an OpenSim GRF file (a RecordingStream's reader).

    Rows that do not parse are skipped and reported in one warning line (strict=True refuses
    the file at the first).
    """
    path = Path(path)
    with path.open('rb') as fh:
        head, names, lineno = _names(path, fh)
        scale = 1000.0 if any(h.replace(' ', '').lower() == 'units=kn' for h in head) else 1.0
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
                raise DataError(f'{path}: no column ending in {vertical_suffix!r}; pass '
                                '--column to name the vertical force')
        columns = [names.index('time')] + [names.index(n) for n in picked]
        rows = RowReader(fh, columns, first_line=lineno + 1, delimiter=None, name=str(path),
                         strict=strict)
        for data in recording_rows(stream, rows, 'time'):
            yield Block(data[:, 0], data[:, 1:].sum(axis=1) * scale)


def read_mot(path, **options) -> Recording:
    """Read the whole of an OpenSim GRF file (see mot_blocks)."""
    return RecordingStream.of(mot_blocks, path, **options).collect()
