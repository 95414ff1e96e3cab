"""What the repeatable fit costs each stance, and how repeatable it is, on the bundled trial,
its stress cases and sprint-like trials: per case, the per-stance cost in NRMSE points of the
trial prior against the free fit (median, 95th percentile, worst, stances over 0.5), and per
foot the share of f_n2 within +-30 % of the foot's median and the robust CV of f_n1 and f_n2,
offline (trial prior) and live (running prior, as the decomposer fits).

    python bench/prior_cost.py [--cases as_recorded,sprint_recording,...]
"""
import argparse
from collections import Counter
from pathlib import Path
import sys

import numpy as np

from grf_modal.io.csv_reader import read_csv
from grf_modal.io.recording import Recording
from grf_modal.model.modal_model import damped_mode_properties
from grf_modal.offline.analysis import analyse
from grf_modal.offline.report import robust_cv
from grf_modal.synthetic import sprint_from_lpm
from grf_modal.synthetic import sprint_from_recording
from grf_modal.synthetic import stress_cases

DATA = Path(__file__).resolve().parents[1] / 'data' / 'dryft_treadmill' / \
    'dryft_treadmill_run_1000Hz.csv'
DEFAULT = ('as_recorded,vibration_40N,lowpass30_500Hz_drift,resampled_2000Hz_vibration_40N_drift,'
           'sprint_recording,sprint_recording_60N,sprint_lpm')


def cases():
    """name -> (t s, fz N)."""
    rec = read_csv(DATA)
    out = {name: (t, f) for name, (t, f, _) in stress_cases(rec.t, rec.fz).items()}
    out['sprint_recording'] = sprint_from_recording(rec.t, rec.fz)[:2]
    out['sprint_recording_60N'] = sprint_from_recording(rec.t, rec.fz, vibration_N=60.0,
                                                        peak_bw=(3.0, 4.0), seed=3)[:2]
    out['sprint_lpm'] = sprint_from_lpm()[:2]
    return out


def family(results):
    """foot -> (share of f_n2 within 30 % of the foot's median, cv f_n1, cv f_n2)."""
    out = {}
    for foot in (1, 2):
        fits = [r.fit for r in results if r.fit and r.fit.ok and r.stance.foot == foot]
        fn1 = np.array([damped_mode_properties(x.params.a1, x.params.w1)[0] for x in fits])
        fn2 = np.array([damped_mode_properties(x.params.a2, x.params.w2)[0] for x in fits])
        out[foot] = (np.mean(np.abs(fn2 / np.median(fn2) - 1) <= 0.3), robust_cv(fn1),
                     robust_cv(fn2))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--cases', default=DEFAULT)
    args = ap.parse_args()
    every = cases()
    print(f'{"case":38} {"n":>3} {"cost med":>8} {"p95":>6} {"worst":>6} {">0.5":>4} '
          f'{"other/over":>10} | {"foot":>4} {"free in30":>9} {"trial in30":>10} {"cv1":>5} '
          f'{"cv2":>5} {"live in30":>9} {"cv1":>5} {"cv2":>5}')
    for name in args.cases.split(','):
        t, f = every[name]
        rec = Recording(t=t, fz=f)
        runs = {p: {r.stance.index: r for r in analyse(rec, prior=p) if r.fit and r.fit.ok}
                for p in ('none', 'trial', 'running')}
        keys = sorted(set(runs['none']) & set(runs['trial']))
        cost = np.array([runs['trial'][k].fit.nrmse_pct - runs['none'][k].fit.nrmse_pct
                         for k in keys])
        reasons = Counter(runs['trial'][k].fit.prior_reason for k in keys)
        fallback = f"{reasons['other_family']}/{reasons['over_budget']}"
        free = family(runs['none'].values())
        trial, live = family(runs['trial'].values()), family(runs['running'].values())
        for foot in (1, 2):
            head = (f'{name:38} {len(keys):>3} {np.median(cost):>8.3f} '
                    f'{np.percentile(cost, 95):>6.3f} {cost.max():>6.3f} '
                    f'{int(np.sum(cost > 0.5)):>4} {fallback:>10}') if foot == 1 else ' ' * 80
            print(f'{head} | {foot:>4} {100 * free[foot][0]:>8.0f}% '
                  f'{100 * trial[foot][0]:>9.0f}% {trial[foot][1]:>5.3f} '
                  f'{trial[foot][2]:>5.3f} {100 * live[foot][0]:>8.0f}% {live[foot][1]:>5.3f} '
                  f'{live[foot][2]:>5.3f}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
