"""Latency from a stance's liftoff sample to its stance/modes message, by the recorder's receive
times, with player, segmenter, decomposer and recorder as separate processes (real DDS), in
real time, on two 2 kHz trials: the bundled real trial resampled, and a sprint-like stress
case (its stances time-scaled to 150 -> 110 ms contacts and 2.5 -> 4 body weights, 50 N of belt
vibration: grf_modal.synthetic.sprint_from_recording).

The liftoff sample is the first sample at or after the interpolated liftoff (the window's last
sample). Per run: the latency's p50, p99 and worst (the first stances included), the fit's
wall time, the share of stances the decomposer fitted from stance/tentative (during the
liftoff confirmation), and what is left for transport and queues: latency minus the
confirmation, p50. --no-tentative runs the segmenter with publish_tentative:=false (the fit
after the confirmation, as before), in the same invocation, for the ratio. Run it with another
install's interpreter (a plain pip install: numba's JIT) to time that install.

    python bench/latency.py [--runs 3] [--cases trial,sprint] [--no-tentative]
"""
import argparse
from pathlib import Path
import re
import signal
import sys
import tempfile

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np

from grf_modal.fit import search
from grf_modal.io.csv_reader import read_csv
from grf_modal.io.csv_reader import write_csv
from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import wait_graph
from grf_modal.segment import segment
from grf_modal.segment import SegmenterConfig
from grf_modal.synthetic import resample
from grf_modal.synthetic import sprint_from_recording

DATA = Path(__file__).resolve().parents[1] / 'data' / 'dryft_treadmill' / \
    'dryft_treadmill_run_1000Hz.csv'


def one_run(tmp: Path, csv: Path, last: int, tentative: bool):
    tmp.mkdir(parents=True)
    g = Graph(tmp)
    bag = tmp / 'bag'
    try:
        g.start('recorder', f'output:={bag}', 'topics:=["force_plate/wrench","stance/modes"]')
        g.start('decomposer', 'publish_model:=false')
        g.start('segmenter', f'publish_tentative:={str(tentative).lower()}')
        wait_graph(g.env, {'/force_plate/wrench': 2, '/stance/window': 1, '/stance/modes': 1,
                           '/stance/tentative': 1})
        g.wait_for_log('decomposer', 'fit kernels ready', timeout=120)
        g.start('player', f'file:={csv}', 'wait_for_subscribers:=2')
        assert g.wait('player', timeout=180) == 0, g.log('player')
        g.wait_for_log('decomposer', f'stance {last}:', timeout=60)
        g.stop('decomposer')
        g.stop('recorder', sig=signal.SIGTERM)
    finally:
        g.close()
    counters = re.findall(r'counters: (.*)', g.log('decomposer'))[-1]
    count = {k: float(v) for k, v in (x.split('=') for x in counters.split(', '))}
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
    early = count.get('fitted_before_confirmed', 0.0) / max(1.0, len(modes))
    return np.array(lat), np.array(fit), early


def trials(tmp: Path, names) -> dict:
    """name -> (2 kHz CSV, index of its last whole stance)."""
    rec = read_csv(DATA)
    made = {'trial': resample(rec.t, rec.fz, 2000.0),
            'sprint': sprint_from_recording(rec.t, rec.fz)[:2]}
    out = {}
    for name in names:
        t, f = made[name]
        csv = tmp / f'{name}_2000Hz.csv'
        write_csv(csv, t, f)
        out[name] = (csv, max(s.index for s in segment(t, f) if s.complete))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=3)
    ap.add_argument('--cases', default='trial,sprint')
    ap.add_argument('--no-tentative', action='store_true',
                    help='also run without stance/tentative (the fit after confirmation)')
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix='grf_latency_'))
    confirm_ms = 1e3 * SegmenterConfig().liftoff_confirm_s
    print(f'liftoff sample -> stance/modes, 2 kHz, real time, 4 processes, kernels: '
          f'{search.SOURCE}; confirmation {confirm_ms:.0f} ms')
    print(f'{"case":7} {"tentative":>9} {"run":>3} {"stances":>7} {"p50 ms":>7} {"p99 ms":>7} '
          f'{"max ms":>7} {"fit p50":>7} {"fit p99":>7} {"early":>6} {"transport p50":>13}')
    for name, (csv, last) in trials(tmp, args.cases.split(',')).items():
        for tentative in (True, False) if args.no_tentative else (True,):
            for k in range(args.runs):
                lat, fit, early = one_run(tmp / f'{name}_{tentative}_{k}', csv, last, tentative)
                print(f'{name:7} {str(tentative):>9} {k:>3} {lat.size:>7} '
                      f'{np.percentile(lat, 50):>7.1f} {np.percentile(lat, 99):>7.1f} '
                      f'{lat.max():>7.1f} {np.percentile(fit, 50):>7.1f} '
                      f'{np.percentile(fit, 99):>7.1f} {100 * early:>5.0f}% '
                      f'{np.percentile(lat - confirm_ms, 50):>13.1f}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
