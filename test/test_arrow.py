"""Arrow tables built from buffers: pyarrow's own conversion of the same rows, without pandas."""
import subprocess
import sys

import pyarrow as pa
import pytest

from grf_modal.offline import arrow

KINDS = {'x': 'float64', 'n': 'int64', 'ok': 'bool', 's': 'string'}
ROWS = [{'x': 1.5, 'n': 3, 'ok': True, 's': 'ok'},
        {'x': None, 'n': None, 'ok': None, 's': None},
        {'x': float('nan'), 'n': -(2 ** 62), 'ok': False, 's': 'héllo, wörld'},
        {},
        {'x': -0.0, 'n': 0, 'ok': True, 's': ''}]


def test_columns_equal_pyarrows_conversion_with_nulls_apart_from_nan():
    built = arrow.table(ROWS, KINDS)
    built.validate(full=True)
    schema = pa.schema([('x', pa.float64()), ('n', pa.int64()), ('ok', pa.bool_()),
                        ('s', pa.string())])
    ref = pa.Table.from_pydict({k: [r.get(k) for r in ROWS] for k in KINDS}, schema=schema)
    assert built.schema.equals(schema)
    assert repr(built.to_pylist()) == repr(ref.to_pylist())      # NaN is not a null
    assert [built.column(k).null_count for k in KINDS] == [2, 2, 2, 2]


def test_an_empty_table_has_the_columns_and_no_rows():
    t = arrow.table([], KINDS)
    assert t.num_rows == 0 and t.column_names == list(KINDS)


def test_an_unknown_kind_is_refused():
    with pytest.raises(ValueError, match='kind must be one of'):
        arrow.column([1], 'float32')


def test_building_and_writing_a_table_imports_no_pandas():
    """pyarrow's own conversions import pandas (~0.2 s of a batch's start-up)."""
    rows = [r for r in ROWS if r.get('x') == r.get('x')]           # no NaN: a literal
    code = ('import sys, pyarrow as pa, pyarrow.parquet as pq; '
            'from grf_modal.offline import arrow; '
            f'pq.write_table(arrow.table({rows!r}, {KINDS!r}), pa.BufferOutputStream()); '
            'print("pandas" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == 'False'
