"""The demo: the whole graph on the bundled real data, in separate processes.

recorder + decomposer + segmenter + simulator (compare) + a stance/modes printer, then the
player at real time (--rate); prints a per-stance table as fits arrive, then each foot's runner
poles (its last runner/modes) and a summary per foot and runner pole of mode 2, and leaves an
MCAP bag.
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

from grf_modal.errors import GrfModalError
from grf_modal.io.bag_reader import labelled_arrays
from grf_modal.io.codec import decode_runner_modes
from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import ROOT
from grf_modal.ros.procs import wait_graph

TOPICS = ['force_plate/wrench', 'stance/window', 'stance/modes', 'model/wrench', 'lpm/wrench',
          'lpm/comparison', 'runner/modes']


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
        for name in ('print_modes', 'simulator', 'segmenter', 'decomposer', 'foxglove'):
            if name in g.procs:
                g.stop(name)
        g.stop('recorder', sig=signal.SIGTERM)
        _runner(out)
        _summary(g)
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


def _runner(bag: Path) -> None:
    """Print each foot's last runner/modes: its poles, lowest f_n first."""
    last = {}
    try:
        for dims, data in labelled_arrays(bag, '/runner/modes'):
            m = decode_runner_modes(dims, data)
            last[int(m['foot'])] = m
    except (GrfModalError, OSError) as exc:
        print(f'runner/modes not read from the bag: {exc}')
    for foot, m in sorted(last.items()):
        poles = ', '.join(
            f"{m[f'fn{k}_hz']:.2f}+-{m[f'se_fn{k}_hz']:.2f} Hz zeta {m[f'zeta{k}']:.3f}"
            + (' (varies)' if m[f'varies{k}'] == 1 else '') for k in range(1, int(m['order']) + 1))
        print(f"runner, foot {foot} (last {int(m['n_stances'])} stances, order "
              f"{int(m['order'])}): {poles}", flush=True)


def _summary(g) -> None:
    """Mean +- sd per foot and runner pole of mode 2 (mode2_pole) of the printed columns.

    A revised stance counts by its last row; never mean +- sd over two runner poles.
    """
    lines = _rows(g)
    if len(lines) < 2:
        return
    header = lines[0].split()
    rows = list({x.split()[0]: dict(zip(header, x.split())) for x in lines[1:]}.values())
    print('per foot and runner pole of mode 2 (mean +- sd): ' + '  '.join(SUMMARY))
    for foot in sorted({r['foot'] for r in rows}):
        mine = [r for r in rows if r['foot'] == foot]
        for pole in sorted({r['pole'] for r in mine}, key=float):
            group = [r for r in mine if r['pole'] == pole]
            cells = []
            for key in SUMMARY:
                v = np.array([float(r[key]) for r in group])
                v = v[np.isfinite(v)]
                cells.append(f'{v.mean():.3g}+-{v.std():.2g}' if v.size else 'nan')
            where = f'mode 2 on runner pole {pole}' if pole != '0' else 'no runner model yet'
            print(f'foot {foot}, {where} ({len(group)} of {len(mine)} stances): '
                  + '  '.join(cells), flush=True)


if __name__ == '__main__':
    sys.exit(main())
