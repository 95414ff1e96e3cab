"""Throughput of a study: ~40 recordings (~700 stances; tiles of the bundled trial with random
gain and noise), start-up included, `grf-modal batch` on all cores against `grf-modal fit`
run once per recording (as a shell loop would), in the same run. The batch runs --runs times
(each into a new directory) and its fastest run is kept: on a shared machine the slower runs
measure the machine's load (the loop, ~40 processes long, is run once).

    python bench/batch.py [--files 40] [--seconds 5.5] [--prior trial] [--runs 3]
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--files', type=int, default=40)
    ap.add_argument('--seconds', type=float, default=5.5, help='length of each recording')
    ap.add_argument('--prior', default='trial', choices=('trial', 'running', 'none'))
    ap.add_argument('--runs', type=int, default=3, help='batch runs, the fastest kept')
    args = ap.parse_args()
    cli = [sys.executable, '-m', 'grf_modal.cli']
    rec = read_csv(default_recording_path())
    with tempfile.TemporaryDirectory(prefix='grf_bench_batch_') as tmp:
        d = Path(tmp) / 'study'
        d.mkdir()
        for k in range(args.files):
            t, f = next(long_run(rec.t, rec.fz, args.seconds, seed=k))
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
        batch = math.inf
        for k in range(args.runs):
            start = time.perf_counter()
            subprocess.run(cli + ['batch', str(d), '--out', str(Path(tmp) / f'out{k}'),
                                  '--prior', args.prior], check=True, capture_output=True)
            batch = min(batch, time.perf_counter() - start)
    print(f'{len(files)} recordings, {stances} stances, prior {args.prior}, start-up included')
    print(f'{"method":40} {"wall s":>7} {"stances/min":>12}')
    print(f'{"grf-modal fit, once per recording":40} {loop:>7.2f} {60 * stances / loop:>12.0f}')
    print(f'{f"grf-modal batch (all cores, fastest of {args.runs})":40} {batch:>7.2f} '
          f'{60 * stances / batch:>12.0f}')
    print(f'batch / per-recording fit: {loop / batch:.1f}x')
    return 0


if __name__ == '__main__':
    sys.exit(main())
