"""Per-stance rows written as they come: a JSON object with a list of rows, and a CSV.

Both are complete, valid files after close(), whenever it comes (the end, an error, Ctrl-C).
"""
from __future__ import annotations

import csv
import json
from json.encoder import encode_basestring_ascii as _string   # as json.dumps quotes a str
import math


def finite(row: dict) -> dict:
    """Return row with non-finite floats as None (JSON has no NaN)."""
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in row.items()}


def _nested(value) -> str:
    """Format value as json.dump(indent=1) writes it one level down."""
    return json.dumps(value, indent=1).replace('\n', '\n ')


def _flat(row: dict, pad: str) -> str | None:
    """Format a row of scalars as json.dumps(indent=1) lays it out, or None.

    A row of scalars as json.dumps(indent=1) lays it out with its items at pad (its closing
    brace one space less), formatted as json formats each (~4x faster than the encoder's
    pure-Python indent path); None for anything else (empty, nested, non-str keys).
    """
    items = []
    for k, v in row.items():
        if v is None:
            text = 'null'
        elif v is True or v is False:
            text = 'true' if v else 'false'
        elif isinstance(v, float) and math.isfinite(v):
            text = float.__repr__(v)
        elif isinstance(v, int):
            text = int.__repr__(v)
        elif isinstance(v, str):
            text = _string(v)
        else:
            return None
        if not isinstance(k, str):
            return None
        items.append(f'{pad}{_string(k)}: {text}')
    return '{\n' + ',\n'.join(items) + f'\n{pad[:-1]}}}' if items else None


def ended_by(exc: BaseException) -> dict:
    """Say why an output closed early.

    What an output closed early says of why: {'interrupted': True} after Ctrl-C, {'error': the
    message} after an error.
    """
    if isinstance(exc, KeyboardInterrupt):
        return {'interrupted': True}
    return {'error': str(exc)} if isinstance(exc, Exception) else {}


class JsonRows:
    """A JSON object written row by row, laid out as json.dump(obj, indent=1).

    {head..., key: [rows...], tail...} written row by row, laid out as json.dump(obj, indent=1)
    lays it out.
    """

    def __init__(self, fh, head: dict, key: str = 'stances'):
        self.fh, self.n, self.closed = fh, 0, False
        fh.write('{\n' + ''.join(f' {json.dumps(k)}: {_nested(v)},\n' for k, v in
                                 head.items()) + f' {json.dumps(key)}: [')

    def write(self, row: dict) -> None:
        row = finite(row)
        text = _flat(row, '   ') or _nested(row).replace('\n', '\n ')
        self.fh.write(('\n  ' if self.n == 0 else ',\n  ') + text)
        self.n += 1

    def close(self, **tail) -> None:
        """End the list and the object, with tail's items after the list (once)."""
        if self.closed:
            return
        self.closed = True
        self.fh.write(('\n ]' if self.n else ']') + ''.join(
            f',\n {json.dumps(k)}: {_nested(v)}' for k, v in tail.items()) + '\n}')
        self.fh.flush()


class CsvRows:
    """A CSV of fixed columns written row by row (a missing value is an empty cell)."""

    def __init__(self, fh, columns):
        self.fh = fh
        self.writer = csv.DictWriter(fh, fieldnames=list(columns))
        self.writer.writeheader()

    def write(self, row: dict) -> None:
        self.writer.writerow(row)

    def close(self) -> None:
        self.fh.flush()
