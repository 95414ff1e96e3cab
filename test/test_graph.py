"""Launch-free multi-process tests: real node processes, real DDS, real MCAP files read back
with an independent reader (mcap + mcap_ros2, not rosbags)."""
from pathlib import Path
import signal
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest

from grf_modal.io.codec import decode_runner_modes
from grf_modal.nodes.messages import array_dims
from grf_modal.offline.analysis import analyse
from grf_modal.offline.runners import TrialRunner
from grf_modal.io.schema import MODES_FIELDS
from grf_modal.io.csv_reader import read_csv
from grf_modal.io.csv_reader import write_csv
from grf_modal.model.modal_model import evaluate
from grf_modal.model.modal_model import ModalParams
from grf_modal.model.modal_model import nrmse_pct
from grf_modal.model.modal_model import PARAM_NAMES
from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import ROOT
from grf_modal.ros.procs import wait_graph
from grf_modal.synthetic import resample

PIPE_TOPICS = {'/force_plate/wrench': 2, '/stance/window': 2, '/stance/modes': 1,
               '/model/wrench': 1, '/runner/modes': 1}


def read_bag(bag_dir: Path) -> dict[str, list]:
    """topic -> decoded messages, with mcap's own reader and decoder."""
    out: dict[str, list] = {}
    for path in sorted(bag_dir.glob('*.mcap')):
        with path.open('rb') as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for _, channel, _, msg in reader.iter_decoded_messages():
                out.setdefault(channel.topic, []).append(msg)
    return out


def modes_of(msgs):
    """index -> 12 parameters of decoded stance/modes messages (a revised stance: its last)."""
    out = {}
    for m in msgs:
        labels = [d.label for d in m.layout.dim]
        assert tuple(labels) == MODES_FIELDS
        field = {d.label: m.data[d.stride] for d in m.layout.dim}
        out[int(field['index'])] = np.array([field[p] for p in PARAM_NAMES])
    return out


def run_pipeline(tmp_path, source: list[str], source_node: str, bag: Path, last_fit: str, *,
                 record=('force_plate/wrench', 'stance/window', 'stance/modes',
                         'model/wrench'), decomposer=()):
    g = Graph(tmp_path)
    try:
        g.start('recorder', f'output:={bag}', f'topics:={list(record)}'.replace("'", '"'))
        g.start('decomposer', *decomposer)
        g.start('segmenter')
        counts = {t: n for t, n in PIPE_TOPICS.items() if t[1:] in record}
        counts['/force_plate/wrench'] = 2 if 'force_plate/wrench' in record else 1
        wait_graph(g.env, counts)
        g.wait_for_matched('segmenter', 'stance/window', counts['/stance/window'], timeout=20)
        g.wait_for_matched('decomposer', 'stance/modes', 1, timeout=20)
        g.start(source_node, *source)
        assert g.wait(source_node, timeout=120) == 0, g.log(source_node)
        g.wait_for_log('decomposer', last_fit, timeout=120)      # fits may queue up
        for name in ('segmenter', 'decomposer'):
            assert g.stop(name) == 0, g.log(name)
        # the recorder gets what is in flight before it stops
        assert g.stop('recorder', sig=signal.SIGTERM) == 0, g.log('recorder')
        return g
    finally:
        g.close()


@pytest.fixture(scope='module')
def trial_2k(tmp_path_factory, treadmill):
    """The bundled real trial resampled to 2 kHz, as a CSV (the stamps as a lab writes them)."""
    t, f = resample(treadmill.t, treadmill.fz, 2000.0)
    path = tmp_path_factory.mktemp('trial') / 'trial_2000Hz.csv'
    write_csv(path, t, f)
    return path


@pytest.fixture(scope='module')
def live_bag(tmp_path_factory, trial_2k):
    """The 2 kHz trial played in real time through player -> segmenter -> decomposer,
    recorded."""
    tmp = tmp_path_factory.mktemp('live')
    bag = tmp / 'bag'
    g = run_pipeline(tmp, ['wait_for_subscribers:=2', f'file:={trial_2k}'], 'player', bag,
                     'stance 94:', record=('force_plate/wrench', 'stance/window',
                                           'stance/modes', 'model/wrench', 'runner/modes'))
    return bag, g


def test_every_stance_arrives_and_fits_equal_grf_modal_fit(live_bag, trial_2k):
    """The live graph gives what `grf-modal fit --prior running` gives on the same CSV, to
    1e-9: the same stances (edges compared in ns) and the same running-consensus fits."""
    bag, _ = live_bag
    msgs = read_bag(bag)
    rec = read_csv(trial_2k)
    assert len(msgs['/force_plate/wrench']) == rec.t.size
    offline = {r.stance.index: r for r in analyse(rec, prior='running') if r.fit}
    online = modes_of(msgs['/stance/modes'])
    assert sorted(online) == sorted(offline)
    assert len(online) == 94
    for index, r in offline.items():
        np.testing.assert_allclose(online[index], r.fit.params.as_array(), rtol=1e-9,
                                   atol=1e-9)
    fields = [{d.label: m.data[d.stride] for d in m.layout.dim} for m in msgs['/stance/modes']]
    revised = {int(x['index']) for x in fields if x['revised'] == 1.0}
    assert revised == {i for i, r in offline.items() if r.fit.revised} and revised
    windows = {int(m.data[1]): m for m in msgs['/stance/window']}
    for index, r in offline.items():
        field = {d.label: windows[index].data[d.stride] for d in windows[index].layout.dim}
        assert (field['touchdown_s'], field['liftoff_s']) == (r.stance.touchdown_s,
                                                              r.stance.liftoff_s)
    assert len(msgs['/stance/window']) == 96          # 94 + 2 partial, flagged


@pytest.fixture(scope='module')
def offline_runner(trial_2k):
    """`grf-modal fit --prior running` of the 2 kHz trial: each stance's mode2_pole under the
    whole-trial runner models, and those models."""
    runner = TrialRunner()
    fits = [r for r in analyse(read_csv(trial_2k), prior='running', runner=runner) if r.fit]
    return {r.stance.index: runner.row(r.stance, r.fit)['mode2_pole'] for r in fits}, \
        runner.models


def test_runner_modes_follow_every_stance_and_settle_on_the_whole_trials_poles(
        live_bag, offline_runner):
    """One runner/modes message per fitted stance, of its foot (order 0 after its first);
    from a foot's 10th stance on, the whole trial's order, its lightly damped pole (the
    plate's, zeta < 0.05) within 3 % of the offline whole-trial f_n and every pole within 20 %
    (the body's poles of the first 10-30 stances of this real trial lie up to 15 % from the
    whole trial's: they drift, where on simulated trials they settle within 3 %,
    test_running_runner); the foot's last estimate, of all its stances, has every pole within
    3 %."""
    bag, _ = live_bag
    _, models = offline_runner
    msgs = [decode_runner_modes(array_dims(m), m.data) for m in read_bag(bag)['/runner/modes']]
    stances = {int(x['index']): int(x['foot']) for x in (
        {d.label: m.data[d.stride] for d in m.layout.dim} for m in read_bag(bag)['/stance/modes'])}
    assert sorted(int(m['index']) for m in msgs) == sorted(stances)
    assert all(stances[int(m['index'])] == int(m['foot']) for m in msgs)
    for foot in (1, 2):
        mine = sorted((m for m in msgs if m['foot'] == foot), key=lambda m: m['index'])
        assert mine[0]['order'] == 0 and mine[1]['order'] > 0
        whole = models[foot]
        for m in mine[9:]:
            assert m['order'] == whole.order
            for k, p in enumerate(whole.poles, start=1):
                rel = abs(m[f'fn{k}_hz'] / p.fn_hz - 1)
                assert rel <= (0.03 if p.zeta < 0.05 else 0.20), (m['index'], k, rel)
        for k, p in enumerate(whole.poles, start=1):
            assert abs(mine[-1][f'fn{k}_hz'] / p.fn_hz - 1) <= 0.03


def test_the_live_mode2_pole_is_the_offline_one_for_95_percent_of_stances(live_bag,
                                                                          offline_runner):
    """stance/modes' mode2_pole (under the foot's estimate so far) equals the offline
    whole-trial one (`grf-modal fit --prior running`) for >= 95 % of the stances."""
    bag, _ = live_bag
    rows, _ = offline_runner
    live = {int(f['index']): f['mode2_pole'] for f in (
        {d.label: m.data[d.stride] for d in m.layout.dim} for m in read_bag(bag)['/stance/modes'])}
    same = [live[i] == mode2_pole for i, mode2_pole in rows.items()]
    assert np.mean(same) >= 0.95, np.mean(same)


def test_the_decomposer_fits_a_stance_while_its_liftoff_is_being_confirmed(live_bag):
    """The segmenter's stance/tentative comes when the force reaches the edge; the decomposer
    fits it then and publishes that fit once the window comes (the fits are those of
    `grf-modal fit --prior running`: the test above)."""
    _, g = live_bag
    counters = g.log('decomposer').rsplit('counters: ', 1)[1].splitlines()[0]
    count = {k: float(v) for k, v in (x.split('=') for x in counters.split(', '))}
    assert count['fitted_before_confirmed'] + count.get('fitted_when_confirmed', 0) == 94
    assert count['fitted_before_confirmed'] >= 47


def test_a_modes_message_alone_evaluates_to_its_fit_on_the_recorded_wrench(live_bag):
    """Eq. (126) at stamp - t0_s, plus offset_N, from each stance/modes message alone, against
    the bag's own wrench samples from t0_s to t1_s: its nrmse_pct to 0.01 points."""
    bag, _ = live_bag
    msgs = read_bag(bag)
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
                       for m in msgs['/force_plate/wrench']])
    fz = np.array([m.wrench.force.z for m in msgs['/force_plate/wrench']])
    checked = set()
    for m in msgs['/stance/modes']:
        field = {d.label: m.data[d.stride] for d in m.layout.dim}
        if not np.isfinite(field['nrmse_pct']):
            continue
        first = np.searchsorted(stamps, field['t0_s'] - 1e-9)
        last = np.searchsorted(stamps, field['t1_s'] - 1e-9)
        t, f = stamps[first:last + 1], fz[first:last + 1] - field['offset_N']
        model = evaluate(ModalParams(*[field[p] for p in PARAM_NAMES]), t - field['t0_s'])
        assert nrmse_pct(f, model) == pytest.approx(field['nrmse_pct'], abs=0.01)
        checked.add(int(field['index']))
    assert len(checked) == 94


def test_with_the_trials_profile_the_live_stream_equals_the_trial_prior_from_stance_1(
        tmp_path, trial_2k):
    """decomposer profile:=runner.json (grf-modal fit --save-profile of the same trial): every
    live stance, the first ones included, has the parameters of `grf-modal fit --prior trial`
    to 1e-6."""
    from grf_modal.fit.profile import save_profile
    rec = read_csv(trial_2k)
    profile = tmp_path / 'runner.json'
    offline = {r.stance.index: r for r in analyse(
        rec, on_priors=lambda priors: save_profile(profile, priors, 'trial')) if r.fit}
    bag = tmp_path / 'bag'
    run_pipeline(tmp_path, ['wait_for_subscribers:=2', f'file:={trial_2k}', 'rate:=3.0'],
                 'player', bag, 'stance 94:', record=('stance/window', 'stance/modes'),
                 decomposer=(f'profile:={profile}',))
    online = modes_of(read_bag(bag)['/stance/modes'])
    assert sorted(online) == sorted(offline) and len(online) == 94
    for index, r in offline.items():
        np.testing.assert_allclose(online[index], r.fit.params.as_array(), rtol=1e-6,
                                   atol=1e-6)


def test_recorded_counts_equal_published_counts(live_bag):
    bag, g = live_bag
    import yaml
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    by_topic = {t['topic_metadata']['name']: t['message_count']
                for t in meta['topics_with_message_count']}
    msgs = read_bag(bag)
    assert by_topic == {k: len(v) for k, v in msgs.items()}
    # what the nodes said they published
    assert g.log('segmenter').count('] [segmenter]: stance ') == by_topic['/stance/window']
    log = g.log('decomposer')
    fitted = log.count(': NRMSE') + log.count(' revised toward ')
    assert fitted == by_topic['/stance/modes']
    windows = [m for m in msgs['/stance/window']]
    n_model = sum(d.size for m in windows for d in m.layout.dim if d.label == 't_s'
                  and not int(m.data[[x.label for x in m.layout.dim].index('flags')]) & 3)
    assert by_topic['/model/wrench'] == n_model


def test_each_message_is_recorded_at_its_reception_with_its_sending_time(live_bag):
    """As rosbag2 records: a message's MCAP publish_time is when its publisher sent it and its
    log_time when the middleware received it (rmw's source and received timestamps), never
    before the sending and within a second of it (one machine's clock)."""
    bag, _ = live_bag
    with open(next(bag.glob('*.mcap')), 'rb') as fh:
        times = [(m.publish_time, m.log_time) for _, _, m in make_reader(fh).iter_messages()]
    sent, received = np.array(times, dtype=np.int64).T
    assert np.all(sent <= received) and np.all(received - sent < 1_000_000_000)
    assert np.mean(sent < received) > 0.99


def test_replaying_the_bag_reproduces_stances_and_fits(live_bag, tmp_path):
    bag, _ = live_bag
    replay = tmp_path / 'replay'
    run_pipeline(tmp_path, [f'bag:={bag}', 'topics:=["/force_plate/wrench"]',
                            'wait_for_subscribers:=1', 'rate:=1.0'], 'bag_player', replay,
                 'stance 94:', record=('stance/window', 'stance/modes'))
    first = modes_of(read_bag(bag)['/stance/modes'])
    again = modes_of(read_bag(replay)['/stance/modes'])
    assert sorted(again) == sorted(first)
    for index in first:
        np.testing.assert_array_equal(again[index], first[index])


def test_runner_mode_feeds_the_graph_and_a_user_script_prints_modes(tmp_path):
    g = Graph(tmp_path)
    try:
        g.start('segmenter')
        g.start('decomposer')
        g.start('print_modes', script=ROOT / 'examples' / 'print_modes.py')
        # matched as seen by the publishers themselves (a third party's view is not enough)
        g.wait_for_matched('decomposer', 'stance/modes', 1, timeout=20)
        g.wait_for_matched('segmenter', 'stance/window', 1, timeout=20)
        g.start('simulator', 'mode:=runner', 'model:=lpm3_soft', 'n_steps:=8',
                'step_frequency_hz:=2.0', 'noise_N:=5.0', 'rate:=2.0', 'wait_for_subscribers:=1')
        assert g.wait('simulator', timeout=60) == 0, g.log('simulator')
        g.wait_for_log('decomposer', 'stance 7:', timeout=60)
        out = g.log('print_modes').splitlines()
        header = next(line.split() for line in out if line.split()[:2] == ['stance', 'foot'])
        rows = [dict(zip(header, line.split())) for line in out
                if line.split() and line.split()[0].isdigit()]
        assert len(rows) == 8, out
        assert [int(r['foot']) for r in rows] == [1, 2] * 4
        assert max(float(r['nrmse_pct']) for r in rows) < 2.0
        assert all(float(r['fn1_hz']) > 0 and int(r['modes']) in (2, 3) for r in rows)
    finally:
        g.close()


def test_a_stance_message_arriving_through_both_subscriptions_is_passed_on_once():
    """StanceSubscription's rule, without DDS: a message's twin through the other subscription
    is dropped, in any order; a message repeated through one subscription is passed on."""
    from types import SimpleNamespace
    from grf_modal.nodes.qos import StanceSubscription
    dropped = []
    node = SimpleNamespace(create_subscription=lambda *a, **k: object(),
                           get_logger=lambda: SimpleNamespace(info=lambda *_: None),
                           diagnostics=SimpleNamespace(count=lambda key: dropped.append(key)))
    got = []
    sub = StanceSubscription(node, None, 'stance/window', got.append, raw=True)
    sub._add_volatile(None)
    for data, via in ((b'a', 0), (b'a', 0), (b'b', 1), (b'a', 1), (b'a', 1), (b'b', 0),
                      (b'c', 1), (b'c', 1)):
        sub._deliver(data, via)
    assert got == [b'a', b'a', b'b', b'c', b'c']
    assert len(dropped) == 3


def test_windows_from_a_volatile_publisher_are_fitted_and_compared_once(tmp_path):
    """A user's script publishing stance/window volatile (it cannot match the nodes'
    transient_local subscriptions): the decomposer and the simulator subscribe volatile too,
    every window is fitted once (some again, revised, toward a consensus) and compared once
    (with its first fit)."""
    import json
    g = Graph(tmp_path)
    try:
        g.start('decomposer')
        g.start('simulator')
        g.start('user', script=ROOT / 'test' / 'volatile_windows.py',
                args=[str(ROOT / 'test' / 'data' / 'treadmill_3s.csv'), '2'])
        assert g.wait('user', timeout=90) == 0, g.log('user')
    finally:
        g.close()
    out = json.loads(g.log('user').strip().splitlines()[-1])
    assert len(out['published']) >= 8
    assert sorted(out['stance/modes']) == out['published'], g.log('decomposer')
    assert set(out['revised']) <= set(out['published'])        # fits again, toward a consensus
    assert sorted(out['lpm/comparison']) == out['published'], g.log('simulator')
    assert 'subscribing volatile too' in g.log('decomposer')
    assert 'subscribing volatile too' in g.log('simulator')


def test_simulator_streams_the_identified_lpm_of_each_stance(tmp_path):
    """model:=identified: for each identifiable stance, lpm/wrench carries the two-mass LPM
    identified from its stance/modes at its window's stamps, and lpm/comparison an LPM NRMSE
    equal to the modal fit's (the identified model reproduces the modes); the others are
    counted as not identifiable."""
    from grf_modal.model.identification import identified_row
    from grf_modal.model.modal_model import ModalParams
    g = Graph(tmp_path)
    bag = tmp_path / 'bag'
    topics = ['stance/window', 'stance/modes', 'lpm/wrench', 'lpm/comparison']
    try:
        g.start('recorder', f'output:={bag}', f'topics:={topics}'.replace("'", '"'))
        g.start('simulator', 'model:=identified')
        g.start('decomposer')
        g.start('segmenter')
        wait_graph(g.env, {'/stance/window': 3, '/stance/modes': 2, '/lpm/wrench': 1,
                           '/lpm/comparison': 1, '/force_plate/wrench': 1})
        g.wait_for_matched('segmenter', 'stance/window', 3, timeout=20)
        g.start('player', f'file:={ROOT / "test" / "data" / "treadmill_3s.csv"}',
                'wait_for_subscribers:=1')
        assert g.wait('player', timeout=60) == 0, g.log('player')
        g.wait_for_log('decomposer', 'stance 8:', timeout=60)
        for name in ('segmenter', 'decomposer', 'simulator'):
            assert g.stop(name) == 0, g.log(name)
        assert g.stop('recorder', sig=signal.SIGTERM) == 0, g.log('recorder')
    finally:
        g.close()
    msgs = read_bag(bag)
    fields = [{d.label: m.data[d.stride] for d in m.layout.dim} for m in msgs['/stance/modes']]
    identifiable = {int(f['index']) for f in fields if identified_row(
        ModalParams.from_array([f[p] for p in PARAM_NAMES]), int(f['modes_used']))['id_model']}
    comparisons = {int(m.data[0]): m.data for m in msgs['/lpm/comparison']}
    assert identifiable and set(comparisons) == identifiable
    for _, _, lpm_nrmse, modal_nrmse in comparisons.values():
        assert lpm_nrmse == pytest.approx(modal_nrmse, abs=1e-6)
    sizes = {int(m.data[1]): next(d.size for d in m.layout.dim if d.label == 't_s')
             for m in msgs['/stance/window']}
    assert len(msgs['/lpm/wrench']) == sum(sizes[i] for i in identifiable)
    if len(fields) > len(identifiable):
        assert 'not_identifiable' in g.log('simulator')


def test_two_plates_run_two_namespaced_pipelines_in_one_domain(tmp_path, treadmill):
    """A split-belt CSV (fz_belt1_N carries foot 1's stances, fz_belt2_N foot 2's): one player
    per plate (-p plate:=fz_belt<k>) and one segmenter and decomposer per plate, each set in
    its namespace. Each plate's stances are its foot's, labelled so, and none appears in the
    other plate's topics."""
    from grf_modal.segment import segment
    from grf_modal.synthetic import split_belt
    t, fz = treadmill.t[:4000], treadmill.fz[:4000]
    stances = [s for s in segment(t, fz) if s.complete]
    csv = tmp_path / 'split_belt.csv'
    np.savetxt(csv, np.column_stack(split_belt(t, fz)), delimiter=',', fmt='%.6f',
               header='time_s,fz_belt1_N,fz_belt2_N', comments='')
    g = Graph(tmp_path)
    bag = tmp_path / 'bag'
    topics = [f'/plate{k}/stance/{x}' for k in (1, 2) for x in ('window', 'modes')]
    try:
        g.start('recorder', f'output:={bag}', f'topics:={topics}'.replace("'", '"'))
        for k in (1, 2):
            g.start('decomposer', name=f'decomposer{k}', ns=f'/plate{k}')
            g.start('segmenter', f'foot:={k}', name=f'segmenter{k}', ns=f'/plate{k}')
        wait_graph(g.env, {f'/plate{k}/{x}': n for k in (1, 2) for x, n in (
            ('force_plate/wrench', 1), ('stance/window', 2), ('stance/modes', 1))})
        for k in (1, 2):
            g.start('player', f'file:={csv}', f'plate:=fz_belt{k}', 'wait_for_subscribers:=1',
                    'rate:=2.0', name=f'player{k}', ns=f'/plate{k}')
        for k in (1, 2):
            assert g.wait(f'player{k}', timeout=60) == 0, g.log(f'player{k}')
            n = sum(s.foot == k for s in stances)
            deadline = time.monotonic() + 60
            while g.log(f'decomposer{k}').count(': NRMSE') < n and time.monotonic() < deadline:
                time.sleep(0.2)
        for name in ('segmenter1', 'segmenter2', 'decomposer1', 'decomposer2'):
            assert g.stop(name) == 0, g.log(name)
        assert g.stop('recorder', sig=signal.SIGTERM) == 0, g.log('recorder')
    finally:
        g.close()
    msgs = read_bag(bag)
    for k in (1, 2):
        fields = [{d.label: m.data[d.stride] for d in m.layout.dim}
                  for m in msgs[f'/plate{k}/stance/modes']]
        fields = [f for f in fields if f['revised'] == 0.0]      # each stance's first fit
        expected = sorted(s.touchdown_s for s in stances if s.foot == k)
        assert len(fields) == len(expected) >= 5
        np.testing.assert_allclose(sorted(f['touchdown_s'] for f in fields), expected,
                                   atol=2e-3)
        assert {f['foot'] for f in fields} == {k}


def test_a_looping_player_keeps_its_stamps_increasing_by_one_sample_across_laps(tmp_path):
    """loop:=true on the 3.2 s file at 2x (2 kHz, within the recorder's tested 2.5 kHz): the
    second lap's first stamp is the first lap's last one plus one sample period (the file is
    re-read lap by lap), and no sample is lost or repeated."""
    g = Graph(tmp_path)
    bag = tmp_path / 'bag'
    try:
        g.start('recorder', f'output:={bag}', 'topics:=["force_plate/wrench"]')
        wait_graph(g.env, {'/force_plate/wrench': 1})
        g.start('player', f'file:={ROOT / "test" / "data" / "treadmill_3s.csv"}', 'loop:=true',
                'rate:=2.0', 'wait_for_subscribers:=1')
        g.wait_for_log('player', 'subscriber(s) matched: publishing', timeout=30)
        g.wait_for_log('player', 'lap 4:', timeout=60)      # three laps (9600 samples) sent
        assert g.stop('player') == 0, g.log('player')
        assert g.stop('recorder', sig=signal.SIGTERM) == 0, g.log('recorder')
    finally:
        g.close()
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
                       for m in read_bag(bag)['/force_plate/wrench']])
    steps = np.diff(stamps)
    assert stamps.size > 6400 and np.all(steps > 0)
    np.testing.assert_allclose(steps, 0.001, atol=2e-6)
