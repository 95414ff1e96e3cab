"""Recordings of any length: readers yield blocks, stances are fitted as they complete, rows
are written as they come, and a cut file, a cut bag or Ctrl-C keep every stance before it."""
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from grf_modal.offline.analysis import analyse
from grf_modal.offline.analysis import analyse_stream
from grf_modal.io import text_rows
from grf_modal.io.recording import Block
from grf_modal.io.results import finite
from grf_modal.io.recording import open_recording
from grf_modal.io.recording import read_recording
from grf_modal.segment import segment
from grf_modal.synthetic import long_run

ROOT = Path(__file__).resolve().parents[1]


def edges(stances):
    return [(s.touchdown_s, s.liftoff_s) for s in stances if s.complete]


def rows_without_timing(results):
    rows = [finite(r.row()) for r in results]      # NaN as None: comparable
    for r in rows:
        r.pop('fit_ms')
    return rows


def test_csv_read_in_small_blocks_is_the_whole_file(monkeypatch, treadmill):
    monkeypatch.setattr(text_rows, 'BLOCK_BYTES', 997)       # ~38 rows, lines cut anywhere
    rec = read_recording(treadmill.source)
    assert len(list(open_recording(treadmill.source))) > 700
    for name in ('t', 'fz', 'fx', 'fy'):
        np.testing.assert_array_equal(getattr(rec, name), getattr(treadmill, name))


def test_a_bad_row_in_a_small_block_is_skipped_alone(monkeypatch, tmp_path, treadmill):
    monkeypatch.setattr(text_rows, 'BLOCK_BYTES', 997)
    lines = Path(treadmill.source).read_text().splitlines()
    lines[40] = '0.039,12x'
    p = tmp_path / 'bad.csv'
    p.write_text('\n'.join(lines) + '\n')
    rec = read_recording(p)
    assert rec.warnings == (f'{p}: skipped 1 bad row (line 41)',)
    assert rec.t.size == treadmill.t.size - 1 and 0.039 not in rec.t


def test_a_csv_cut_mid_row_keeps_every_stance_before_the_cut(tmp_path, treadmill):
    text = Path(treadmill.source).read_text()
    cut = text.index('\n', len(text) * 2 // 3) + 8          # 7 characters into a row
    p = tmp_path / 'cut.csv'
    p.write_text(text[:cut])
    rec = read_recording(p)
    assert len(rec.warnings) == 1 and 'ends mid-row' in rec.warnings[0]
    whole, part = edges(segment(treadmill.t, treadmill.fz)), edges(segment(rec.t, rec.fz))
    before = [e for e in whole if e[1] < rec.t[-1] - 0.05]
    assert part[:len(before)] == before and len(part) >= len(before)


def test_mot_skips_a_bad_row_with_one_warning(tmp_path):
    head = 'grf.mot\nversion=1\nendheader\ntime\tground_force_vy\n'
    rows = ''.join(f'{i / 1000:.3f}\t{100.0 + i}\n' for i in range(10))
    p = tmp_path / 'grf.mot'
    p.write_text(head + rows.replace('0.004\t104.0', '0.004\toops'))
    rec = read_recording(p)
    assert rec.t.size == 9 and rec.warnings == (f'{p}: skipped 1 bad row (line 9)',)


def test_a_bag_cut_mid_chunk_gives_the_stances_before_the_cut(tmp_path):
    src = ROOT / 'bags' / 'sample_treadmill_3s'
    whole = read_recording(src)
    mcap = next(src.glob('*.mcap'))
    bag = tmp_path / 'cut'
    bag.mkdir()
    data = mcap.read_bytes()
    (bag / mcap.name).write_bytes(data[:int(len(data) * 0.7)])      # no summary, no metadata
    stream = open_recording(bag)
    cut = stream.collect()
    assert 0 < cut.t.size < whole.t.size
    np.testing.assert_array_equal(cut.fz, whole.fz[:cut.t.size])
    assert len(stream.warnings) == 1 and 'truncated record' in stream.warnings[0]
    part, full = edges(segment(cut.t, cut.fz)), edges(segment(whole.t, whole.fz))
    assert part and part == full[:len(part)]


def test_fits_come_while_the_recording_is_still_being_read(treadmill):
    read = [0]

    def blocks():
        for i in range(0, treadmill.t.size, 1000):
            read[0] += 1
            yield Block(treadmill.t[i:i + 1000], treadmill.fz[i:i + 1000])
    results = analyse_stream(blocks(), prior='none')
    first = next(r for r in results if r.fit is not None)
    assert first.fit.ok and read[0] <= 3          # the first stance ends before 1.2 s
    results.close()


def test_streamed_blocks_fitted_in_two_processes_equal_the_whole_recording(treadmill):
    blocks = [Block(treadmill.t[i:i + 777], treadmill.fz[i:i + 777])
              for i in range(0, treadmill.t.size, 777)]
    streamed = list(analyse_stream(iter(blocks), workers=2))
    assert rows_without_timing(streamed) == rows_without_timing(analyse(treadmill))
    assert sum(r.fit is not None for r in streamed) >= 90


@pytest.fixture(scope='module')
def three_minutes(tmp_path_factory, treadmill):
    p = tmp_path_factory.mktemp('long') / 'long.csv'
    with p.open('w') as fh:
        fh.write('time_s,fz_N\n')
        for t, f in long_run(treadmill.t, treadmill.fz, 180.0):
            np.savetxt(fh, np.column_stack([t, f]), delimiter=',', fmt=['%.6f', '%.2f'])
    return p


def test_ctrl_c_leaves_valid_json_of_the_stances_done(three_minutes):
    """SIGINT while fitting a 3 minute recording: exit 130, and stdout is one JSON document
    whose rows are whole stances, with "interrupted": true."""
    p = three_minutes
    proc = subprocess.Popen([sys.executable, '-u', '-m', 'grf_modal.cli', 'fit', '--json',
                             '--prior', 'none', str(p)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    seen = []
    for line in proc.stdout:                      # wait until five rows have been written
        seen.append(line)
        if sum('"index"' in x for x in seen) >= 5:
            break
    proc.send_signal(signal.SIGINT)
    rest, err = proc.stdout.read(), proc.stderr.read()      # (communicate skips a buffer)
    proc.wait(timeout=60)
    doc = json.loads(''.join(seen) + rest)
    assert proc.returncode == 130, err
    assert doc['interrupted'] is True and 'interrupted' in err
    assert 5 <= len(doc['stances']) < 500
    assert all(r['status'] in ('ok', 'partial') for r in doc['stances'])


def test_ctrl_c_during_a_report_leaves_complete_tables(three_minutes, tmp_path):
    out = tmp_path / 'report'
    proc = subprocess.Popen([sys.executable, '-m', 'grf_modal.cli', 'report', str(three_minutes),
                             '--out', str(out), '--prior', 'none', '--workers', '2'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (
            (out / 'stances.csv').exists() and os.path.getsize(out / 'stances.csv') > 20_000):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    doc = json.loads((out / 'stances.json').read_text())
    rows = (out / 'stances.csv').read_text().splitlines()
    assert doc['interrupted'] is True and 5 <= len(doc['stances']) == len(rows) - 1 < 500


def test_bag_info_counts_a_cut_bag_from_its_records(tmp_path):
    src = ROOT / 'bags' / 'sample_treadmill_3s'
    mcap = next(src.glob('*.mcap'))
    (tmp_path / 'b').mkdir()
    data = mcap.read_bytes()
    (tmp_path / 'b' / mcap.name).write_bytes(data[:len(data) // 2])
    out = subprocess.run([sys.executable, '-m', 'grf_modal.cli', 'bag-info',
                          str(tmp_path / 'b')], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0
    assert 'force_plate/wrench' in out.stdout and 'truncated record' in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def run_on_a_terminal(args, timeout=120):
    """(exit code, what the command wrote to stderr) with stderr a pseudo-terminal."""
    import fcntl
    import pty
    import struct
    import termios
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack('HHHH', 40, 160, 0, 0))  # 160 columns
    proc = subprocess.Popen([sys.executable, '-m', 'grf_modal.cli', *map(str, args)],
                            stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:                       # the other end closed
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.wait(timeout=timeout), b''.join(chunks).decode(errors='replace')


def test_a_terminal_shows_a_progress_bar_with_the_stances_found(three_minutes):
    code, err = run_on_a_terminal(['fit', '--json', '--prior', 'none', three_minutes])
    assert code == 0, err
    counts = [int(n) for n in __import__('re').findall(r'(\d+) stances found', err)]
    assert len(counts) >= 2 and counts == sorted(counts) and counts[-1] > 500
    assert '100%' in err


def test_batch_shows_a_progress_bar_of_recordings(tmp_path):
    code, err = run_on_a_terminal(['batch', ROOT / 'test' / 'data' / 'treadmill_3s.csv',
                                   ROOT / 'bags' / 'sample_treadmill_3s',
                                   '--out', tmp_path / 'o'])
    assert code == 0, err
    assert '2/2' in err and '18 stances' in err
