"""A study's throughput: ~40 recordings through `grf-modal batch` with the study table, then
`grf-modal study-report`, start-up included, on all cores; and the share the runner model
takes (the same batch with --no-runner, in the same run).

The recordings: tiles of the bundled trial with random gain and noise at mixed rates (1 kHz
raw, 30 Hz low-passed at 500 Hz, resampled to 2 kHz), a quarter of them split into two belts
(one foot each), named s<subject>_v<speed>_r<repeat> and parsed with --meta-from-name. Each
variant runs --runs times; the fastest is kept (the slower ones measure the machine's load).

    python bench/study.py [--files 40] [--seconds 5.5] [--runs 3]
"""
import argparse
import math
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np

from grf_modal.io.csv_reader import read_csv
from grf_modal.io.csv_reader import write_csv
from grf_modal.io.recording import default_recording_path
from grf_modal.synthetic import long_run
from grf_modal.synthetic import lowpass_decimate
from grf_modal.synthetic import resample
from grf_modal.synthetic import split_belt

PATTERN = 's{subject}_v{speed}_r{repeat}'


def write_study(d: Path, files: int, seconds: float) -> None:
    rec = read_csv(default_recording_path())
    for k in range(files):
        t, f = next(long_run(rec.t, rec.fz, seconds, seed=k))
        t, f = (t, f) if k % 3 == 0 else lowpass_decimate(t, f, 30.0, 2) if k % 3 == 1 \
            else resample(t, f, 2000.0)
        name = d / f's{k % 4}_v{3 + k % 3}_r{k // 12 + 1}_{k}.csv'
        if k % 4 == 3:
            _, b1, b2 = split_belt(t, f, seed=k)
            np.savetxt(name, np.column_stack([t, b1, b2]), delimiter=',', fmt='%.6f',
                       header='time_s,fz_belt1_N,fz_belt2_N', comments='')
        else:
            write_csv(name, t, f)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--files', type=int, default=40)
    ap.add_argument('--seconds', type=float, default=5.5, help='length of each recording')
    ap.add_argument('--runs', type=int, default=3, help='runs of each variant, the fastest kept')
    args = ap.parse_args()
    cli = [sys.executable, '-m', 'grf_modal.cli']
    with tempfile.TemporaryDirectory(prefix='grf_bench_study_') as tmp:
        d = Path(tmp) / 'in'
        d.mkdir()
        write_study(d, args.files, args.seconds)
        pattern = PATTERN + '_{k}'
        best, stances = {}, 0
        for variant, extra in (('with the runner', []), ('--no-runner', ['--no-runner'])):
            best[variant] = (math.inf, math.inf)
            for run in range(args.runs):
                out = Path(tmp) / f'out_{len(best)}_{run}'
                start = time.perf_counter()
                done = subprocess.run(cli + ['batch', str(d), '--out', str(out),
                                             '--meta-from-name', pattern, *extra],
                                      check=True, capture_output=True, text=True)
                batch = time.perf_counter() - start
                subprocess.run(cli + ['study-report', str(out), '--x', 'speed', '--by',
                                      'subject'], check=True, capture_output=True)
                total = time.perf_counter() - start
                best[variant] = min(best[variant], (total, batch))
                stances = int(done.stdout.split(' stances,')[0].rsplit(' ', 1)[-1])
    print(f'{args.files} recordings (1, 0.5, 2 kHz; a quarter split-belt), {stances} stances, '
          'start-up included, fastest of', args.runs)
    print(f'{"variant":20} {"batch s":>8} {"+ report s":>10} {"stances/min":>12} '
          f'{"vs no runner":>12}')
    base = best['--no-runner'][0]
    for variant, (total, batch) in best.items():
        print(f'{variant:20} {batch:>8.2f} {total:>10.2f} {60 * stances / total:>12.0f} '
              f'{total / base:>12.2f}')
    share = 1 - best['--no-runner'][1] / best['with the runner'][1]
    print(f"the runner model's share of the batch: {100 * share:.0f} %")
    return 0


if __name__ == '__main__':
    sys.exit(main())
