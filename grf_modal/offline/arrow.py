"""Arrow tables from rows of Python values, built from numpy buffers.

pyarrow's own conversions (``pa.array``, ``Table.from_pydict``) import pandas to check whether
a value is one of its types: ~0.2 s of every process that writes a table, the start-up of a
batch included. Columns assembled from buffers (validity bitmap, values, string offsets) are
the same arrays and never touch pandas. A None is a null; a float NaN stays a NaN.
"""
from __future__ import annotations

import numpy as np

KINDS = ('float64', 'int64', 'bool', 'string')


def _validity(values):
    present = np.fromiter((v is not None for v in values), bool, len(values))
    return present, np.packbits(present, bitorder='little')


def column(values, kind: str):
    """Make a pyarrow Array of kind (one of KINDS) from Python values or None."""
    import pyarrow as pa
    n = len(values)
    present, bitmap = _validity(values)
    if kind == 'string':
        data = [str(v).encode() if v is not None else b'' for v in values]
        offsets = np.zeros(n + 1, dtype=np.int32)
        np.cumsum([len(d) for d in data], out=offsets[1:])
        return pa.Array.from_buffers(pa.string(), n, [pa.py_buffer(bitmap),
                                                      pa.py_buffer(offsets),
                                                      pa.py_buffer(b''.join(data))])
    if kind == 'bool':
        bits = np.packbits(np.fromiter((bool(v) for v in values), bool, n), bitorder='little')
        return pa.Array.from_buffers(pa.bool_(), n, [pa.py_buffer(bitmap), pa.py_buffer(bits)])
    if kind not in ('float64', 'int64'):
        raise ValueError(f'kind must be one of {KINDS}, got {kind!r}')
    data = np.array([v if v is not None else 0 for v in values], dtype=kind)
    return pa.Array.from_buffers(getattr(pa, kind)(), n,
                                 [pa.py_buffer(bitmap), pa.py_buffer(data)])


def table(rows, kinds: dict[str, str]):
    """Make a pyarrow Table with a column per key of kinds, from rows.

    A pyarrow Table with a column per key of kinds (name -> kind), in its order, from rows
    (dicts; a missing key is a null).
    """
    import pyarrow as pa
    return pa.Table.from_arrays([column([r.get(name) for r in rows], kind)
                                 for name, kind in kinds.items()], names=list(kinds))
