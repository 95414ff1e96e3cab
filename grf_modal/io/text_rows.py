"""Numeric rows of a delimited text file, read in blocks of lines in bounded memory.

Each block is parsed by numpy's C reader; a block holding a row that does not parse is read
again row by row, so that only that row is skipped (or, strict, refused with its line number).
A last line without its newline that does not parse is a file cut mid-row: skipped, and said.
"""
from __future__ import annotations

import csv
import io
import os

import numpy as np

from grf_modal.errors import DataError

BLOCK_BYTES = 1 << 21          # ~2 MB of text per block: ~50 000 rows of a 3-column CSV


class RowReader:
    """Iterate float blocks (rows x len(columns)) of the data lines of an open binary file.

    fh is positioned at the first data line, whose 1-based line number is first_line;
    delimiter None means whitespace. bytes_read counts what has been consumed; warnings() says
    what was skipped, in one line.
    """

    def __init__(self, fh, columns: list[int], *, first_line: int, delimiter: str | None,
                 name: str, strict: bool = False):
        self.fh, self.columns, self.delimiter = fh, columns, delimiter
        self.name, self.strict = name, strict
        self.first_line = first_line
        self.line = first_line               # number of the next unread line
        self.bytes_read = fh.tell()
        self.bad: list[int] = []             # the first bad line numbers (5 kept)
        self.n_bad = 0
        self.cut_line = 0                    # line number of a final row cut short, 0 = none

    def __iter__(self):
        rest = b''
        while True:
            chunk = self.fh.read(BLOCK_BYTES)
            if not chunk:
                break
            text = rest + chunk
            end = text.rfind(b'\n') + 1
            rest = text[end:]
            if end:
                yield from self._parse(text[:end], final=False)
        if rest.strip():
            yield from self._parse(rest, final=True)

    def _parse(self, raw: bytes, final: bool):
        self.bytes_read += len(raw)
        try:
            text = raw.decode()
        except UnicodeDecodeError as exc:
            line = self.line + raw.count(b'\n', 0, exc.start)    # the line of the bad byte
            cut = raw.rfind(b'\n', 0, exc.start) + 1
            self.bytes_read -= len(raw)
            if cut:                                  # the rows before it, then the error
                yield from self._parse(raw[:cut], final=False)
            raise DataError(f'{self.name}: not a text file (line {line})') from None
        lines = text.splitlines()
        first, self.line = self.line, self.line + len(lines)
        try:
            data = np.loadtxt(lines, delimiter=self.delimiter, usecols=self.columns, ndmin=2,
                              comments=None)
        except (ValueError, IndexError):
            data = self._rows(lines, first, final)
        if data.size:
            yield data

    def _rows(self, lines, first, final):
        out = []
        rows = (csv.reader(io.StringIO('\n'.join(lines))) if self.delimiter == ','
                else (line.split(self.delimiter) for line in lines))
        for k, row in enumerate(rows):
            lineno = first + k
            if not row or all(not c.strip() for c in row):
                continue
            try:
                out.append([float(row[i]) for i in self.columns])
            except (ValueError, IndexError):
                if final and k == len(lines) - 1:
                    self.cut_line = lineno
                    continue
                if self.strict:
                    raise DataError(f'{self.name}:{lineno}: bad row '
                                    f'{self._joined(row)!r}') from None
                self.n_bad += 1
                if len(self.bad) < 5:
                    self.bad.append(lineno)
        return np.asarray(out, dtype=float).reshape(-1, len(self.columns))

    def _joined(self, row):
        return (self.delimiter or ' ').join(row)

    def warnings(self) -> tuple[str, ...]:
        """One line for the skipped rows, one for a file cut mid-row (none if neither)."""
        out = []
        if self.n_bad:
            n = self.n_bad
            where = ', '.join(map(str, self.bad)) + (f', ... ({n - 5} more)' if n > 5 else '')
            out.append(f'{self.name}: skipped {n} bad row{"s" if n > 1 else ""} '
                       f'(line{"s" if n > 1 else ""} {where})')
        if self.cut_line:
            out.append(f'{self.name}: the file ends mid-row (line {self.cut_line}, skipped)')
        return tuple(out)


def recording_rows(stream, rows: RowReader, label: str):
    """Forward a text reader's rows as blocks, with its progress and warnings.

    forward(rows, label) for a RecordingStream's reader: its progress kept in stream.done/total
    (bytes), the rows' warnings and the dropped stamps' added to it at the end, and DataError
    when the file has no data row.
    """
    stream.total = os.fstat(rows.fh.fileno()).st_size
    n = 0
    dropped = DroppedStamps(rows.name)
    for data in forward(rows, label, dropped):
        stream.done = rows.bytes_read
        n += data.shape[0]
        yield data
    stream.warnings.extend(rows.warnings() + dropped.warnings())
    if not n:
        raise DataError(f'{rows.name}: no data rows')


class DroppedStamps:
    """Rows dropped because their time did not increase, by reason, with their lines.

    The reasons: 'duplicate' (equal to the last kept one) and 'backwards' (before it); the
    first 5 line ranges are kept.
    """

    REASONS = {'duplicate': 'duplicate stamps', 'backwards': 'stamps that ran backwards'}

    def __init__(self, name: str):
        self.name = name
        self.count = dict.fromkeys(self.REASONS, 0)
        self.ranges: dict[str, list[list[int]]] = {r: [] for r in self.REASONS}

    def add(self, reason: str, lines) -> None:
        self.count[reason] += len(lines)
        runs = self.ranges[reason]
        for line in lines:
            if runs and runs[-1][1] == line - 1:
                runs[-1][1] = line
            elif len(runs) < 5:
                runs.append([line, line])

    def warnings(self) -> tuple[str, ...]:
        out = []
        for reason, what in self.REASONS.items():
            n = self.count[reason]
            if n:
                where = ', '.join(f'{a}-{b}' if b > a else f'{a}' for a, b in self.ranges[reason])
                out.append(f'{self.name}: dropped {n} sample{"s" if n > 1 else ""} with '
                           f'{what} (line{"s" if n > 1 else ""} {where})')
        return tuple(out)


def forward(rows: RowReader, label: str, dropped: DroppedStamps):
    """Forward rows' blocks without the rows whose time is not after the last kept one.

    rows' blocks without the rows whose first column (time) is not after the last kept one
    (duplicate or backwards stamps, as the live segmenter drops them), each counted in dropped;
    rows.strict refuses the file with DataError at the first instead. Line numbers are exact
    where no row before them was skipped.
    """
    last, n = -np.inf, 0
    for data in rows:
        t = data[:, 0]
        before = np.maximum.accumulate(np.concatenate([[last], t]))[:-1]
        keep = t > before
        if not keep.all():
            bad = np.flatnonzero(~keep)
            if rows.strict:
                i = int(bad[0])
                raise DataError(f'{rows.name}:{rows.first_line + n + i}: {label} does not '
                                f'increase ({before[i]} then {t[i]})')
            lines = rows.first_line + n + bad
            equal = t[bad] == before[bad]
            dropped.add('duplicate', lines[equal].tolist())
            dropped.add('backwards', lines[~equal].tolist())
        n += data.shape[0]
        last = max(last, float(t[-1])) if t.size else last
        if keep.any():
            yield data if keep.all() else data[keep]
