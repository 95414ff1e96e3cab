"""The demo: the whole graph on the bundled real data, in separate processes.

recorder + decomposer + segmenter + simulator (compare) + a stance/modes printer, then the
player at real time (--rate); prints a per-stance table as fits arrive and leaves an MCAP bag.
"""
from __future__ import annotations

import argparse
from datetime import datetime
from pathlib import Path
import signal
import sys
import tempfile
import time

import numpy as np

from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import ROOT
from grf_modal.ros.procs import wait_graph

TOPICS = ['force_plate/wrench', 'stance/window', 'stance/modes', 'model/wrench', 'lpm/wrench',
          'lpm/comparison']


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--file', default='', help='recording to play (default: bundled data)')
    p.add_argument('--rate', type=float, default=1.0, help='playback speed factor')
    p.add_argument('--out', default='', help='bag directory (default out/demo_<time>)')
    p.add_argument('--domain-id', type=int, default=37)
    p.add_argument('--foxglove', action='store_true',
                   help='also serve the graph to Foxglove (WebSocket, port --foxglove-port)')
    p.add_argument('--foxglove-port', type=int, default=8765)
    args = p.parse_args(argv)
    stamp = datetime.now().strftime('demo_%Y%m%d_%H%M%S')
    out = Path(args.out or ROOT / 'out' / stamp).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    logs = Path(tempfile.mkdtemp(prefix='grf_modal_demo_'))
    g = Graph(logs, domain_id=args.domain_id)
    try:
        g.start('recorder', f'output:={out}', 'topics:=' + str(TOPICS).replace("'", '"'))
        g.start('decomposer')
        g.start('segmenter')
        g.start('simulator', 'mode:=compare', 'model:=lpm3_soft')
        g.start('print_modes', script=ROOT / 'examples' / 'print_modes.py')
        subs = {'/force_plate/wrench': 2, '/stance/window': 3, '/stance/modes': 3}
        if args.foxglove:
            g.start('foxglove', f'port:={args.foxglove_port}')
            g.wait_for_log('foxglove', 'Foxglove WebSocket server on', timeout=30)
            subs = {k: n + 1 for k, n in subs.items()}
            print(f'Foxglove: open ws://127.0.0.1:{args.foxglove_port} (Open connection > '
                  f'Foxglove WebSocket), then Import layout: '
                  f'{ROOT / "config" / "foxglove_layout.json"}', flush=True)
        wait_graph(g.env, subs)
        for node, topic in (('segmenter', 'stance/window'), ('decomposer', 'stance/modes')):
            try:
                g.wait_for_matched(node, topic, subs['/' + topic], timeout=15)
            except AssertionError:
                print(f'warning: {node} did not log that {topic} matched its '
                      f'{subs["/" + topic]} subscribers; the first stances may be missed')
        player = [f'wait_for_subscribers:={subs["/force_plate/wrench"]}', f'rate:={args.rate}']
        if args.file:
            player.append(f'file:={Path(args.file).resolve()}')   # nodes run in the log dir
        print(f'playing {"bundled treadmill data" if not args.file else args.file} at '
              f'x{args.rate:g}; recording to {out} (logs in {logs})', flush=True)
        g.start('player', *player)
        shown = 0
        while g.procs['player'].poll() is None:
            shown = _show(g, shown)
            time.sleep(0.2)
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and not _all_fitted(g):
            shown = _show(g, shown)
            time.sleep(0.2)
        time.sleep(0.5)
        _show(g, shown)
        _summary(g)
        for name in ('print_modes', 'simulator', 'segmenter', 'decomposer', 'foxglove'):
            if name in g.procs:
                g.stop(name)
        g.stop('recorder', sig=signal.SIGTERM)
        if g.procs['player'].returncode != 0:
            print(f"player failed: {g.log('player').strip()}", file=sys.stderr)
        print(g.log('recorder').strip().splitlines()[-1].split(']: ')[-1])
        print(f'bag: {out}  (open it in Foxglove or PlotJuggler, see README)')
        return 0 if g.procs['player'].returncode == 0 else 1
    finally:
        g.close()


def _rows(g) -> list[str]:
    """Return the printer's header and rows (examples/print_modes.py), no ROS log lines."""
    return [x for x in g.log('print_modes').splitlines()
            if x.split() and (x.split()[0].isdigit() or x.split()[:2] == ['stance', 'foot'])]


def _show(g, shown: int) -> int:
    lines = _rows(g)
    for line in lines[shown:]:
        print(line, flush=True)
    return len(lines)


def _all_fitted(g) -> bool:
    """Every full stance the segmenter published has been fitted and printed."""
    full = [x for x in g.log('segmenter').splitlines()
            if '[segmenter]: stance ' in x and 'partial' not in x]
    return len({x.split()[0] for x in _rows(g)[1:]}) >= len(full)


SUMMARY = ('contact_ms', 'impact_N', 'active_N', 'fn1_hz', 'fn2_hz', 'zeta2', 'nrmse_pct')


def _summary(g) -> None:
    """Mean +- sd per foot of the printed columns (a revised stance: its last row)."""
    lines = _rows(g)
    if len(lines) < 2:
        return
    header = lines[0].split()
    rows = list({x.split()[0]: dict(zip(header, x.split())) for x in lines[1:]}.values())
    print('per foot (mean +- sd): ' + '  '.join(SUMMARY))
    for foot in sorted({r['foot'] for r in rows}):
        mine = [r for r in rows if r['foot'] == foot]
        cells = []
        for key in SUMMARY:
            v = np.array([float(r[key]) for r in mine])
            v = v[np.isfinite(v)]
            cells.append(f'{v.mean():.3g}+-{v.std():.2g}' if v.size else 'nan')
        print(f'foot {foot} ({len(mine)} stances): ' + '  '.join(cells), flush=True)


if __name__ == '__main__':
    sys.exit(main())
