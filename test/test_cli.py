"""The offline grf-modal command: outputs and one-line errors with exit code 2."""
import json
import re
import subprocess
import sys

import pytest

from grf_modal.io.recording import default_recording_path
from grf_modal.model.modal_model import PARAM_NAMES

DATA = str(default_recording_path())


def run(*args):
    return subprocess.run([sys.executable, '-m', 'grf_modal.cli', *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def test_the_package_version_is_the_installed_one_and_costs_no_import():
    """grf_modal.__version__ is looked up when asked for (importlib.metadata is ~40 ms of every
    process's start-up)."""
    code = ('import sys, grf_modal.cli; before = "importlib.metadata" in sys.modules; '
            'import grf_modal; from importlib.metadata import version; '
            'print(before, grf_modal.__version__ == version("grf_modal"))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout
    assert out.split() == ['False', 'True']


def test_fit_json_has_every_stance_with_the_parameter_keys(tmp_path):
    sim = tmp_path / 'lpm3.csv'
    assert run('simulate', 'lpm3_soft', '--out', sim, '--rate', 1000).returncode == 0
    out = run('fit', sim, '--json')
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert len(doc['stances']) == 1
    row = doc['stances'][0]
    for key in ('index', 'touchdown_s', 'liftoff_s', *PARAM_NAMES, 'nrmse_pct', 'fit_ms'):
        assert key in row
    assert row['nrmse_pct'] < 1.5


def test_fit_prints_a_row_per_stance_of_the_bundled_data(treadmill):
    out = run('fit', treadmill.source)
    assert out.returncode == 0
    table, runner = out.stdout.strip().split('\n\n')
    lines = table.splitlines()
    assert lines[0].split() == ['index', 'foot', 'touchdown_s', 'contact_ms', 'impact_N',
                                'active_N', 'fn1_hz', 'fn2_hz', 'zeta2', 'modes', 'nrmse_pct',
                                'fit_ms', 'status']
    assert len(lines) - 1 == 96                  # 94 full + 2 partial (flagged, not fitted)
    assert sum(' partial' in line for line in lines) == 2
    assert runner.startswith('body mass from the whole strides: ')
    assert [line.split(' (')[0] for line in runner.splitlines()[1:]] == ['runner, foot 1',
                                                                         'runner, foot 2']


def test_segment_lists_every_stance_with_flags_and_counters(treadmill):
    out = run('segment', treadmill.source, '--json')
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert len(doc['stances']) == 96 and doc['counters']['samples'] == treadmill.t.size
    partial = [s for s in doc['stances'] if not s['complete']]
    assert [s['flags'] for s in partial] == ['partial_start', 'partial_end']
    assert all(0.15 < s['contact_s'] < 0.3 for s in doc['stances'] if s['complete'])


def test_segment_thresholds_in_body_weights_find_the_same_stances(treadmill):
    """60/30 N as multiples of a 700 N body weight: the same 96 stances as the default."""
    out = run('segment', treadmill.source, '--json', '--body-weight', 700,
              '--touchdown', 60 / 700, '--liftoff', 30 / 700)
    assert out.returncode == 0, out.stderr
    default = json.loads(run('segment', treadmill.source, '--json').stdout)
    assert json.loads(out.stdout)['stances'] == default['stances']


def test_a_belt_under_one_foot_labels_every_stance_with_it():
    """--foot 2 on the example split-belt file's second belt: every whole stance is foot 2
    (by alternation, a belt's stances two step periods apart would read 1, 2, 1, ...)."""
    from grf_modal.ros.procs import ROOT
    belt = ROOT / 'data' / 'examples' / 'split_belt.csv'
    out = run('segment', belt, '--json', '--column', 'fz_belt2', '--foot', 2)
    assert out.returncode == 0, out.stderr
    feet = [s['foot'] for s in json.loads(out.stdout)['stances'] if s['complete']]
    assert len(feet) >= 10 and set(feet) == {2}


def test_modal_json_lists_eq87_eigenvalues():
    doc = json.loads(run('modal', 'azm5_soft', '--json').stdout)
    assert doc['eigenvalues'][0] == pytest.approx([-3.5, 10.95], abs=5e-3)
    assert [m['kind'] for m in doc['modes']][:3] == ['underdamped'] * 3


@pytest.mark.parametrize('args, message', [
    (('fit', '/no/such/file.csv'), 'no such file'),
    (('modal', 'nope'), "unknown model 'nope'"),
    (('modal', 'nigg_liu_soft'), 'nonlinear'),
    (('simulate', 'clark', '--out', 'x.csv', '--rate', '0'), '--rate must be > 0'),
    (('segment', '/no/such/file.csv'), 'no such file'),
    (('fit', DATA, '--touchdown', '10'),
     'liftoff must be > 0 and < touchdown'),
    (('segment', DATA, '--body-weight', '700'),
     '--body-weight needs --touchdown and --liftoff'),
])
def test_bad_input_is_one_line_and_exit_code_2(args, message):
    out = run(*args)
    assert out.returncode == 2
    assert message in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_missing_column_non_csv_and_no_stance(tmp_path):
    bad = tmp_path / 'bad.csv'
    bad.write_text('time_s,force\n0,1\n')
    assert 'missing column fz_N' in run('fit', bad).stderr
    binary = tmp_path / 'bin.csv'
    binary.write_bytes(b'\xff\xfe\x00\x01' * 100)
    assert run('fit', binary).returncode == 2
    flat = tmp_path / 'flat.csv'
    flat.write_text('time_s,fz_N\n' + ''.join(f'{i / 1000},0.0\n' for i in range(500)))
    out = run('fit', flat)
    assert out.returncode == 2 and 'no complete stance' in out.stderr


def test_a_bad_csv_row_is_one_warning_line_and_strict_refuses_the_file(tmp_path):
    from grf_modal.ros.procs import ROOT
    lines = (ROOT / 'test' / 'data' / 'treadmill_3s.csv').read_text().splitlines()
    lines[203] = 'oops,not-a-number'
    src = tmp_path / 'one_bad.csv'
    src.write_text('\n'.join(lines) + '\n')
    out = run('fit', src)
    assert out.returncode == 0
    assert out.stderr.strip() == f'warning: {src}: skipped 1 bad row (line 204)'
    strict = run('fit', src, '--strict')
    assert strict.returncode == 2 and f'{src.name}:204: bad row' in strict.stderr


def test_a_block_of_rows_logged_twice_is_one_warning_and_every_stance_is_fitted(tmp_path):
    """A logger wrote rows 1200-1207 of the 3 s recording again: `fit` drops them (the live
    segmenter's rule), says so on one line per reason and fits every stance; --strict
    refuses the file at the first such line."""
    from grf_modal.ros.procs import ROOT
    lines = (ROOT / 'test' / 'data' / 'treadmill_3s.csv').read_text().splitlines()
    src = tmp_path / 'twice.csv'
    src.write_text('\n'.join(lines[:1209] + lines[1201:1209] + lines[1209:]) + '\n')
    clean, out = run('fit', ROOT / 'test' / 'data' / 'treadmill_3s.csv', '--json'), \
        run('fit', src, '--json')
    assert out.returncode == 0
    assert out.stderr.strip().splitlines() == [
        f'warning: {src}: dropped 1 sample with duplicate stamps (line 1217)',
        f'warning: {src}: dropped 7 samples with stamps that ran backwards (lines 1210-1216)']
    stances = [(s['index'], s['touchdown_s'], s['G1']) for s in json.loads(out.stdout)['stances']]
    assert stances == [(s['index'], s['touchdown_s'], s['G1'])
                       for s in json.loads(clean.stdout)['stances']]
    strict = run('fit', src, '--strict')
    assert strict.returncode == 2 and f'{src.name}:1210: time_s does not increase' in strict.stderr


def test_report_writes_tables_summary_and_figures_parallel_equals_serial(tmp_path):
    from grf_modal.ros.procs import ROOT
    src = ROOT / 'test' / 'data' / 'treadmill_3s.csv'
    for workers in (1, 2):
        out = run('report', src, '--out', tmp_path / f'w{workers}', '--workers', workers)
        assert out.returncode == 0, out.stderr
        assert out.stderr == ''                   # no progress bar when not on a terminal
    for name in ('stances.csv', 'stances.json', 'summary.json', 'features.png', 'fig27.png',
                 'overlay.png', 'parameters.png'):
        assert (tmp_path / 'w2' / name).stat().st_size > 0
    one = json.loads((tmp_path / 'w1' / 'stances.json').read_text())['stances']
    two = json.loads((tmp_path / 'w2' / 'stances.json').read_text())['stances']

    def without_time(rows):
        return [{k: v for k, v in r.items() if k != 'fit_ms'} for r in rows]
    assert without_time(one) == without_time(two)
    assert len([s for s in one if s['status'] == 'ok']) == 9
    doc = json.loads((tmp_path / 'w1' / 'summary.json').read_text())
    assert doc['summary']['nrmse_pct']['n'] == 9 and doc['summary']['G1']['sd'] > 0


def test_report_summarises_each_foot_and_their_asymmetry(tmp_path):
    """Alternating feet: 9 stances give 5 + 4 (or 4 + 5); the symmetry index of contact time
    is 100 (foot 1 - foot 2) / their mean, from the per-foot means it reports."""
    from grf_modal.ros.procs import ROOT
    out = run('report', ROOT / 'test' / 'data' / 'treadmill_3s.csv', '--out', tmp_path)
    assert out.returncode == 0, out.stderr
    doc = json.loads((tmp_path / 'summary.json').read_text())
    n = [doc['feet'][f]['contact_s']['n'] for f in ('1', '2')]
    assert sorted(n) == [4, 5]
    a, b = (doc['feet'][f]['contact_s']['mean'] for f in ('1', '2'))
    assert doc['asymmetry_pct']['contact_s'] == pytest.approx(100 * (a - b) / (0.5 * (a + b)))
    assert abs(doc['asymmetry_pct']['contact_s']) < 10          # one runner, steady speed


def test_lpm_compare_reports_both_nrmse(tmp_path):
    from grf_modal.ros.procs import ROOT
    out = run('lpm-compare', ROOT / 'test' / 'data' / 'treadmill_3s.csv', '--model', 'lpm3_soft')
    assert out.returncode == 0, out.stderr
    last = out.stdout.strip().splitlines()[-1]
    assert last.startswith('median NRMSE: lpm3_soft')
    lpm, modal = [float(x) for x in re.findall(r'([0-9.]+) %', last)]
    assert modal < lpm                           # the modal model fits running GRFs better
