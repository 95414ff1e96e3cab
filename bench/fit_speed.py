"""Per-stance fit time and NRMSE: joint and stagewise against a stagewise
scipy.optimize.differential_evolution baseline (the thesis used a derivative-free pattern
search), on the same real stances, in one run, on one core. Each stance is timed --repeats
times per method and its fastest run kept (as timeit does: the other runs measure the machine's
load, not the method).

The CLI rows are the per-stance cost of `grf-modal fit --json` through the command line
(reading, segmenting, fitting, writing; start-up cancelled by the slope between a 5-minute
recording -- the bundled trial's running part tiled, samples unaltered -- and a 3 s one): on
one core like every other row, and with the default --workers 0 on all the machine's cores
(wall time; its ratio is against the one-core baseline, so it is not like for like). Their
NRMSE is the median over all the long recording's fits, not over the --stances of the others.

    python bench/fit_speed.py [--stances N] [--repeats K]
"""
import argparse
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.optimize import differential_evolution

from grf_modal.fit.fitting import active_region_start
from grf_modal.io.csv_reader import write_csv
from grf_modal.fit.fitting import fit_stance
from grf_modal.io.recording import default_recording_path
from grf_modal.io.recording import read_recording
from grf_modal.model.modal_model import evaluate
from grf_modal.model.modal_model import ModalParams
from grf_modal.model.modal_model import nrmse_pct
from grf_modal.segment import segment
from grf_modal.synthetic import long_run

TWO_PI = 2 * np.pi
ALL_CORES = os.sched_getaffinity(0)


def de_stagewise(t, f, seed=0, vectorized=True):
    """Thesis stagewise method with a global derivative-free optimiser on all 12 parameters:
    differential_evolution (popsize 15, maxiter 300, tol 1e-8, polish), in its fastest form
    by default: the whole population evaluated at once (vectorized, updating='deferred')."""
    t = t - t[0]
    i0 = active_region_start(t, f)
    ta, fa = t[i0:], f[i0:]
    peak = float(f.max())
    fast = {'vectorized': True, 'updating': 'deferred'} if vectorized else {}

    def m1(p, tt):
        p = p.reshape(5, -1)[..., None]
        return p[0] * np.exp(p[1] * tt) * np.sin(p[2] * tt + p[3]) + p[4]

    def cost(model, tt, ff):
        def fn(p):
            sq = np.sum((model(p, tt) - ff) ** 2, axis=-1)
            return sq if np.ndim(p) > 1 else float(sq[0])
        return fn
    b1 = [(0, 3 * peak), (-50, 0), (TWO_PI * 0.3, TWO_PI * 12), (-np.pi, np.pi), (-2 * peak, peak)]
    r1 = differential_evolution(cost(m1, ta, fa), b1, seed=seed, tol=1e-8, maxiter=300,
                                polish=True, **fast)
    resid = f - m1(r1.x, t)[0]

    def m23(p, tt):
        p = p.reshape(7, -1)[..., None]
        return (p[0] * np.exp(p[1] * tt) * np.sin(p[2] * tt + p[3]) + p[4]
                + p[5] * np.exp(p[6] * tt))
    b2 = [(0, peak), (-400, 0), (TWO_PI * 3, TWO_PI * 120), (-np.pi, np.pi), (-peak, peak),
          (-peak, peak), (-2000, -1)]
    r2 = differential_evolution(cost(m23, t, resid), b2, seed=seed, tol=1e-8, maxiter=300,
                                polish=True, **fast)
    params = ModalParams(*r1.x, *r2.x)
    return nrmse_pct(f, evaluate(params, t))


def cli_ms_per_stance(prior: str, long: Path, runs: int = 5, workers: int = 1
                      ) -> tuple[float, float]:
    """Per-stance cost of `grf-modal fit --json --workers N` (reading, segmenting, fitting,
    writing), its start-up cancelled, and the median NRMSE of the long recording's fits: the
    cost is the slope between a long recording and the 3 s one, each
    run `runs` times and its fastest kept (on this shared machine a process's start-up alone
    varies by +-0.3 s: over ~1000 stances that is +-0.3 ms a stance, over the bundled 86 it was
    3 ms). workers 0 (all cores) runs on every core, not on the bench's one."""
    short = Path(__file__).resolve().parents[1] / 'test' / 'data' / 'treadmill_3s.csv'
    cores = ALL_CORES if workers == 0 else None
    out = {}
    for path in (long, short):
        best = math.inf
        for _ in range(runs):
            start = time.perf_counter()
            doc = subprocess.run([sys.executable, '-m', 'grf_modal.cli', 'fit', '--json',
                                  '--prior', prior, '--workers', str(workers), str(path)],
                                 check=True, capture_output=True, text=True,
                                 preexec_fn=cores and (lambda: os.sched_setaffinity(0, cores))
                                 ).stdout
            best = min(best, time.perf_counter() - start)
        fits = [r for r in json.loads(doc)['stances'] if r['status'] != 'partial']
        out[path] = (best, len(fits), np.median([r['nrmse_pct'] for r in fits]))
    (t1, n1, nrmse), (t0, n0, _) = out[long], out[short]
    return 1e3 * (t1 - t0) / (n1 - n0), float(nrmse)


def long_recording(rec, path: Path, seconds: float) -> Path:
    """The bundled trial's running part tiled to `seconds`, its samples unaltered."""
    blocks = list(long_run(rec.t, rec.fz, seconds, gain_sd=0.0, noise_N=0.0))
    write_csv(path, np.concatenate([b[0] for b in blocks]),
              np.concatenate([b[1] for b in blocks]))
    return path


def timed(fn, repeats):
    """(fastest of repeats runs of fn in s, fn's value)."""
    best, value = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - t0)
    return best, value


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--stances', type=int, default=20, help='real stances to use')
    ap.add_argument('--repeats', type=int, default=3, help='timed runs per stance and method')
    ap.add_argument('--cli-seconds', type=float, default=300.0,
                    help='length of the long recording of the CLI rows')
    args = ap.parse_args()
    os.sched_setaffinity(0, {min(ALL_CORES)})          # one core
    rec = read_recording(default_recording_path())
    stances = [s for s in segment(rec.t, rec.fz) if s.complete][: args.stances]
    variants = {'joint, modes auto (default)': {},
                'joint, 3 modes': {'modes': '3'},
                'stagewise': {'method': 'stagewise', 'modes': '3'}}
    rows = {name: [] for name in variants}
    rows['DE stagewise, vectorized (baseline)'] = []
    rows['DE stagewise, one by one'] = []
    for s in stances:
        for name, kw in variants.items():
            dt, res = timed(lambda: fit_stance(s.t, s.fz, **kw), args.repeats)
            rows[name].append((dt, res.nrmse_pct))
        rows['DE stagewise, vectorized (baseline)'].append(
            timed(lambda: de_stagewise(s.t, s.fz), args.repeats))
        rows['DE stagewise, one by one'].append(
            timed(lambda: de_stagewise(s.t, s.fz, vectorized=False), 1))
    base = np.median([r[0] for r in rows['DE stagewise, vectorized (baseline)']])
    print(f'{len(stances)} real stances of {rec.source} (1 core, fastest of {args.repeats} '
          'runs per stance)')
    print(f'{"method":36} {"median ms":>10} {"p90 ms":>8} {"median NRMSE %":>15} '
          f'{"speed-up vs baseline":>21}')
    for name, r in rows.items():
        t = np.array([x[0] for x in r]) * 1e3
        e = np.array([x[1] for x in r])
        print(f'{name:36} {np.median(t):>10.1f} {np.percentile(t, 90):>8.1f} '
              f'{np.median(e):>15.3f} {base * 1e3 / np.median(t):>20.1f}x', flush=True)
    with tempfile.TemporaryDirectory(prefix='grf_bench_fit_') as tmp:
        long = long_recording(rec, Path(tmp) / 'long.csv', args.cli_seconds)
        for prior, workers, name in (('trial', 1, 'CLI, --prior trial, 1 core'),
                                     ('none', 1, 'CLI, --prior none, 1 core'),
                                     ('trial', 0, f'CLI, default, {len(ALL_CORES)} cores: wall')):
            ms, nrmse = cli_ms_per_stance(prior, long, workers=workers)
            print(f'{name:36} {ms:>10.1f} {"":>8} {nrmse:>15.3f} {base * 1e3 / ms:>20.1f}x',
                  flush=True)


if __name__ == '__main__':
    main()
