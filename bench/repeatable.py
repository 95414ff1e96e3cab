"""Free against repeatable modal fits on the bundled trial and its stress cases: per foot, the
robust CV (1.4826 MAD / median) of f_n1 and f_n2, the share of f_n2 within +-30 % of the
foot's median, the median NRMSE, ambiguous stances and the time per stance.

    python bench/repeatable.py [--cases as_recorded,lowpass30_500Hz_drift,...]
"""
import argparse
from pathlib import Path
import sys
import time

import numpy as np

from grf_modal.offline.analysis import analyse
from grf_modal.io.csv_reader import read_csv
from grf_modal.io.recording import Recording
from grf_modal.model.modal_model import damped_mode_properties
from grf_modal.offline.report import robust_cv
from grf_modal.synthetic import stress_cases

DATA = Path(__file__).resolve().parents[1] / 'data' / 'dryft_treadmill' / \
    'dryft_treadmill_run_1000Hz.csv'


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--cases', default='as_recorded,vibration_40N,lowpass30_500Hz_drift,'
                    'resampled_2000Hz_vibration_40N_drift')
    args = ap.parse_args()
    rec = read_csv(DATA)
    cases = stress_cases(rec.t, rec.fz)
    print(f'{"case":38} {"prior":8} {"foot":>4} {"n":>3} {"cv fn1":>6} {"cv fn2":>6} '
          f'{"fn2 in 30%":>10} {"fn1 Hz":>6} {"fn2 Hz":>6} {"NRMSE":>6} {"ambig":>5} '
          f'{"ms/stance":>9}')
    for name in args.cases.split(','):
        t, f, _ = cases[name]
        for prior in ('none', 'trial', 'running'):
            start = time.perf_counter()
            results = [r for r in analyse(Recording(t=t, fz=f), prior=prior) if r.fit]
            ms = 1e3 * (time.perf_counter() - start) / len(results)
            nrmse = np.median([r.fit.nrmse_pct for r in results])
            for foot in (1, 2):
                fits = [r.fit for r in results if r.stance.foot == foot]
                fn1 = np.array([damped_mode_properties(x.params.a1, x.params.w1)[0]
                                for x in fits])
                fn2 = np.array([damped_mode_properties(x.params.a2, x.params.w2)[0]
                                for x in fits])
                within = np.mean(np.abs(fn2 / np.median(fn2) - 1) <= 0.3)
                print(f'{name:38} {prior:8} {foot:>4} {len(fits):>3} {robust_cv(fn1):>6.3f} '
                      f'{robust_cv(fn2):>6.3f} {100 * within:>9.0f}% {np.median(fn1):>6.2f} '
                      f'{np.median(fn2):>6.1f} {nrmse:>6.3f} '
                      f'{sum(x.ambiguous for x in fits):>5} {ms:>9.1f}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
