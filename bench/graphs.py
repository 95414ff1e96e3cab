"""What the long-run benches share: the six-node graph at 2 kHz and what its bags hold.

Imported by bench/soak.py, bench/kills.py and bench/disk_stall.py (run from the repository:
a script's folder is on sys.path).
"""
from pathlib import Path

import numpy as np

from grf_modal.io.csv_reader import read_csv
from grf_modal.io.csv_reader import write_csv
from grf_modal.io.recording import default_recording_path
from grf_modal.ros.procs import wait_graph
from grf_modal.synthetic import long_run

TOPICS = ['force_plate/wrench', 'stance/window', 'stance/modes', 'model/wrench', 'lpm/wrench',
          'lpm/comparison', 'runner/modes']


def trial_2k(path: Path, seconds: float):
    """Write seconds of the bundled trial at 2 kHz (tiles, grf_modal.synthetic.long_run) to
    path as a CSV; give it read back (the stamps as a lab writes them)."""
    rec = read_csv(default_recording_path())
    blocks = list(long_run(rec.t, rec.fz, seconds, rate_hz=2000.0))
    write_csv(path, np.concatenate([b[0] for b in blocks]),
              np.concatenate([b[1] for b in blocks]))
    return read_csv(path)


def start_six(g, bag: Path, csv: Path) -> None:
    """Start recorder (into bag), Foxglove server, simulator, decomposer and segmenter, wait
    for their matching, then the player of csv in real time."""
    g.start('recorder', f'output:={bag}', f'topics:={TOPICS}'.replace("'", '"'))
    g.start('foxglove', 'port:=0')
    g.start('simulator')
    g.start('decomposer')
    g.start('segmenter')
    wait_graph(g.env, {'/force_plate/wrench': 3, '/stance/window': 2, '/stance/modes': 3})
    g.start('player', f'file:={csv}', 'wait_for_subscribers:=3')


def read_bags(bags):
    """(wrench stamps ns, [(touchdown_s, message data bytes)] of the stance/modes first fits)
    of the bags, with mcap's own reader and decoder."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    stamps, fits = [], []
    for bag in bags:
        for path in sorted(Path(bag).glob('*.mcap')):
            with path.open('rb') as fh:
                reader = make_reader(fh, decoder_factories=[DecoderFactory()])
                for _, ch, _, msg in reader.iter_decoded_messages(
                        topics=['/force_plate/wrench', '/stance/modes']):
                    if ch.topic == '/force_plate/wrench':
                        stamps.append(msg.header.stamp.sec * 1_000_000_000
                                      + msg.header.stamp.nanosec)
                        continue
                    field = {d.label: msg.data[d.stride] for d in msg.layout.dim}
                    if field['revised'] == 0:
                        fits.append((field['touchdown_s'],
                                     np.asarray(msg.data, dtype=float).tobytes()))
    return np.array(stamps, dtype=np.int64), fits
