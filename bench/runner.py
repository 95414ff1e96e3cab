"""The runner model on simulated trials of known poles, and what it costs.

Each case is a trial of grf_modal.synthetic.runner_trial (jog-like or sprint-like stances, one or
two shared poles, one dominant per foot, 1 and 2 kHz, 0.25-2 % noise) through the whole
offline analysis (segmenter, thesis fits with the trial prior, runner model). Printed: how often
the order is right, how often each true pole's f_n and zeta lie within 2 standard errors, the
largest f_n error, both models' median NRMSE, and the runner's share of the analysis time.

    python bench/runner.py [--seeds K]
"""
import argparse
import itertools
import time

import numpy as np

from grf_modal.io.recording import Block
from grf_modal.offline.analysis import analyse_stream
from grf_modal.offline.runners import TrialRunner
from grf_modal.synthetic import runner_trial


def case(kind, rate, n_shared, noise, seed):
    """One trial: per foot, (order right, [(fn within 2 se, zeta within 2 se, rel fn error)],
    runner NRMSE, thesis NRMSE), and (runner s, analysis s)."""
    t, f, truth = runner_trial(kind, rate_hz=rate, n_shared=n_shared, noise_pct=noise,
                               seed=seed)
    runner = TrialRunner()
    start = time.process_time()
    results = list(analyse_stream([Block(t, f)], runner=runner))
    total = time.process_time() - start
    start = time.process_time()
    runner.estimate()                                     # again, timed alone
    cost = time.process_time() - start
    out = []
    for foot, m in runner.models.items():
        thesis = np.median([r.fit.nrmse_pct for r in results
                            if r.fit is not None and r.stance.foot == foot])
        if m is None:
            out.append((False, [], np.nan, thesis))
            continue
        shared = [p for p in m.poles if not p.varies]
        hits = []
        for fn, z in truth:
            p = min(shared, key=lambda q: abs(q.fn_hz - fn)) if shared else None
            if p is None:
                hits.append((False, False, np.inf))
                continue
            hits.append((abs(p.fn_hz - fn) <= 2 * p.se_fn_hz, abs(p.zeta - z) <= 2 * p.se_zeta,
                         abs(p.fn_hz / fn - 1)))
        out.append((m.order == 1 + len(truth), hits, m.nrmse_pct_median, thesis))
    return out, (cost, total)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seeds', type=int, default=3, help='trials per case')
    args = ap.parse_args()
    print(f'{"kind":7} {"rate":>5} {"poles":>5} {"noise%":>6} {"order ok":>8} {"fn in 2se":>9} '
          f'{"zeta in 2se":>11} {"max fn err%":>11} {"runner %":>8} {"thesis %":>8} '
          f'{"cost":>6}')
    totals = {'order': [], 'fn': [], 'zeta': [], 'err': [], 'cost': [], 'nest': []}
    cases = itertools.product(('jog', 'sprint'), (1000.0, 2000.0), (1, 2), (0.25, 1.0, 2.0))
    for kind, rate, n_shared, noise in cases:
        rows, costs = [], []
        for seed in range(args.seeds):
            r, c = case(kind, rate, n_shared, noise, seed)
            rows += r
            costs.append(c)
        hits = [h for r in rows for h in r[1]]
        order = np.mean([r[0] for r in rows])
        fn_ok = np.mean([h[0] for h in hits]) if hits else np.nan
        z_ok = np.mean([h[1] for h in hits]) if hits else np.nan
        err = 100 * max((h[2] for h in hits), default=np.nan)
        cost = sum(c[0] for c in costs) / sum(c[1] for c in costs)
        nest = [r[2] - r[3] for r in rows]
        print(f'{kind:7} {rate:>5.0f} {n_shared:>5} {noise:>6.2f} {100 * order:>7.0f}% '
              f'{100 * fn_ok:>8.0f}% {100 * z_ok:>10.0f}% {err:>11.2f} '
              f'{np.median([r[2] for r in rows]):>8.2f} {np.median([r[3] for r in rows]):>8.2f} '
              f'{100 * cost:>5.0f}%', flush=True)
        totals['order'] += [r[0] for r in rows]
        totals['fn'] += [h[0] for h in hits]
        totals['zeta'] += [h[1] for h in hits]
        totals['err'] += [h[2] for h in hits]
        totals['cost'].append(cost)
        totals['nest'] += nest
    print(f'all: order right {100 * np.mean(totals["order"]):.1f} % of {len(totals["order"])} '
          f'feet; f_n within 2 se {100 * np.mean(totals["fn"]):.1f} %, zeta within 2 se '
          f'{100 * np.mean(totals["zeta"]):.1f} % of {len(totals["fn"])} poles; f_n error '
          f'max {100 * max(totals["err"]):.2f} %; runner NRMSE - thesis NRMSE max '
          f'{max(totals["nest"]):+.2f} points; runner cost {100 * np.median(totals["cost"]):.0f}'
          ' % of the analysis (median)')


if __name__ == '__main__':
    main()
