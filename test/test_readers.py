"""Readers: project CSV, OpenSim .mot, C3D and MCAP bags, refusing what they cannot interpret."""
from pathlib import Path

import numpy as np
import pytest

from grf_modal.errors import DataError
from grf_modal.io.recording import read_recording


def test_csv_reads_time_and_vertical_force(treadmill):
    assert treadmill.t.size == 29706
    assert treadmill.rate_hz == pytest.approx(1000.0)
    assert treadmill.fz[0] == pytest.approx(123.12)
    assert treadmill.fx is not None


def test_csv_kn_column_is_converted(tmp_path):
    p = tmp_path / 'kn.csv'
    p.write_text('time_s,fz_kN\n0.0,1.5\n0.001,1.6\n')
    assert read_recording(p).fz == pytest.approx([1500.0, 1600.0])


def test_csv_bad_row_is_refused_with_its_line_when_strict(tmp_path):
    p = tmp_path / 'bad.csv'
    p.write_text('time_s,fz_N\n0.0,1\n0.001,abc\n')
    with pytest.raises(DataError, match=r'bad.csv:3: bad row'):
        read_recording(p, strict=True)


def test_a_byte_that_is_not_text_is_refused_with_its_line_after_the_rows_before_it(tmp_path):
    """A non-UTF-8 byte on line 4 of a CSV (the first block of text): the error names line 4,
    and a stream of the file yields the rows before it first."""
    from grf_modal.io.recording import open_recording
    p = tmp_path / 'binary.csv'
    p.write_bytes(b'time_s,fz_N\n0.0,1\n0.001,2\n\xff\xfe,3\n0.003,4\n')
    got = []
    with pytest.raises(DataError, match=r'binary.csv: not a text file \(line 4\)'):
        for block in open_recording(p):
            got.append(block.fz)
    assert np.concatenate(got).tolist() == [1.0, 2.0]


def test_csv_bad_row_is_skipped_and_the_stances_around_it_are_kept(tmp_path, treadmill):
    """One corrupt line in the middle of a stance of the bundled trial: skipped, reported in
    one line with its line number, and the same stances are found (the lost sample is a
    repaired one-sample gap)."""
    from grf_modal.segment import segment
    lines = open(treadmill.source).read().splitlines()
    lines[1001] = 'oops,not-a-number'                     # file line 1002, t = 1.000 s
    p = tmp_path / 'one_bad_row.csv'
    p.write_text('\n'.join(lines) + '\n')
    rec = read_recording(p)
    assert rec.warnings == (f'{p}: skipped 1 bad row (line 1002)',)
    assert rec.t.size == treadmill.t.size - 1
    clean, skipped = segment(treadmill.t, treadmill.fz), segment(rec.t, rec.fz)
    assert len(skipped) == len(clean)
    np.testing.assert_allclose([(s.touchdown_s, s.liftoff_s) for s in skipped],
                               [(s.touchdown_s, s.liftoff_s) for s in clean], atol=1e-3)


def rewritten_block(treadmill, start=3146, back=8):
    """The bundled trial with `back` rows written again after row `start` (a logger that
    rewrote a block: stamps fall back from 3.146 to 3.138 s), and those rows' line numbers."""
    i = np.r_[0:start, start - back:treadmill.t.size]
    return treadmill.t[i], treadmill.fz[i], (start + 2, start + 1 + back)


def write_rows(path, t, f):
    path.write_text('time_s,fz_N\n' + ''.join(f'{a:.3f},{b:.2f}\n' for a, b in zip(t, f)))


def test_csv_rows_whose_time_runs_back_are_dropped_as_the_live_segmenter_drops_them(
        tmp_path, treadmill):
    """Rows whose stamps repeat or fall back are dropped, counted by reason and named in one
    warning line each; the stances are those of the live segmenter fed the faulty stream
    sample by sample."""
    from grf_modal.segment import StanceSegmenter
    from grf_modal.segment import segment
    from grf_modal.stamps import to_ns
    t, f, (first, last) = rewritten_block(treadmill)
    p = tmp_path / 'twice.csv'
    write_rows(p, t, f)
    rec = read_recording(p)
    assert rec.warnings == (f'{p}: dropped 1 sample with duplicate stamps (line {last})',
                            f'{p}: dropped 7 samples with stamps that ran backwards '
                            f'(lines {first}-{last - 1})')
    assert rec.t.size == treadmill.t.size and (np.diff(rec.t) > 0).all()
    live = StanceSegmenter()
    online = [s for ti, fi in zip(np.round(t, 3), np.round(f, 2))
              if (s := live.push_ns(to_ns(ti), fi)) is not None] + live.flush()
    offline = segment(rec.t, rec.fz)
    assert (live.counters['rejected_duplicate_stamp'], live.counters['rejected_out_of_order']) \
        == (1, 7)
    assert [(s.index, s.touchdown_s, s.liftoff_s) for s in offline] == \
        [(s.index, s.touchdown_s, s.liftoff_s) for s in online]


def test_csv_rows_whose_time_runs_backwards_are_named_by_their_lines(tmp_path):
    p = tmp_path / 'back.csv'
    p.write_text('time_s,fz_N\n0.0,1\n0.002,1\n0.001,1\n0.0015,1\n0.003,1\n')
    rec = read_recording(p)
    assert rec.t.tolist() == [0.0, 0.002, 0.003]
    assert rec.warnings == (f'{p}: dropped 2 samples with stamps that ran backwards '
                            '(lines 4-5)',)


def test_strict_refuses_a_csv_whose_time_runs_back(tmp_path):
    p = tmp_path / 'back.csv'
    p.write_text('time_s,fz_N\n0.0,1\n0.002,1\n0.001,1\n')
    with pytest.raises(DataError, match=f'{p}:4: time_s does not increase'):
        read_recording(p, strict=True)


def test_mot_rows_whose_time_runs_back_are_dropped_too(tmp_path):
    p = tmp_path / 'back.mot'
    p.write_text(mot_text(['time', 'ground_force_vy'],
                          [(0.0, 1), (0.001, 2), (0.001, 3), (0.002, 4)]))
    rec = read_recording(p)
    assert rec.t.tolist() == [0.0, 0.001, 0.002] and rec.fz.tolist() == [1, 2, 4]
    assert 'dropped 1 sample with duplicate stamps (line 10)' in rec.warnings[0]


def mot_text(columns, rows):
    head = 'grf.mot\nversion=1\nnRows={}\nnColumns={}\ninDegrees=yes\nendheader\n'.format(
        len(rows), len(columns))
    return head + '\t'.join(columns) + '\n' + ''.join(
        '\t'.join(f'{v:.6f}' for v in r) + '\n' for r in rows)


def test_mot_sums_the_vertical_force_of_every_plate(tmp_path):
    cols = ['time', 'r_ground_force_vx', 'r_ground_force_vy', 'l_ground_force_vy']
    rows = [[i / 1000, 1.0, 100.0 + i, 50.0] for i in range(10)]
    p = tmp_path / 'grf.mot'
    p.write_text(mot_text(cols, rows))
    rec = read_recording(p)
    np.testing.assert_allclose(rec.fz, [150.0 + i for i in range(10)])
    rec_r = read_recording(p, column='r_ground_force_vy')
    np.testing.assert_allclose(rec_r.fz, [100.0 + i for i in range(10)])


def test_mot_without_a_vertical_column_says_which_option(tmp_path):
    p = tmp_path / 'x.mot'
    p.write_text(mot_text(['time', 'fz'], [[0.0, 1.0]]))
    with pytest.raises(DataError, match='pass --column'):
        read_recording(p)


def test_unknown_suffix_is_refused(tmp_path):
    p = tmp_path / 'x.xlsx'
    p.write_text('')
    with pytest.raises(DataError, match="unknown format '.xlsx'"):
        read_recording(p)


def test_our_mcap_bag_reads_as_a_recording():
    """bags/sample_treadmill_3s was recorded by the pipeline from test/data/treadmill_3s.csv."""
    from grf_modal.ros.procs import ROOT
    from grf_modal.stamps import roundtrip
    bag = read_recording(ROOT / 'bags' / 'sample_treadmill_3s')
    csv = read_recording(ROOT / 'test' / 'data' / 'treadmill_3s.csv')
    np.testing.assert_array_equal(bag.fz, csv.fz)
    np.testing.assert_array_equal(bag.t, [roundtrip(t) for t in csv.t])


def test_bag_without_the_wrench_topic_names_the_topics():
    from grf_modal.ros.procs import ROOT
    with pytest.raises(DataError, match='no topic'):
        read_recording(ROOT / 'test' / 'data' / 'rosbag2' / 'wbag')


C3D = Path(__file__).parent / 'data' / 'two_plates.c3d'


def test_c3d_plate_force_with_scale_offset_and_sign_applied():
    """test/data/make_c3d.py stored -Fz / 0.5 + 10 (raw) for plate 1: read back in N, up."""
    rec = read_recording(C3D)
    csv = np.loadtxt(Path(__file__).parent / 'data' / 'treadmill_3s.csv', delimiter=',',
                     skiprows=1)[:1000, 1]
    assert rec.rate_hz == pytest.approx(1000.0)
    np.testing.assert_allclose(rec.fz, csv, atol=1e-3)          # float32 storage
    np.testing.assert_allclose(read_recording(C3D, plate=0, vertical_sign=-1).fz, csv,
                               atol=1e-3)


def test_c3d_empty_plate_and_unknown_units_say_which_option():
    with pytest.raises(DataError, match='pass --vertical-sign'):
        read_recording(C3D, plate=1)
    assert read_recording(C3D, plate=1, vertical_sign=1).fz.max() == pytest.approx(0.0)
    kn = read_recording(C3D, units='kN')
    assert kn.fz.max() == pytest.approx(1000 * read_recording(C3D).fz.max(), rel=1e-6)


def test_option_of_another_format_is_refused(tmp_path):
    with pytest.raises(DataError, match='does not apply'):
        read_recording(Path(__file__).parent / 'data' / 'treadmill_3s.csv', plate=0)


def test_csv_column_picks_one_plate_of_a_split_belt_file(tmp_path):
    p = tmp_path / 'belts.csv'
    p.write_text('time_s,fz_belt1_N,fz_belt2_N\n0.0,10,20\n0.001,11,21\n')
    assert read_recording(p, column='fz_belt2').fz == pytest.approx([20.0, 21.0])
    assert read_recording(p, column='fz_belt1_N').fz == pytest.approx([10.0, 11.0])
    with pytest.raises(DataError, match='missing column fz_N'):
        read_recording(p)


def test_csv_columns_joined_by_plus_are_summed(tmp_path):
    p = tmp_path / 'belts.csv'
    p.write_text('time_s,fz_belt1_N,fz_belt2_kN\n0.0,10,0.02\n0.001,11,0.021\n')
    assert read_recording(p, column='fz_belt1_N+fz_belt2').fz == pytest.approx([30.0, 32.0])
    with pytest.raises(DataError, match='missing column fz_belt3_N'):
        read_recording(p, column='fz_belt1_N+fz_belt3_N')


def test_each_format_names_its_plates(tmp_path):
    from grf_modal.io.formats import format_of
    p = tmp_path / 'belts.csv'
    p.write_text('time_s,fz_belt1_N,fx_N,fz_belt2_kN,fz_N_note\n0.0,10,1,0.02,3\n')
    mot = Path(__file__).resolve().parents[1] / 'data' / 'examples' / 'trial.mot'
    c3d = Path(__file__).resolve().parent / 'data' / 'two_plates.c3d'
    assert format_of(p).plates(p) == ['fz_belt1_N', 'fz_belt2_kN']
    assert format_of(mot).plates(mot) == ['ground_force_vy']
    assert format_of(c3d).plates(c3d) == ['0', '1']
