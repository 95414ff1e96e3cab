"""Rows written as they come: the JSON is the document json.dump(indent=1) writes."""
import io
import json

import numpy as np

from grf_modal.io.results import JsonRows


def test_json_rows_are_laid_out_as_json_dump_lays_out_the_whole_document():
    rows = [{'index': 0, 'foot': 1, 'G1': 695.0191921881312, 'a1': np.float64(-0.045),
             'se_E2': float('nan'), 'big': 1e300, 'tiny': 5e-324, 'neg': -0.0, 'inf': np.inf,
             'ambiguous': False, 'prior': True, 'status': 'ok', 'flags': 'drift,ringing',
             'id_reason': 'mode 1 is "undamped" \\ a1 = 0\n', 'unicode': 'Zanetti – 2021 µ',
             'none': None},
            {},
            {'nested': {'a': [1, 2.5]}, 'n': 3}]
    out = io.StringIO()
    writer = JsonRows(out, {'source': 'x.csv', 'prior': 'trial'})
    for row in rows:
        writer.write(row)
    writer.close(counters={'samples': 10})
    expected = {'source': 'x.csv', 'prior': 'trial',
                'stances': [{k: (None if isinstance(v, float) and not np.isfinite(v) else v)
                             for k, v in r.items()} for r in rows],
                'counters': {'samples': 10}}
    assert out.getvalue() == json.dumps(expected, indent=1)
