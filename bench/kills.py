"""Each node SIGKILLed once mid-stream and restarted: what is lost, what is published twice.

A --minutes recording at 2 kHz (tiles of the bundled trial resampled,
grf_modal.synthetic.long_run) plays in real time through segmenter, decomposer, simulator,
recorder and the Foxglove server, each its own process over DDS in an isolated domain. One
node after another is SIGKILLed and restarted --down seconds later (the recorder into a second
bag). At the end the killed recorder's bag is repaired by `bag-repair` and both bags are read
back with mcap's reader and with rosbags: printed, every stance `grf-modal segment` finds in
the file against the stance/modes first fits in the bags (by touchdown: a restarted segmenter
numbers its stances afresh), which of the missing ones fell while the segmenter was down, the
stances published more than once, and the runs of wrench samples missing from both bags. The
player is the source: killing it ends the stream, so it is not killed.

    python bench/kills.py [--minutes 1.5] [--down 2] [--keep DIR]
"""
import argparse
from pathlib import Path
import re
import signal
import sys
import tempfile
import time

import numpy as np

from grf_modal.io.bag_repair import repair_bag
from grf_modal.ros.procs import Graph
from grf_modal.segment import segment
from graphs import read_bags
from graphs import start_six
from graphs import TOPICS
from graphs import trial_2k

MATCH_S = 0.005
KILLED = ('segmenter', 'decomposer', 'simulator', 'recorder', 'foxglove')


def rosbags_count(bags) -> int:
    """Give the messages rosbags reads in the bags."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore
    from rosbags.typesys import Stores
    count = 0
    for bag in bags:
        with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
            count += reader.message_count
    return count


def segmenter_gap(logs) -> tuple[float, float]:
    """Give the data time (s) the segmenter was down: from the killed one's last logged stance
    (its liftoff) to the restarted one's first whole stance (its touchdown)."""
    stance = re.compile(r'\[segmenter\]: stance \d+: ([\d.]+)-([\d.]+) s,.*flags (\S+)')
    before = [m for m in stance.finditer(logs['segmenter'])]
    after = [m for m in stance.finditer(logs['segmenter2']) if 'partial' not in m.group(3)]
    return (float(before[-1].group(2)) if before else 0.0,
            float(after[0].group(1)) if after else float('inf'))


def runs(stamps, gap_ns=2_000_000):
    """Give the (first, last) stamps of each run of consecutive stamps (ns)."""
    if not stamps.size:
        return []
    cut = np.flatnonzero(np.diff(stamps) > gap_ns)
    return list(zip(stamps[np.r_[0, cut + 1]], stamps[np.r_[cut, stamps.size - 1]]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--minutes', type=float, default=1.5)
    ap.add_argument('--down', type=float, default=2.0, help='seconds each node stays down')
    ap.add_argument('--keep', default='', help='keep the logs and bags in this directory')
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix='grf_bench_kills_') as tmp:
        tmp = Path(args.keep or tmp)
        tmp.mkdir(parents=True, exist_ok=True)
        path = tmp / 'kills_2000Hz.csv'
        rec = trial_2k(path, 60.0 * args.minutes)
        expected = [s for s in segment(rec.t, rec.fz) if s.complete]
        bags = [tmp / 'bag1', tmp / 'bag2']
        downtime = {}
        g = Graph(tmp)
        try:
            start_six(g, bags[0], path)
            start = time.monotonic()
            span = 60.0 * args.minutes
            for k, node in enumerate(KILLED):
                at = span * (k + 1) / (len(KILLED) + 1)
                time.sleep(max(0.0, at - (time.monotonic() - start)))
                g.procs[node].send_signal(signal.SIGKILL)
                g.procs[node].wait(timeout=10)
                down = time.monotonic() - start
                time.sleep(args.down)
                params = {'recorder': [f'output:={bags[1]}',
                                       f'topics:={TOPICS}'.replace("'", '"')],
                          'foxglove': ['port:=0']}.get(node, [])
                g.start(node, *params, name=f'{node}2')
                downtime[node] = (down, time.monotonic() - start)
                print(f'{node}: killed at {down:.1f} s of data, restarted at '
                      f'{downtime[node][1]:.1f} s', flush=True)
            code = g.wait('player', timeout=span * 1.5 + 120)
            last = expected[-1].touchdown_s
            fitted, quiet = -1, time.monotonic()
            while time.monotonic() - quiet < 3.0:      # until the fits stop coming for 3 s
                n = g.log('decomposer2').count(': NRMSE')
                fitted, quiet = n, (time.monotonic() if n != fitted else quiet)
                time.sleep(0.2)
            for name in ('segmenter2', 'decomposer2', 'simulator2', 'foxglove2'):
                g.stop(name)
            g.stop('recorder2', sig=signal.SIGTERM)
        finally:
            g.close()
        logs = {name: g.log(name) for name in ('segmenter', 'segmenter2')}
        report = repair_bag(bags[0])
        stamps, fits = read_bags(bags)
        count = rosbags_count(bags)
    unique = set(fits)           # a message in both bags (the second's history) is one
    touch = np.array(sorted(t for t, _ in unique))
    # a restarted segmenter's baseline, and so its edges, may differ by a sample from the
    # whole file's: a published stance is the expected one within MATCH_S of its touchdown
    near = [np.flatnonzero(np.abs(touch - s.touchdown_s) <= MATCH_S) for s in expected]
    missing = [s for s, k in zip(expected, near) if not k.size]
    twice = sum(k.size > 1 for k in near)       # a stance with two different first fits
    seg_down = segmenter_gap(logs)
    in_down = [s for s in missing if seg_down[0] < s.touchdown_s < seg_down[1]]
    want = np.rint(rec.t * 1e9).astype(np.int64)
    lost = np.setdiff1d(want, stamps)

    print(f'{args.minutes:g} min at 2 kHz ({want.size} samples, {len(expected)} stances, '
          f'last touchdown {last:.1f} s), player exit {code}; bag-repair: '
          f'{report.messages} messages in the killed bag; rosbags read {count} in both')
    print(f'stances with a first fit: {len(expected) - len(missing)} of {len(expected)}; '
          f'missing {len(missing)}, of which {len(in_down)} while the segmenter was down '
          f'(data {seg_down[0]:.2f}-{seg_down[1]:.2f} s: after the killed one\'s last stance, '
          f'before the restarted one\'s first whole stance); published twice: {twice}')
    print(f'wrench samples missing: {lost.size}, in runs (data s): '
          + ', '.join(f'{a / 1e9:.2f}-{b / 1e9:.2f}' for a, b in runs(lost))
          + f' (the recorder was down {downtime["recorder"][1] - downtime["recorder"][0]:.1f}'
          ' s)')
    print('missing stances (touchdown s): ' + ', '.join(f'{s.touchdown_s:.2f}' for s in missing))
    return 0


if __name__ == '__main__':
    sys.exit(main())
