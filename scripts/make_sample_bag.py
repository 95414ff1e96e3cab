"""Record bags/sample_treadmill_3s with the pipeline: player, segmenter, decomposer, simulator.

    python scripts/make_sample_bag.py [OUT]      (default: bags/sample_treadmill_3s)

test/data/treadmill_3s.csv (3.2 s of the bundled trial) is played in real time through the
nodes, in their own processes over DDS in an isolated domain, and the recorder writes every
project topic and /diagnostics. The messages' contents are the same every time (stamps from
the data, fits deterministic); their log times are when the recorder received them.
"""
from pathlib import Path
import shutil
import signal
import sys
import tempfile

from grf_modal.io.recording import read_recording
from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import ROOT
from grf_modal.ros.procs import wait_graph
from grf_modal.segment import segment

SOURCE = ROOT / 'test' / 'data' / 'treadmill_3s.csv'
TOPICS = ['force_plate/wrench', 'stance/window', 'stance/modes', 'model/wrench', 'lpm/wrench',
          'lpm/comparison', '/diagnostics']
MATCHED = {'/force_plate/wrench': 2, '/stance/window': 2, '/stance/modes': 2,
           '/model/wrench': 1, '/lpm/wrench': 1, '/lpm/comparison': 1}


def record(out: Path) -> Path:
    """Record the sample bag into out (replaced); return it."""
    rec = read_recording(SOURCE)
    last = max(s.index for s in segment(rec.t, rec.fz) if s.complete)
    with tempfile.TemporaryDirectory(prefix='grf_sample_bag_') as tmp:
        bag = Path(tmp) / out.name            # the bag's files are named after it
        g = Graph(tmp)
        try:
            g.start('recorder', f'output:={bag}', f'topics:={TOPICS}'.replace("'", '"'))
            g.start('decomposer')
            g.start('segmenter')
            g.start('simulator')
            wait_graph(g.env, MATCHED)
            g.wait_for_matched('decomposer', 'stance/modes', 2, timeout=30)
            g.start('player', f'file:={SOURCE}', 'wait_for_subscribers:=2')
            if g.wait('player', timeout=120) != 0:
                raise RuntimeError(g.log('player'))
            g.wait_for_log('decomposer', f'stance {last}:', timeout=120)
            for name in ('segmenter', 'decomposer', 'simulator'):
                g.stop(name)
            if g.stop('recorder', sig=signal.SIGTERM) != 0:
                raise RuntimeError(g.log('recorder'))
        finally:
            g.close()
        if out.exists():
            shutil.rmtree(out)
        shutil.copytree(bag, out)
    return out


if __name__ == '__main__':
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / 'bags' / 'sample_treadmill_3s'
    print(f'recorded {record(target)}')
