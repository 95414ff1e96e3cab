"""grf-modal batch: many recordings to one Parquet dataset, locally or on a Dask cluster."""
import json
import os
from pathlib import Path
import shutil
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

from grf_modal.offline import batch
from grf_modal.io.csv_reader import write_csv
from grf_modal.ros.procs import ROOT
from grf_modal.synthetic import long_run

SHORT = ROOT / 'test' / 'data' / 'treadmill_3s.csv'
OPTIONS = {'prior': 'trial'}


@pytest.fixture
def recordings(tmp_path, treadmill):
    """Three different short recordings (tiles of the bundled trial), a corrupt file and a
    name that matches nothing."""
    d = tmp_path / 'in'
    (d / 'sub').mkdir(parents=True)
    for k in range(3):
        t, f = next(long_run(treadmill.t, treadmill.fz, 4.0, seed=k))
        write_csv(d / ('sub' if k == 2 else '.') / f'run{k}.csv', t, f)
    (d / 'broken.csv').write_text('this is not a recording\n')
    return d, [d, tmp_path / 'missing.csv']


def dataset(out: Path):
    return pq.read_table(out / 'stances').to_pylist()


def fit_rows(path):
    out = subprocess.run([sys.executable, '-m', 'grf_modal.cli', 'fit', '--json', str(path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)['stances']


def same(a: dict, b: dict) -> bool:
    """Equal rows but for the fit time (NaN and None both missing)."""
    def norm(v):
        return None if v is None or (isinstance(v, float) and np.isnan(v)) else v
    return all(norm(a.get(k)) == norm(b.get(k)) for k in b if k != 'fit_ms')


def test_batch_rows_are_grf_modal_fit_rows_and_a_bad_file_is_a_row(recordings, tmp_path):
    d, inputs = recordings
    out = tmp_path / 'out'
    files = batch.run_batch(inputs, out, options=OPTIONS, workers=2)
    by_source = {Path(f['source']).name: f for f in files}
    assert {k: v['status'] for k, v in by_source.items()} == {
        'run0.csv': 'ok', 'run1.csv': 'ok', 'run2.csv': 'ok', 'broken.csv': 'file_error',
        'missing.csv': 'file_error'}
    rows = dataset(out)
    for name in ('run0.csv', 'run1.csv', 'sub/run2.csv'):
        mine = [r for r in rows if r['source'] == str(d / name)]
        expected = fit_rows(d / name)
        assert len(mine) == len(expected) >= 10
        assert all(same(a, b) for a, b in zip(mine, expected))
    bad = [r for r in rows if r['source'].endswith('broken.csv')]
    assert len(bad) == 1 and bad[0]['status'] == 'file_error' and 'time_s' in bad[0]['error']
    assert (out / 'files.csv').read_text().count('\n') == 6


def test_a_recording_that_fails_half_way_keeps_its_rows_up_to_the_failure(tmp_path):
    """The bundled trial with a line that is not text at 70 % of it: batch gives the rows that
    `grf-modal fit` gives of the file cut just before that line (both passes of the trial
    prior over the stances before it), then its file_error row."""
    src = (ROOT / 'data' / 'dryft_treadmill' / 'dryft_treadmill_run_1000Hz.csv').read_bytes() \
        .split(b'\n')
    k = int(0.7 * len(src))
    broken, cut = tmp_path / 'broken.csv', tmp_path / 'cut.csv'
    broken.write_bytes(b'\n'.join(src[:k] + [b'\xff\xfe'] + src[k + 1:]))
    cut.write_bytes(b'\n'.join(src[:k]) + b'\n')
    out = tmp_path / 'out'
    files = batch.run_batch([broken], out, options=OPTIONS, workers=1)
    assert files[0]['status'] == 'file_error' and f'(line {k + 1})' in files[0]['error']
    rows = dataset(out)
    assert rows[-1]['status'] == 'file_error'
    expected = fit_rows(cut)
    assert len(rows) - 1 == len(expected) >= 50
    assert all(same(a, b) for a, b in zip(rows[:-1], expected))


def test_resume_skips_content_already_in_the_output_whatever_its_name(recordings, tmp_path):
    d, _ = recordings
    out = tmp_path / 'out'
    batch.run_batch([d / 'run0.csv'], out, options=OPTIONS, workers=1)
    shutil.copy(d / 'run0.csv', d / 'renamed.csv')
    seen = []
    batch.run_batch([d / 'renamed.csv', d / 'run1.csv'], out, options=OPTIONS, workers=1,
                    resume=True, progress=lambda s, n, total: seen.append(total))
    assert seen[0] == 1                       # only run1.csv was new
    fresh = tmp_path / 'fresh'
    batch.run_batch([d / 'run0.csv', d / 'run1.csv'], fresh, options=OPTIONS, workers=2)
    assert pq.read_table(out / 'summary.parquet').to_pandas().equals(
        pq.read_table(fresh / 'summary.parquet').to_pandas())
    with pytest.raises(batch.GrfModalError, match='--resume'):
        batch.run_batch([d / 'run1.csv'], out, options=OPTIONS)


def test_a_worker_that_dies_is_retried_once_then_reported(recordings, tmp_path, monkeypatch):
    """A recording whose process dies once is analysed on its retry; one whose process dies
    every time is reported as worker_died; the others' rows are intact."""
    d, _ = recordings
    real = batch.analyse_file
    marker = tmp_path / 'died_once'

    def flaky(path, out, options, attempt=1):
        if path.endswith('run0.csv') and not marker.exists():
            marker.touch()
            os._exit(3)
        if path.endswith('run1.csv'):
            os._exit(4)
        return real(path, out, options, attempt)
    monkeypatch.setattr(batch, 'analyse_file', flaky)       # inherited by the forked workers
    files = batch.run_batch([d / 'run0.csv', d / 'run1.csv', d / 'sub'], tmp_path / 'out',
                            options=OPTIONS, workers=2)
    status = {Path(f['source']).name: (f['status'], f['attempts']) for f in files}
    assert status == {'run0.csv': ('ok', 2), 'run1.csv': ('worker_died', 2),
                      'run2.csv': ('ok', 1)}
    sources = {r['source'] for r in dataset(tmp_path / 'out')}
    assert sources == {str(d / 'run0.csv'), str(d / 'sub' / 'run2.csv')}


def test_a_dask_cluster_gives_the_same_rows(recordings, tmp_path):
    from dask.distributed import LocalCluster
    d, _ = recordings
    inputs = [d / 'run0.csv', d / 'broken.csv']
    batch.run_batch(inputs, tmp_path / 'local', options=OPTIONS, workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        batch.run_batch(inputs, tmp_path / 'dask', options=OPTIONS,
                        scheduler=cluster.scheduler_address)
    local, remote = dataset(tmp_path / 'local'), dataset(tmp_path / 'dask')
    key = (lambda r: (r['source'], r['index']))
    local, remote = sorted(local, key=key), sorted(remote, key=key)
    assert len(local) == len(remote) > 10
    assert all(same(a, b) for a, b in zip(remote, local))
    tables = [pq.read_table(tmp_path / d / 'summary.parquet').to_pandas()
              for d in ('local', 'dask')]
    assert len(tables[0]) == 2 and tables[0].equals(tables[1])


def test_inputs_expand_directories_globs_and_bags(tmp_path):
    (tmp_path / 'a' / 'b').mkdir(parents=True)
    for name in ('a/x.csv', 'a/b/y.mot', 'a/notes.txt'):
        (tmp_path / name).write_text('')
    shutil.copytree(ROOT / 'bags' / 'sample_treadmill_3s', tmp_path / 'a' / 'bag')
    found = batch.expand([tmp_path / 'a', str(tmp_path / 'a' / '*.csv')])
    assert found == [str(tmp_path / 'a' / 'b' / 'y.mot'), str(tmp_path / 'a' / 'bag'),
                     str(tmp_path / 'a' / 'x.csv')]


def test_batch_cli_says_how_many_and_where(tmp_path):
    out = subprocess.run([sys.executable, '-m', 'grf_modal.cli', 'batch', str(SHORT),
                          '--out', str(tmp_path / 'o')], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert '1 recordings analysed now' in out.stdout and 'stances/min' in out.stdout
    assert len(dataset(tmp_path / 'o')) == len(fit_rows(SHORT))
