"""How often a player stalls: each kind (the player, the looping player, the bag player)
started many times, each with a fresh plain rclpy subscriber started first, in its own DDS
domain; a start stalls when its subscriber counts fewer samples than the stream holds (the
player and the bag player wait for the subscriber by default). Prints the stall rate of each
kind and the counts of the stalled starts.

    python bench/stall.py [--starts 100] [--kinds player,player_loop,bag_player]
"""
import argparse
from pathlib import Path
import subprocess
import sys
import tempfile

from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import ROOT

FILE = ROOT / 'test' / 'data' / 'treadmill_3s.csv'         # 3200 samples at 1 kHz
BAG = ROOT / 'bags' / 'sample_treadmill_3s'                # 3200 wrench samples
WAIT = 'wait_for_subscribers:=1'      # the default now; given for earlier versions' runs
KINDS = {   # kind -> (node, its parameters, samples the subscriber must count)
    'player': ('player', [f'file:={FILE}', 'rate:=4.0', WAIT], 3200),
    'player_loop': ('player', [f'file:={FILE}', 'rate:=4.0', 'loop:=true', WAIT], 8000),
    'bag_player': ('bag_player', [f'bag:={BAG}', 'rate:=4.0',
                                  'topics:=["/force_plate/wrench"]', WAIT], 3200),
}


def one_start(tmp: Path, kind: str) -> tuple[int, bool, str]:
    """(samples a fresh subscriber counted of one start of kind, whether the subscriber hung
    after it printed its count, the node's log)."""
    node, params, expected = KINDS[kind]
    g = Graph(tmp)
    try:
        sub = subprocess.Popen([sys.executable, str(Path(__file__).parent / 'stall_sub.py'),
                                str(expected), '3.0'], env=g.env, stdout=subprocess.PIPE,
                               text=True)
        assert sub.stdout.readline().strip() == 'subscribed'
        g.start(node, *params)
        count = int(sub.stdout.readline().split()[-1])     # printed before rclpy shuts down
        try:
            sub.wait(timeout=10)
            hung = False
        except subprocess.TimeoutExpired:
            sub.kill()
            sub.wait()
            hung = True
        return count, hung, g.log(node)
    finally:
        g.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--starts', type=int, default=100)
    ap.add_argument('--kinds', default=','.join(KINDS))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for kind in args.kinds.split(','):
            expected = KINDS[kind][2]
            stalled, hung = [], 0
            for i in range(args.starts):
                n, sub_hung, log = one_start(Path(tmp) / f'{kind}{i}', kind)
                hung += sub_hung
                if n < expected:
                    stalled.append(n)
                    if len(stalled) == 1:
                        print(f'{kind}: the first stalled start\'s log:\n{log}', flush=True)
            print(f'{kind:12} {len(stalled)} of {args.starts} starts stalled '
                  f'({100 * len(stalled) / args.starts:.1f} %); counts {stalled}; subscribers '
                  f'that hung at exit: {hung}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
