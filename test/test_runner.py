"""The runner model: the poles a foot's stances share, on simulated and real trials."""
import json
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from grf_modal.fit import runner
from grf_modal.fit import shared_poles
from grf_modal.io.recording import Block
from grf_modal.io.recording import default_recording_path
from grf_modal.io.recording import read_recording
from grf_modal.model.gravity import GRAVITY
from grf_modal.offline.analysis import analyse_stream
from grf_modal.offline.runners import TrialRunner
from grf_modal.synthetic import runner_trial

DATA = str(default_recording_path())
SHORT = str(Path(__file__).resolve().parent / 'data' / 'treadmill_3s.csv')


@pytest.fixture(scope='module')
def bundled():
    """`grf-modal fit --json` of the bundled real trial."""
    out = subprocess.run([sys.executable, '-m', 'grf_modal.cli', 'fit', '--json', DATA],
                         capture_output=True, text=True, timeout=300, check=True)
    return json.loads(out.stdout)


def _runner_of(t, f):
    runner = TrialRunner()
    results = list(analyse_stream([Block(t, f)], runner=runner))
    return runner, results


def test_a_simulated_trial_gives_back_its_order_and_shared_poles():
    """Two shared poles (21 Hz zeta 0.15, 36 Hz zeta 0.03), one dominant per foot, 0.25 %
    noise at 1 kHz: each foot's model has pole 1 per stance and both shared poles, within 2 %
    of their f_n and 0.02 of their damping."""
    t, f, truth = runner_trial('jog', rate_hz=1000.0, n_shared=2, noise_pct=0.25, seed=0)
    runner, _ = _runner_of(t, f)
    for foot in (1, 2):
        m = runner.models[foot]
        assert m.order == 3 and m.poles[0].varies
        shared = [p for p in m.poles if not p.varies]
        for p, (fn, zeta) in zip(shared, truth):
            assert abs(p.fn_hz / fn - 1) <= 0.02 and abs(p.zeta - zeta) <= 0.02


def test_a_trial_of_one_shared_pole_stops_at_order_2():
    """One shared pole at 21 Hz: the order stops at 2 (pole 1 and that pole)."""
    t, f, truth = runner_trial('jog', rate_hz=1000.0, n_shared=1, noise_pct=0.25, seed=1)
    runner, _ = _runner_of(t, f)
    assert [runner.models[foot].order for foot in (1, 2)] == [2, 2]


def test_the_bundled_trial_has_poles_near_21_and_36_hz_under_both_feet(bundled):
    """Both feet: a shared pole within 15 % of 21 Hz and one within 15 % of 36 Hz, their
    standard errors at most 3 % of f_n; the lightly damped 36 Hz one common to both feet is
    flagged instrument."""
    for foot in ('1', '2'):
        poles = [p for p in bundled['runner'][foot]['poles'] if not p['varies']]
        for target in (21.0, 36.0):
            p = min(poles, key=lambda q: abs(q['fn_hz'] - target))
            assert abs(p['fn_hz'] / target - 1) <= 0.15
            assert p['se_fn_hz'] <= 0.03 * p['fn_hz']
        assert min(poles, key=lambda q: abs(q['fn_hz'] - 36.0))['source'] == 'instrument'


def test_the_runner_model_fits_the_bundled_stances_better_than_the_thesis_fit(bundled):
    """Median NRMSE per foot at most 1.8 %, below the three-mode fit's."""
    for foot in (1, 2):
        rows = [r for r in bundled['stances'] if r['foot'] == foot and r['status'] == 'ok']
        runner = np.median([r['runner_nrmse_pct'] for r in rows])
        assert runner <= 1.8 and runner < np.median([r['nrmse_pct'] for r in rows])


def test_anyones_least_squares_reproduces_runner_nrmse_from_the_published_poles(bundled):
    """Each row's runner poles and overdamped rate, used on the raw samples t0_s..t1_s with
    offset_N removed, give its runner_nrmse_pct within 0.02 points."""
    rec = read_recording(DATA)
    worst = 0.0
    for r in bundled['stances']:
        if r['status'] != 'ok':
            continue
        on = (rec.t >= r['t0_s']) & (rec.t <= r['t1_s'])
        t, f = rec.t[on] - r['t0_s'], rec.fz[on] - r['offset_N']
        cols = []
        for k in range(1, 6):
            fn, zeta = r[f'runner_fn{k}_hz'], r[f'runner_zeta{k}']
            if fn is None:
                break
            wn = 2 * np.pi * fn
            env = np.exp(-zeta * wn * t)
            wd = wn * np.sqrt(1 - zeta ** 2)
            cols += [env * np.sin(wd * t), env * np.cos(wd * t)]
        if r['runner_a_od'] is not None:
            cols.append(np.exp(r['runner_a_od'] * t))
        cols.append(np.ones_like(t))
        X = np.column_stack(cols)
        fit = X @ np.linalg.lstsq(X, f, rcond=None)[0]
        nrmse = 100 * np.sqrt(np.mean((f - fit) ** 2)) / f.max()
        worst = max(worst, abs(nrmse - r['runner_nrmse_pct']))
    assert worst <= 0.02


def test_mode2_pole_names_the_runner_pole_nearest_to_the_thesis_mode_2(bundled):
    """mode2_pole is the 1-based runner pole nearest in f_n to each fit's mode 2."""
    for r in bundled['stances']:
        if r['status'] != 'ok':
            continue
        fn2 = np.hypot(r['a2'], r['w2']) / (2 * np.pi)
        poles = [p['fn_hz'] for p in bundled['runner'][str(r['foot'])]['poles']]
        assert r['mode2_pole'] == 1 + int(np.argmin(np.abs(np.array(poles) - fn2)))


def test_the_body_mass_is_the_mean_force_over_whole_strides(bundled):
    """Within 2 % of the raw force's mean over the span of whole strides (first touchdown to
    the touchdown an even number of steps later), each stance's baseline removed, over g."""
    rec = read_recording(DATA)
    rows = [r for r in bundled['stances'] if r['status'] == 'ok']
    span = rows[:1 + 2 * ((len(rows) - 1) // 2)]
    assert all(b['index'] == a['index'] + 1 for a, b in zip(span, span[1:]))
    on = (rec.t >= span[0]['touchdown_s']) & (rec.t < span[-1]['touchdown_s'])
    base = np.interp(rec.t[on], [r['touchdown_s'] for r in span], [r['offset_N'] for r in span])
    mean_force = np.mean(rec.fz[on] - base)
    assert abs(bundled['body_mass_kg'] / (mean_force / GRAVITY) - 1) <= 0.02


def test_a_declared_plate_mode_flags_its_pole_instrument():
    """--plate-modes-hz 21: the simulated 21 Hz pole (zeta 0.15, not flagged by itself) is the
    instrument's under both feet; without the declaration it is the body's."""
    t, f, _ = runner_trial('jog', rate_hz=1000.0, n_shared=1, noise_pct=0.25, seed=1)
    for declared, source in (((21.0,), 'instrument'), ((), 'body')):
        runner = TrialRunner(plate_modes_hz=declared)
        list(analyse_stream([Block(t, f)], runner=runner))
        for m in runner.models.values():
            assert [p.source for p in m.poles if not p.varies] == [source]


def test_no_runner_leaves_the_fields_empty_and_the_tail_out():
    """fit --no-runner: no runner or body_mass_kg in the JSON, every runner field null."""
    out = subprocess.run([sys.executable, '-m', 'grf_modal.cli', 'fit', '--json', '--no-runner',
                          SHORT], capture_output=True, text=True, timeout=300, check=True)
    doc = json.loads(out.stdout)
    assert 'runner' not in doc and 'body_mass_kg' not in doc
    ok = [r for r in doc['stances'] if r['status'] == 'ok']
    assert ok and all(r['runner_nrmse_pct'] is None and r['mode2_pole'] == 0 for r in ok)


def test_the_report_and_batch_carry_the_runner_that_fit_gives(tmp_path):
    """report's summary.json and batch's runner.parquet hold fit --json's runner poles; the
    report's by_mode2_pole counts each foot's fitted stances once, by their mode2_pole, and
    holds mode 2's values, which the summaries over both components do not; the report draws
    runner.png."""
    from grf_modal.offline import batch
    import pyarrow.parquet as pq
    fit = json.loads(subprocess.run(
        [sys.executable, '-m', 'grf_modal.cli', 'fit', '--json', SHORT],
        capture_output=True, text=True, timeout=300, check=True).stdout)
    subprocess.run([sys.executable, '-m', 'grf_modal.cli', 'report', SHORT, '--out',
                    tmp_path / 'report'], capture_output=True, timeout=300, check=True)
    summary = json.loads((tmp_path / 'report' / 'summary.json').read_text())
    assert summary['runner'] == fit['runner'] and summary['body_mass_kg'] == fit['body_mass_kg']
    for foot in ('1', '2'):
        rows = [r for r in fit['stances'] if r['foot'] == int(foot) and r['status'] == 'ok']
        counts = {k: sum(r['mode2_pole'] == int(k) for r in rows)
                  for k in summary['by_mode2_pole'][foot]}
        assert sum(counts.values()) == len(rows)
        for k, n in counts.items():
            assert summary['by_mode2_pole'][foot][k]['share'] == n / len(rows)
            assert summary['by_mode2_pole'][foot][k]['fn2_hz']['n'] == n
        assert 'fn2_hz' not in summary['feet'][foot] and 'contact_s' in summary['feet'][foot]
    assert 'fn2_hz' not in summary['summary'] and 'id_k_leg_per_kg' not in summary['summary']
    assert (tmp_path / 'report' / 'runner.png').stat().st_size > 10_000
    batch.run_batch([SHORT], tmp_path / 'batch', options={'prior': 'trial'}, workers=1)
    table = pq.read_table(tmp_path / 'batch' / 'runner.parquet').to_pylist()
    want = [(int(foot), k, p['fn_hz'], p['se_fn_hz'], p['source'])
            for foot, m in sorted(fit['runner'].items())
            for k, p in enumerate(m['poles'], start=1)]
    assert [(r['foot'], r['pole'], r['fn_hz'], r['se_fn_hz'], r['pole_source'])
            for r in table] == want


def test_the_python_api_gives_the_runner_of_fit_json(bundled):
    """grf_modal.analyse(path).attrs: the runner models and body mass fit --json gives."""
    import grf_modal
    table = grf_modal.analyse(DATA)
    assert table.attrs['runner'] == bundled['runner']
    assert table.attrs['body_mass_kg'] == bundled['body_mass_kg']
    assert list(table['mode2_pole']) == [r['mode2_pole'] for r in bundled['stances']]


def _model_stances(seed, noise_pct=0.5, n=24, rate_hz=1000.0, parts=None,
                   truth=((21.0, 0.15), (36.0, 0.03))):
    """Stances exactly of the runner model (pole 1 per stance, the truth's poles shared: by
    default 21 and 36 Hz, no overdamped term), white noise of noise_pct % of the 1800 N peak;
    (stance bodies, truth). parts (a list): gets each stance's last component."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        tc = 0.25 * rng.uniform(0.96, 1.04)
        t = np.arange(1, int(tc * rate_hz)) / rate_hz
        a1 = rng.uniform(-4.0, 0.0)
        f = np.exp(a1 * t) * np.sin(np.pi * t / tc)
        f *= 1800.0 / f.max()
        for amp, (fn, z) in zip((220.0, 70.0), truth):
            wn = 2 * np.pi * fn
            part = amp * rng.uniform(0.7, 1.3) * np.exp(-z * wn * t) * np.sin(
                wn * np.sqrt(1 - z * z) * t + rng.uniform(-0.3, 0.3))
            f += part
        if parts is not None:
            parts.append(part)
        f += rng.normal(0.0, noise_pct / 100 * 1800.0, f.size)
        out.append(runner.StanceBody(t - t[0], f, a1, np.pi / tc, float('nan')))
    return out, truth


def test_bin_means_keep_the_pole_of_a_damped_exponential():
    """Averaged over bins of 4 samples (2 kHz to 500 Hz), e^{s t} is e^{s t} at the bins'
    centres times one constant (to rounding): the poles of a sum of modes do not move."""
    t = np.arange(0, 0.25, 5e-4)
    s = -30.0 + 1j * 2 * np.pi * 36.0
    tb, fb = shared_poles.bin_means(t, np.exp(s * t).real, 500.0)
    _, fi = shared_poles.bin_means(t, np.exp(s * t).imag, 500.0)
    ratio = (fb + 1j * fi) / np.exp(s * (tb + 1.5 * 5e-4))
    assert tb.size == t.size // 4 and tb[0] == 0.0
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)


def test_bin_means_keep_the_evidence_thinning_threw_away():
    """A weak pole (70 N under 2 % noise of a 3000 N peak, 55 Hz) in 20 sprint stances at
    2 kHz is found on both feet, as it was not when 3 of 4 samples were dropped (order 2)."""
    t, f, truth = runner_trial('sprint', rate_hz=2000.0, n_shared=2, noise_pct=2.0, seed=0,
                               n_steps=40)
    runner, _ = _runner_of(t, f)
    assert runner.models[1].order == 3


def test_a_plate_pole_of_zero_damping_is_kept():
    """An undamped shared pole (a plate's, 36 Hz, 9 cycles a window) is a mode: the model
    keeps it, at zero damping, beside the body's."""
    stances, truth = _model_stances(seed=6, truth=((21.0, 0.15), (36.0, 0.0)))
    m = runner.estimate(stances)
    assert m.order == 3
    assert abs(m.poles[-1].fn_hz / 36.0 - 1) <= 0.01 and m.poles[-1].zeta <= 0.005


def test_the_joint_polish_reaches_the_optimum_the_alternation_only_approaches():
    """From poles 3 % off, the joint polish ends at a residual that 30 more rounds of the
    alternation (shared poles, then each stance's pole 1) cannot lower by a thousandth of a
    noise variance per stance, where two rounds stop short of it."""
    stances, truth = _model_stances(seed=3)
    b = shared_poles.batch([(s.t, s.f) for s in stances])
    own = np.array([[s.a1, s.w1] for s in stances])
    start = np.array([shared_poles.pole(1.03 * fn, zeta) for fn, zeta in truth])
    joint = shared_poles.joint_fit(b, own, None, start)
    rss = float(np.sum(joint.r ** 2))
    *_, r_two = shared_poles.fit_shared(b, own, None, start)
    o, sh = joint.own, joint.shared
    for _ in range(15):
        o, _, sh, r_more = shared_poles.fit_shared(b, o, None, sh)
    variance = (0.005 * 1800.0) ** 2
    assert rss - float(np.sum(r_more ** 2)) <= 1e-3 * variance * len(stances)
    assert float(np.sum(r_two ** 2)) > rss


def test_the_shared_poles_standard_errors_cover_the_truth():
    """Ten trials of the runner model itself at 0.5 % noise: every true shared f_n and zeta
    lies within 3.5 standard errors of its estimate, and the errors in standard errors have an
    rms between 0.5 and 2 (a calibrated error, neither over- nor under-stated)."""
    z = []
    for seed in range(10):
        stances, truth = _model_stances(seed)
        m = runner.estimate(stances)
        shared = [p for p in m.poles if not p.varies]
        assert len(shared) == len(truth)
        for p, (fn, zeta) in zip(shared, truth):
            z += [(p.fn_hz - fn) / p.se_fn_hz, (p.zeta - zeta) / p.se_zeta]
    z = np.array(z)
    assert np.all(np.abs(z) <= 3.5), z
    assert 0.5 <= np.sqrt(np.mean(z ** 2)) <= 2.0, z


def test_a_stance_the_estimate_leaves_out_keeps_the_others_in_place():
    """A window too short for the estimate (10 samples) among the stances: the model's
    per-stance values stay aligned with the stances given (NaN for the short one), equal to
    the estimate without it."""
    stances, _ = _model_stances(seed=4, n=8)
    short = runner.StanceBody(stances[0].t[:10], stances[0].f[:10], stances[0].a1,
                              stances[0].w1, float('nan'))
    m = runner.estimate(stances[:2] + [short] + stances[2:])
    alone = runner.estimate(stances)
    assert m.n_stances == 8 and np.isnan(m.a1[2]) and np.isnan(m.nrmse_pct[2])
    assert np.array_equal(np.delete(m.a1, 2), alone.a1)
    assert np.array_equal(np.delete(m.nrmse_pct, 2), alone.nrmse_pct)


def test_the_estimate_uses_only_the_samples_within_the_contact():
    """A flight sample (0 N) before and after every window, outside its inner samples, moves
    no pole."""
    stances, _ = _model_stances(seed=5, n=10)
    padded = []
    for s in stances:
        dt = s.t[1] - s.t[0]
        t = np.r_[0.0, s.t + dt, s.t[-1] + 2 * dt]
        padded.append(runner.StanceBody(t, np.r_[0.0, s.f, 0.0], s.a1, s.w1, s.a_od,
                                        slice(1, t.size - 1)))
    assert runner.estimate(padded).poles == runner.estimate(stances).poles


def test_with_the_instrument_removed_mode_2_holds_the_bodys_pole_on_both_feet():
    """The bundled trial with the part of each stance's force its foot's instrument pole
    (~36 Hz, flagged) holds removed and fitted again free: mode 2 is on the body's ~21-23 Hz
    pole for >= 90 % of each foot's stances (as is, foot 1's is on the instrument's for 38 of
    47)."""
    from grf_modal import analyse
    table = analyse(DATA, remove_instrument=True)
    runner = table.attrs['runner']
    for foot in (1, 2):
        poles = runner[str(foot)]['poles']
        body = [k for k, p in enumerate(poles, start=1)
                if p['source'] == 'body' and 15.0 <= p['fn_hz'] <= 30.0]
        assert len(body) == 1
        mine = table[(table['foot'] == foot) & (table['status'] == 'ok')]
        assert np.mean(mine['mode2_pole'] == body[0]) >= 0.9


def test_the_instrument_part_of_a_stance_is_its_declared_plate_poles_share():
    """Simulated stances of the runner model, the 36 Hz pole declared a plate mode: the part
    removed is that pole's component, to within the noise (0.5 % of the peak)."""
    parts: list = []
    stances, _ = _model_stances(seed=6, n=12, parts=parts)
    model = runner.estimate(stances, plate_modes_hz=(36.0,))
    assert [p.source for p in model.poles if not p.varies] == ['body', 'instrument']
    for i, (s, true) in enumerate(zip(stances, parts)):
        part = runner.instrument_part(model, i, s.t, s.f)
        assert np.sqrt(np.mean((part - true) ** 2)) <= 0.005 * 1800.0


def test_the_feet_estimated_in_the_fit_processes_equal_those_estimated_here():
    """With two fit processes, each foot's model is estimated in one of them, at once: the
    models and every stance's runner fields equal those of one process, bit for bit."""
    t, f, _ = runner_trial('jog', n_steps=24, rate_hz=1000.0, n_shared=2, noise_pct=0.5,
                           seed=4)
    here, there = TrialRunner(), TrialRunner()
    rows = [[r.runner for r in analyse_stream([Block(t, f)], runner=runner, workers=workers)]
            for runner, workers in ((here, 1), (there, 2))]
    assert here.models.keys() == there.models.keys() == {1, 2}
    for foot, m in here.models.items():
        n = there.models[foot]
        assert m.poles == n.poles and m.bic == n.bic
        assert all(np.array_equal(getattr(m, k), getattr(n, k), equal_nan=True)
                   for k in ('a1', 'w1', 'a_od', 'nrmse_pct', 'shared'))
    assert json.dumps(rows[0]) == json.dumps(rows[1])
