"""Latency from a stance's liftoff sample to its stance/modes message, by the recorder's receive
times, on the bundled real trial resampled to 2 kHz and played in real time, with player,
segmenter, decomposer and recorder as separate processes (real DDS).

The liftoff sample is the first sample at or after the interpolated liftoff (the window's last
sample). The floor of the latency is the liftoff confirmation (liftoff_confirm_s, 5 ms) plus
the fit itself; both are printed beside it, per run.

    python bench/latency.py [--runs 3] [--rate-hz 2000]
"""
import argparse
from pathlib import Path
import signal
import sys
import tempfile

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np

from grf_modal.io.csv_reader import read_csv
from grf_modal.io.csv_reader import write_csv
from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import wait_graph
from grf_modal.segment import SegmenterConfig
from grf_modal.synthetic import resample

DATA = Path(__file__).resolve().parents[1] / 'data' / 'dryft_treadmill' / \
    'dryft_treadmill_run_1000Hz.csv'


def one_run(tmp: Path, csv: Path):
    tmp.mkdir(parents=True)
    g = Graph(tmp)
    bag = tmp / 'bag'
    try:
        g.start('recorder', f'output:={bag}', 'topics:=["force_plate/wrench","stance/modes"]')
        g.start('decomposer', 'publish_model:=false')
        g.start('segmenter')
        wait_graph(g.env, {'/force_plate/wrench': 2, '/stance/window': 1, '/stance/modes': 1})
        g.wait_for_log('decomposer', 'fit kernels ready', timeout=60)
        g.start('player', f'file:={csv}', 'wait_for_subscribers:=2')
        assert g.wait('player', timeout=120) == 0, g.log('player')
        g.wait_for_log('decomposer', 'stance 94:', timeout=60)
        g.stop('recorder', sig=signal.SIGTERM)
    finally:
        g.close()
    wrench_stamp, wrench_recv, modes = [], [], []
    for path in sorted(bag.glob('*.mcap')):
        with path.open('rb') as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for _, channel, message, msg in reader.iter_decoded_messages():
                if channel.topic == '/force_plate/wrench':
                    wrench_stamp.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
                    wrench_recv.append(message.log_time)
                else:
                    f = {d.label: msg.data[d.stride] for d in msg.layout.dim}
                    if f.get('revised', 0.0) != 1.0:     # a revision is not a stance's latency
                        modes.append((f['liftoff_s'], f['fit_ms'], message.log_time))
    order = np.argsort(wrench_stamp)
    stamps, recv = np.asarray(wrench_stamp)[order], np.asarray(wrench_recv)[order]
    lat, fit = [], []
    for liftoff_s, fit_ms, recv_modes in modes:
        i = int(np.searchsorted(stamps, round(liftoff_s * 1e9) - 1))   # first at/after liftoff
        lat.append((recv_modes - recv[i]) * 1e-6)
        fit.append(fit_ms)
    return np.array(lat), np.array(fit)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=3)
    ap.add_argument('--rate-hz', type=float, default=2000.0)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix='grf_latency_'))
    rec = read_csv(DATA)
    csv = tmp / f'trial_{args.rate_hz:.0f}Hz.csv'
    write_csv(csv, *resample(rec.t, rec.fz, args.rate_hz))
    confirm_ms = 1e3 * SegmenterConfig().liftoff_confirm_s
    print(f'liftoff sample -> stance/modes at {args.rate_hz:.0f} Hz, real time, 4 processes')
    print(f'{"run":>3} {"stances":>7} {"p50 ms":>7} {"p99 ms":>7} {"max ms":>7} '
          f'{"fit p50":>7} {"fit p99":>7} {"p99 / (confirm + fit p99)":>26}')
    for k in range(args.runs):
        lat, fit = one_run(tmp / f'run{k}', csv)
        p99, fit99 = np.percentile(lat, 99), np.percentile(fit, 99)
        print(f'{k:>3} {lat.size:>7} {np.percentile(lat, 50):>7.1f} {p99:>7.1f} '
              f'{lat.max():>7.1f} {np.percentile(fit, 50):>7.1f} {fit99:>7.1f} '
              f'{p99 / (confirm_ms + fit99):>26.2f}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
