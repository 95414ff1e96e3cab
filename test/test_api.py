"""The Python API: grf_modal.analyse / read / fit_stance / identify, imported only when used."""
import json
import subprocess
import sys

import numpy as np

import grf_modal
from grf_modal.io.schema import ROW_COLUMNS
from grf_modal.ros.procs import ROOT

DATA = ROOT / 'test' / 'data' / 'treadmill_3s.csv'


def test_import_grf_modal_loads_no_numpy():
    code = 'import sys, grf_modal; print("numpy" in sys.modules, sorted(grf_modal.__all__))'
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "False ['analyse', 'fit_stance', 'identify', 'read', 'study']"


def test_analyse_gives_the_rows_of_fit_json_as_a_dataframe():
    table = grf_modal.analyse(DATA)
    assert list(table.columns) == list(ROW_COLUMNS)
    cli = subprocess.run([sys.executable, '-m', 'grf_modal.cli', 'fit', str(DATA), '--json'],
                         capture_output=True, text=True, check=True).stdout
    stances = json.loads(cli)['stances']
    assert len(table) == len(stances)
    for row, want in zip(table.to_dict('records'), stances):
        for key in ('index', 'touchdown_s', 'G1', 'w2', 'nrmse_pct', 'prior_reason', 't0_s'):
            got = row[key]
            assert got == want[key] or (want[key] is None and got != got), key


def test_read_fit_and_identify_one_stance():
    rec = grf_modal.read(DATA)
    assert rec.t.size > 0 and np.all(np.diff(rec.t) > 0)
    table = grf_modal.analyse(rec, prior='none')
    row = table[table.status == 'ok'].iloc[0]
    window = (rec.t >= row.t0_s) & (rec.t <= row.t1_s)
    fit = grf_modal.fit_stance(rec.t[window], rec.fz[window] - row.offset_N)
    assert abs(fit.nrmse_pct - row.nrmse_pct) < 1e-9
    body = grf_modal.identify(fit.params, fit.modes_used)
    assert body.kind == row.id_model


def test_the_python_blocks_of_the_readme_and_docs_python_run_as_written(tmp_path):
    """Every ```python block of README.md and docs/python.md, in order, in one interpreter,
    from a directory that has the repository's data/ and test/ (as its root has)."""
    import os
    import re
    for name in ('data', 'test'):
        os.symlink(ROOT / name, tmp_path / name)
    for doc in ('README.md', 'docs/python.md'):
        code = '\n'.join(re.findall(r'```python\n(.*?)```', (ROOT / doc).read_text(), re.S))
        assert code, doc
        out = subprocess.run([sys.executable, '-c', code], cwd=tmp_path, capture_output=True,
                             text=True, timeout=300, env={**os.environ, 'MPLBACKEND': 'Agg'})
        assert out.returncode == 0, f'{doc}:\n{out.stderr}'
    assert (tmp_path / 'fn2_over_time.png').stat().st_size > 10_000
