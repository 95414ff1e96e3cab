"""A long run of the whole graph at 2 kHz: nothing lost, memory flat, CPU per node.

A recording of --minutes at 2 kHz (tiles of the bundled trial resampled,
grf_modal.synthetic.long_run) is played in real time through player, segmenter, decomposer,
simulator, recorder and the Foxglove server, each its own process over DDS in an isolated
domain. Each node's RSS (/proc, VmRSS) and CPU time are sampled every 5 s. At the end the
recorder's bag is read back with mcap's own reader: every sample of the file must be in it
once, and every stance that `grf-modal segment` finds in the file must have its stance/modes
message (by index).

    python bench/soak.py [--minutes 60]
"""
import argparse
import os
from pathlib import Path
import signal
import sys
import tempfile
import threading
import time

import numpy as np

from grf_modal.ros.procs import Graph
from grf_modal.segment import segment
from graphs import read_bags
from graphs import start_six
from graphs import trial_2k

NODES = ('recorder', 'foxglove', 'simulator', 'decomposer', 'segmenter', 'player')


def rss_mb(pid: int) -> float:
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    return float('nan')


def cpu_s(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def sampler(procs, samples, stop):
    """Every 5 s, (seconds since start, {node: (RSS MB, CPU s)}) while stop is not set."""
    start = time.monotonic()
    while not stop.wait(5.0):
        row = {}
        for name, p in procs.items():
            try:
                row[name] = (rss_mb(p.pid), cpu_s(p.pid))
            except (OSError, IndexError):
                pass
        samples.append((time.monotonic() - start, row))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--minutes', type=float, default=60.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix='grf_bench_soak_') as tmp:
        tmp = Path(tmp)
        path = tmp / 'soak_2000Hz.csv'
        rec = trial_2k(path, 60.0 * args.minutes)
        stances = [s for s in segment(rec.t, rec.fz) if s.complete]
        expected = {s.touchdown_s for s in stances}
        bag = tmp / 'bag'
        g = Graph(tmp)
        samples, stop = [], threading.Event()
        try:
            start_six(g, bag, path)
            thread = threading.Thread(target=sampler, args=(g.procs, samples, stop))
            thread.start()
            start = time.monotonic()
            code = g.wait('player', timeout=60.0 * args.minutes * 1.5 + 120)
            wall = time.monotonic() - start
            g.wait_for_log('decomposer', f'stance {stances[-1].index}:', timeout=120)
            stop.set()
            thread.join()
            for name in ('segmenter', 'decomposer', 'simulator', 'foxglove'):
                g.stop(name)
            g.stop('recorder', sig=signal.SIGTERM)
        finally:
            stop.set()
            g.close()
        stamps, fits = read_bags([bag])
    touched = {t for t, _ in fits}
    want = np.rint(rec.t * 1e9).astype(np.int64)
    print(f'{args.minutes:g} min at 2 kHz ({want.size} samples, {len(expected)} stances), '
          f'played in {wall:.0f} s (player exit {code})')
    print(f'samples in the bag: {stamps.size} ({np.unique(stamps).size} distinct), missing '
          f'{np.setdiff1d(want, stamps).size}; stances with stance/modes: '
          f'{len(touched & expected)} of {len(expected)}, missing {len(expected - touched)}')
    first = next((row for s, row in samples if s >= 60.0), samples[0][1] if samples else {})
    print(f'{"node":12} {"RSS at 1 min":>12} {"RSS at last":>11} {"growth MB":>10} '
          f'{"MB/min":>7} {"CPU %":>6}')
    for name in NODES:
        alive = [(s, row[name]) for s, row in samples if name in row and
                 np.isfinite(row[name][0])]       # the player exits at the end of the file
        if name in first and alive:
            (at, last), span = alive[-1], (alive[-1][0] - 60.0) / 60.0
            grow = last[0] - first[name][0]
            print(f'{name:12} {first[name][0]:>12.1f} {last[0]:>11.1f} {grow:>10.1f} '
                  f'{grow / max(span, 1e-9):>7.2f} {100.0 * last[1] / at:>6.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
