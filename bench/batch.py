"""Throughput of a study: ~40 recordings (~700 stances; tiles of the bundled trial with random
gain and noise, at mixed rates: 1 kHz raw, 30 Hz low-passed at 500 Hz, resampled to 2 kHz),
start-up included, `grf-modal batch` on all cores against `grf-modal fit` run once per
recording (as a shell loop would), in the same run. The batch runs --runs times (each into a
new directory) and its fastest run is kept: on a shared machine the slower runs measure the
machine's load (the loop, ~40 processes long, is run once). --python adds the batch of
another install (e.g. a plain `pip install` without the ahead-of-time kernels: numba's JIT),
printed as a ratio against this one's.

    python bench/batch.py [--files 40] [--seconds 5.5] [--prior trial] [--runs 3]
                          [--python /path/to/other/venv/bin/python]
"""
import argparse
import json
import math
from pathlib import Path
import subprocess
import sys
import tempfile
import time

from grf_modal.io.csv_reader import read_csv
from grf_modal.io.csv_reader import write_csv
from grf_modal.io.recording import default_recording_path
from grf_modal.synthetic import long_run
from grf_modal.synthetic import lowpass_decimate
from grf_modal.synthetic import resample


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--files', type=int, default=40)
    ap.add_argument('--seconds', type=float, default=5.5, help='length of each recording')
    ap.add_argument('--prior', default='trial', choices=('trial', 'running', 'none'))
    ap.add_argument('--runs', type=int, default=3, help='batch runs, the fastest kept')
    ap.add_argument('--python', action='append', default=[],
                    help="another install's interpreter whose batch is timed too")
    args = ap.parse_args()
    cli = [sys.executable, '-m', 'grf_modal.cli']
    rec = read_csv(default_recording_path())
    with tempfile.TemporaryDirectory(prefix='grf_bench_batch_') as tmp:
        d = Path(tmp) / 'study'
        d.mkdir()
        for k in range(args.files):
            t, f = next(long_run(rec.t, rec.fz, args.seconds, seed=k))
            t, f = (t, f) if k % 3 == 0 else lowpass_decimate(t, f, 30.0, 2) if k % 3 == 1 \
                else resample(t, f, 2000.0)
            write_csv(d / f'run{k:03d}.csv', t, f)
        files = sorted(d.glob('*.csv'))
        subprocess.run(cli + ['fit', '--prior', 'none', str(files[0])], check=True,
                       capture_output=True)                     # kernels compiled
        start = time.perf_counter()
        stances = 0
        for f in files:
            out = subprocess.run(cli + ['fit', '--json', '--prior', args.prior, str(f)],
                                 check=True, capture_output=True, text=True).stdout
            stances += sum(r['status'] != 'partial' for r in json.loads(out)['stances'])
        loop = time.perf_counter() - start
        times = {}
        for py in [sys.executable, *args.python]:
            times[py] = math.inf
            for k in range(args.runs):
                out = Path(tmp) / f'out{len(times)}_{k}'
                start = time.perf_counter()
                subprocess.run([py, '-m', 'grf_modal.cli', 'batch', str(d), '--out', str(out),
                                '--prior', args.prior], check=True, capture_output=True,
                               cwd=tmp)      # not the source tree: each install its own code
                times[py] = min(times[py], time.perf_counter() - start)
    print(f'{len(files)} recordings (1, 0.5, 2 kHz), {stances} stances, prior {args.prior}, '
          'start-up included')
    print(f'{"method":52} {"wall s":>7} {"stances/min":>12} {"vs this batch":>13}')
    print(f'{"grf-modal fit, once per recording":52} {loop:>7.2f} {60 * stances / loop:>12.0f} '
          f'{times[sys.executable] / loop:>13.2f}')
    for py, batch in times.items():
        name = f'batch, fastest of {args.runs}' + ('' if py == sys.executable else f', {py}')
        print(f'{name[:52]:52} {batch:>7.2f} {60 * stances / batch:>12.0f} '
              f'{times[sys.executable] / batch:>13.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
