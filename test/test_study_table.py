"""A study in one command: plates and metadata through batch, the study table and figures."""
import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import grf_modal
from grf_modal.offline import batch
from grf_modal.offline.meta import read as read_meta
from grf_modal.ros.procs import ROOT
from grf_modal.synthetic import STUDY_SPEEDS
from grf_modal.synthetic import study_trial
from grf_modal.synthetic import write_study

SPLIT = ROOT / 'data' / 'examples' / 'split_belt.csv'
PATTERN = 's{subject}_v{speed}_r{repeat}'


def cli(*args, check=True):
    out = subprocess.run([sys.executable, '-m', 'grf_modal.cli', *map(str, args)],
                         capture_output=True, text=True, timeout=600)
    if check:
        assert out.returncode == 0, out.stderr
    return out


def fit_rows(path, *options):
    return json.loads(cli('fit', '--json', *options, path).stdout)['stances']


def same(a: dict, b: dict) -> bool:
    """Equal rows but for the fit time (NaN and None both missing)."""
    def norm(v):
        return None if v is None or (isinstance(v, float) and math.isnan(v)) else v
    return all(norm(a.get(k)) == norm(b.get(k)) for k in b if k != 'fit_ms')


@pytest.fixture(scope='module')
def study(tmp_path_factory):
    """The synthetic study (3 runners x 3 speeds x 2 repeats, split-belt) through batch."""
    root = tmp_path_factory.mktemp('study')
    write_study(root / 'in')
    batch.run_batch([root / 'in'], root / 'out', options={'prior': 'trial'}, workers=2,
                    meta=read_meta(name_pattern=PATTERN))
    return root, pd.read_parquet(root / 'out' / 'stances'), \
        pd.read_parquet(root / 'out' / 'summary.parquet')


def test_a_split_belt_file_gives_one_row_set_per_belt_equal_to_fit_column_foot(tmp_path):
    batch.run_batch([SPLIT], tmp_path / 'out', options={'prior': 'trial'}, workers=1)
    rows = pd.read_parquet(tmp_path / 'out' / 'stances')
    for column, foot in (('fz_belt1_N', 1), ('fz_belt2_N', 2)):
        mine = rows[rows['plate'] == column].sort_values('index').to_dict('records')
        expected = fit_rows(SPLIT, '--column', column, '--foot', foot)
        assert len(mine) == len(expected) >= 10
        assert all(same(a, b) for a, b in zip(mine, expected))
        assert {r['foot'] for r in mine} == {foot}


def test_plates_sum_and_named_plates(tmp_path):
    """--plates sum: the belts' sum is the file's one force; named: only those, their feet."""
    batch.run_batch([SPLIT], tmp_path / 'sum', options={'plates': 'sum'}, workers=1)
    summed = pd.read_parquet(tmp_path / 'sum' / 'stances')
    expected = fit_rows(SPLIT, '--column', 'fz_belt1_N+fz_belt2_N')
    assert set(summed['plate']) == {'sum'} and len(summed) == len(expected)
    assert all(same(a, b) for a, b in zip(summed.to_dict('records'), expected))
    batch.run_batch([SPLIT], tmp_path / 'one', options={'plates': 'fz_belt2_N:1'}, workers=1)
    one = pd.read_parquet(tmp_path / 'one' / 'stances')
    assert set(one['plate']) == {'fz_belt2_N'} and set(one['foot']) == {1}


def test_a_plate_a_file_lacks_fails_that_file_only(tmp_path):
    other = tmp_path / 'one_plate.csv'
    other.write_text(SPLIT.read_text().replace('fz_belt2_N', 'fz_other_N'))
    files = batch.run_batch([SPLIT, other], tmp_path / 'out', workers=1,
                            options={'plates': 'fz_belt1_N:1,fz_belt2_N:2'})
    status = {f['source']: (f['status'], f['error']) for f in files}
    assert status[str(SPLIT)] == ('ok', '')
    assert status[str(other)][0] == 'file_error' and "no plate 'fz_belt2_N'" in \
        status[str(other)][1]


def test_every_recording_and_foot_has_its_row_with_its_metadata(study):
    _, stances, summary = study
    assert len(summary) == 3 * len(STUDY_SPEEDS) * 2 * 2
    assert set(zip(summary['plate'], summary['foot'])) == {('fz_belt1_N', 1), ('fz_belt2_N', 2)}
    for _, r in summary.iterrows():
        name = f's{r["subject"]:g}_v{r["speed"]:g}_r{r["repeat"]:g}.csv'
        assert r['source'].endswith(name)
    assert stances['speed'].notna().all() and set(stances['subject']) == {0.0, 1.0, 2.0}


def test_each_summary_value_is_the_median_of_its_stance_rows(study):
    _, stances, summary = study
    for _, r in summary.iterrows():
        mine = stances[(stances['source'] == r['source']) & (stances['foot'] == r['foot'])
                       & (stances['status'] == 'ok')]
        assert r['n_stances'] == len(mine)
        for x in ('contact_s', 'active_peak_N', 'fn1_hz', 'impulse_Ns'):
            assert r[f'{x}_median'] == np.median(mine[x])
            assert r[f'{x}_ci_lo'] <= r[f'{x}_median'] <= r[f'{x}_ci_hi']
            assert r[f'{x}_q25'] <= r[f'{x}_median'] <= r[f'{x}_q75']


def test_the_synthetic_trends_with_speed_come_back_within_their_intervals(study):
    """The slope of contact time and of f_n1 on speed (subject as a covariate), fitted to the
    recordings' medians, holds the slope of the same fit to the truth within 2 standard
    errors, per foot."""
    _, _, summary = study
    truth = {(s, v, r): study_trial(s, v, r)[3] for s in range(3) for v in STUDY_SPEEDS
             for r in (1, 2)}
    for foot in (1, 2):
        g = summary[summary['foot'] == foot]
        X = np.column_stack([np.ones(len(g)), g['speed'], g['subject']])
        for x in ('contact_s', 'fn1_hz'):
            y = g[f'{x}_median'].to_numpy()
            b, *_ = np.linalg.lstsq(X, y, rcond=None)
            r = y - X @ b
            se = np.sqrt(r @ r / (len(y) - 3) * np.linalg.inv(X.T @ X)[1, 1])
            yt = [truth[(int(s), v, int(k))][foot][x]
                  for s, v, k in zip(g['subject'], g['speed'], g['repeat'])]
            bt, *_ = np.linalg.lstsq(X, np.array(yt), rcond=None)
            assert abs(b[1] - bt[1]) <= 2 * se, (foot, x, b[1], bt[1], se)


def test_the_summary_carries_the_runner_poles_of_each_plate(study):
    root, _, summary = study
    files = {f['source']: f for f in (json.loads(p.read_text())
                                      for p in (root / 'out' / 'files').glob('*.json'))}
    for _, r in summary.iterrows():
        plate = next(p for p in files[r['source']]['by_plate'] if p['plate'] == r['plate'])
        poles = plate['runner'][str(r['foot'])]['poles']
        assert r['runner_order'] == len(poles) >= 2
        assert [r[f'runner_fn{k}_hz'] for k in range(1, len(poles) + 1)] == \
            [p['fn_hz'] for p in poles]


def test_study_report_draws_every_feature_and_writes_the_table(study, tmp_path):
    root, _, summary = study
    out = cli('study-report', root / 'out', '--x', 'speed', '--by', 'subject', '--out',
              tmp_path / 'rep')
    assert 'figures' in out.stdout
    pngs = {p.stem for p in (tmp_path / 'rep').glob('*.png')}
    assert {'contact_s', 'fn1_hz', 'runner_fn1_hz', 'runner_fn2_hz'} <= pngs
    assert all((tmp_path / 'rep' / f'{p}.png').read_bytes()[:4] == b'\x89PNG' for p in pngs)
    table = (tmp_path / 'rep' / 'summary.md').read_text().splitlines()
    assert len(table[4:]) == len(summary) and all(line.startswith('| s') for line in table[4:])


def test_the_python_api_gives_batchs_tables(study, tmp_path):
    root, stances, summary = study
    mine = sorted((root / 'in').glob('s0_v3_r*.csv'))
    st, su = grf_modal.study(mine, meta_from_name=PATTERN, workers=1)
    assert su.reset_index(drop=True).equals(
        summary[summary['source'].isin(map(str, mine))].reset_index(drop=True))
    assert len(st) == stances['source'].isin(map(str, mine)).sum()


def test_bad_study_input_ends_with_one_line_and_exit_2_before_fitting(tmp_path):
    bad = tmp_path / 'meta.csv'
    bad.write_text('name,speed\nx,3\n')
    for args in (('--meta', bad), ('--meta-from-name', 'nothing_{subject}_here'),
                 ('--plates', 'fz_belt1_N:3')):
        out = cli('batch', SPLIT, '--out', tmp_path / 'o', *args, check=False)
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
        assert not (tmp_path / 'o').exists()


def test_metadata_files_missing_or_absent_are_listed_not_errors(tmp_path):
    meta = tmp_path / 'meta.csv'
    meta.write_text('file,speed,subject\nsplit_belt.csv,3.5,A\nnot_there.csv,4,B\n')
    other = ROOT / 'data' / 'examples' / 'trial.mot'
    files = batch.run_batch([SPLIT, other], tmp_path / 'out', options={}, workers=1,
                            meta=read_meta(meta))
    status = {f['source']: (f['status'], f['meta']) for f in files}
    assert status == {'not_there.csv': ('missing', 'ok'), str(SPLIT): ('ok', 'ok'),
                      str(other): ('ok', 'none')}
    rows = pd.read_parquet(tmp_path / 'out' / 'stances')
    assert set(rows[rows['source'] == str(SPLIT)]['speed']) == {3.5}
    summary = pd.read_parquet(tmp_path / 'out' / 'summary.parquet')
    mine = summary['source'] == str(SPLIT)
    assert set(summary[mine]['subject']) == {'A'} and summary[~mine]['subject'].isna().all()


def test_a_metadata_plates_column_gives_that_files_plates(tmp_path):
    """The metadata's plates column is that file's --plates: here belt 2 alone, as foot 1."""
    meta = tmp_path / 'meta.csv'
    meta.write_text('file,plates,speed\nsplit_belt,fz_belt2_N:1,4.5\n')
    batch.run_batch([SPLIT], tmp_path / 'out', options={}, workers=1, meta=read_meta(meta))
    rows = pd.read_parquet(tmp_path / 'out' / 'stances')
    assert set(rows['plate']) == {'fz_belt2_N'} and set(rows['foot']) == {1}
    assert set(rows['plates']) == {'fz_belt2_N:1'} and set(rows['speed']) == {4.5}


def test_a_plate_without_load_is_counted_empty_and_the_others_kept(tmp_path):
    """test/data/two_plates.c3d: plate 0 carries the stances (feet by alternation, as fit
    --plate 0 gives them), plate 1 nothing: the file is ok, one empty plate counted."""
    c3d = ROOT / 'test' / 'data' / 'two_plates.c3d'
    files = batch.run_batch([c3d], tmp_path / 'out', options={}, workers=1)
    assert [(f['status'], f['plates'], f['empty_plates']) for f in files] == \
        [('ok', '0:2,1:0', 1)]
    rows = pd.read_parquet(tmp_path / 'out' / 'stances').to_dict('records')
    expected = fit_rows(c3d, '--plate', '0')
    assert {r['plate'] for r in rows} == {'0'} and len(rows) == len(expected)
    assert all(same(a, b) for a, b in zip(rows, expected))
