"""Float64MultiArray layouts: round trips, and malformed messages refused (core and node)."""
import subprocess
import sys

import numpy as np
import pytest

from grf_modal.errors import CodecError
from grf_modal.fit.fitting import fit_stance
from grf_modal.io.codec import decode
from grf_modal.io.codec import decode_window
from grf_modal.io.codec import encode
from grf_modal.io.codec import modes_fields
from grf_modal.io.schema import MODES_FIELDS
from grf_modal.io.codec import status_name
from grf_modal.io.codec import window_fields
from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import wait_graph
from grf_modal.reference import thesis_stance
from grf_modal.offline.rows import fit_row
from grf_modal.segment import Stance


def test_window_round_trip_is_exact():
    t = np.arange(10) / 1000 + 5.0
    s = Stance(index=3, t=t, fz=np.linspace(0, 9, 10), offset_N=1.5, rate_hz=1000.0, flags=4)
    dims, data = encode(window_fields(s))
    assert [d[0] for d in dims][-2:] == ['t_s', 'fz_N']
    w = decode_window(dims, data)
    assert isinstance(w, Stance)
    np.testing.assert_array_equal(w.t, t)
    assert (w.index, w.flags, w.offset_N, w.touchdown_s) == (3, 4, 1.5, s.touchdown_s)


def test_modes_round_trip_and_status():
    t, f, _ = thesis_stance('derrick_2000')
    fit = fit_stance(t, f)
    stance = Stance(index=0, t=t, fz=f, offset_N=0.0, rate_hz=1000.0)
    dims, data = encode(modes_fields(fit_row(stance, fit)))
    m = decode(dims, data, MODES_FIELDS)
    assert m['G1'] == fit.params.G1 and status_name(m['status']) == 'ok'
    assert m['fn1_hz'] == pytest.approx(fit_row(stance, fit)['fn1_hz'])


def test_wrong_labels_are_refused():
    dims, data = encode({'index': 1, 'foo': 2})
    with pytest.raises(CodecError, match='do not match'):
        decode_window(dims, data)


def test_wrong_array_length_is_refused():
    s = Stance(index=0, t=np.arange(5.0), fz=np.arange(5.0), offset_N=0, rate_hz=1.0)
    dims, data = encode(window_fields(s))
    with pytest.raises(CodecError, match='outside the data'):
        decode_window(dims, data[:-2])
    dims[-1] = ('fz_N', 4, dims[-1][2])
    with pytest.raises(CodecError, match='t_s has 5 values but fz_N 4'):
        decode_window(dims, data)


PUBLISH_BAD_THEN_GOOD = '''
import rclpy, time
from rclpy.duration import Duration
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from grf_modal.io.codec import encode, window_fields
from grf_modal.nodes.messages import array_msg
from grf_modal.reference import thesis_stance
from grf_modal.offline.rows import fit_row
from grf_modal.segment import Stance
rclpy.init()
n = rclpy.create_node('bad_pub')
p = n.create_publisher(Float64MultiArray, 'stance/window', 10)
deadline = time.monotonic() + 15
while p.get_subscription_count() < 1 and time.monotonic() < deadline:
    time.sleep(0.05)
wrong_labels = Float64MultiArray(data=[1.0, 2.0])
wrong_labels.layout.dim = [MultiArrayDimension(label='wrong', size=2, stride=0)]
for _ in range(3):
    p.publish(wrong_labels)
t, f, _ = thesis_stance('derrick_2000')
dims, data = encode(window_fields(Stance(index=7, t=t, fz=f, offset_N=0.0, rate_hz=1000.0)))
p.publish(array_msg((dims, data[:-10])))                    # fz_N runs past the data
p.publish(array_msg((dims, data)))                          # valid: must still be fitted
assert p.wait_for_all_acked(Duration(seconds=15)), 'the decomposer did not acknowledge'
'''


def test_decomposer_counts_malformed_windows_and_fits_the_next_valid_one(tmp_path):
    g = Graph(tmp_path)
    try:
        g.start('decomposer')
        wait_graph(g.env, {'/stance/window': 1})
        out = subprocess.run([sys.executable, '-c', PUBLISH_BAD_THEN_GOOD], env=g.env,
                             timeout=60, capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        g.wait_for_log('decomposer', 'stance 7: NRMSE', timeout=60)
        assert g.stop('decomposer') == 0
        log = g.log('decomposer')
        assert log.count('rejected_malformed_window x1:') == 1   # logged once, not per message
        assert 'do not match' in log
        assert 'rejected_malformed_window=4' in log             # 3 wrong labels + 1 too short
        assert 'stances_fitted=1' in log
    finally:
        g.close()


def test_the_message_docs_are_the_schema():
    """docs/messages.md's tables are those grf_modal.io.schema generates."""
    from grf_modal.io.schema import DOC
    from grf_modal.io.schema import render_doc
    from grf_modal.io.schema import TABLES
    text = DOC.read_text()
    assert text.count('<!-- schema:') == len(TABLES) == 5
    assert text == render_doc(text), 'run: python -m grf_modal.io.schema'


def test_a_row_has_every_schema_column_in_order_and_the_message_every_modes_field():
    from grf_modal.io.schema import ROW_COLUMNS
    t, f, _ = thesis_stance('derrick_2000')
    stance = Stance(index=3, t=t, fz=f, offset_N=0.0, rate_hz=1000.0, flags=8 | 16)
    row = fit_row(stance, fit_stance(t, f))
    assert tuple(row) == ROW_COLUMNS
    fields = modes_fields(row)
    assert tuple(fields) == MODES_FIELDS and fields['flags'] == 24.0
    assert fields['status'] == 0.0 and fields['prior_reason'] == 0.0


def test_a_bag_recorded_with_an_earlier_modes_layout_is_still_read():
    """test/data/sample_treadmill_3s_old_layout (the sample bag until 2026-12-21) was recorded
    before modes_used, bic_margin, t0_s, t1_s, offset_N and prior_reason existed: every
    stance/modes message decodes, the new fields NaN, and the Foxglove bridge's values follow
    (all three modes, as every fit was then)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from grf_modal.io.codec import decode_modes
    from grf_modal.nodes.foxglove import stance_values
    from grf_modal.ros.procs import ROOT
    decoded = []
    old = ROOT / 'test' / 'data' / 'sample_treadmill_3s_old_layout'
    with (old / 'sample_treadmill_3s_0.mcap').open('rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=['/stance/modes']):
            dims = [(d.label, d.size, d.stride) for d in msg.layout.dim]
            assert 'modes_used' not in [d[0] for d in dims]
            decoded.append(decode_modes(dims, msg.data))
    assert len(decoded) >= 5
    models = []
    for m in decoded:
        assert set(m) == set(MODES_FIELDS) and np.isnan(m['t0_s']) and np.isfinite(m['G1'])
        models.append(stance_values(m)['id_model'])
    assert set(models) <= {'zener', 'kelvin_voigt', ''} and set(models) - {''}


def test_every_modes_message_of_the_sample_bag_is_evaluable_from_what_it_carries():
    """bags/sample_treadmill_3s (scripts/make_sample_bag.py): Eq. 126 at t - t0_s plus
    offset_N, from each stance/modes message's own fields, reproduces its nrmse_pct within
    0.02 points on the bag's own force_plate/wrench samples t0_s..t1_s (mcap's reader)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from grf_modal.ros.procs import ROOT
    stamps, forces, modes = [], [], []
    with (ROOT / 'bags' / 'sample_treadmill_3s' / 'sample_treadmill_3s_0.mcap').open('rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=['/force_plate/wrench', '/stance/modes']):
            if channel.topic == '/stance/modes':
                modes.append({d.label: msg.data[d.stride] for d in msg.layout.dim})
            else:
                stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
                forces.append(msg.wrench.force.z)
    t, f = np.array(stamps), np.array(forces)
    assert len(modes) >= 9
    for m in modes:
        on = (t >= m['t0_s'] - 1e-7) & (t <= m['t1_s'] + 1e-7)     # stamps to the ns
        x, measured = t[on] - m['t0_s'], f[on] - m['offset_N']
        model = m['G3'] * np.exp(m['a3'] * x) + sum(
            m[f'G{k}'] * np.exp(m[f'a{k}'] * x) * np.sin(m[f'w{k}'] * x + m[f'p{k}'])
            + m[f'E{k}'] for k in (1, 2))
        nrmse = 100 * np.sqrt(np.mean((measured - model) ** 2)) / measured.max()
        assert on.sum() > 100 and abs(nrmse - m['nrmse_pct']) <= 0.02
