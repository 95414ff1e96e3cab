"""LPM per stance, two ways, on the same real stances in one run: the direct fit of an LPM's
free parameters (`grf-modal lpm-compare`, least squares on the GRF) against identification of
the two-mass LPM from the stance's modes (grf-modal identify). NRMSE of each model's GRF on
the raw samples, and time per stance: identification alone, and with the modal fit it needs.

    python bench/identify.py [--model lpm3_soft] [--stances N]
"""
import argparse
import sys
import time

import numpy as np

from grf_modal.fit.fitting import fit_stance
from grf_modal.model.gravity import GRAVITY
from grf_modal.model.identification import identify
from grf_modal.model.identification import NotIdentifiable
from grf_modal.io.recording import default_recording_path
from grf_modal.io.recording import read_recording
from grf_modal.lpm import fittable
from grf_modal.lpm.fitting import fit_lpm
from grf_modal.lpm.fitting import model_grf
from grf_modal.model.modal_model import nrmse_pct
from grf_modal.segment import segment


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--model', default='lpm3_soft')
    ap.add_argument('--stances', type=int, default=0, help='first N stances (0 = all)')
    args = ap.parse_args()
    rec = read_recording(default_recording_path())
    stances = [s for s in segment(rec.t, rec.fz) if s.complete]
    stances = stances[:args.stances or None]
    span = slice(np.searchsorted(rec.t, stances[0].touchdown_s),
                 np.searchsorted(rec.t, stances[-1].touchdown_s))
    body_mass = float(np.mean(rec.fz[span] - stances[0].offset_N)) / GRAVITY
    build, start = fittable(args.model, body_mass)
    fit_stance(stances[0].t, stances[0].fz)                    # kernels compiled and loaded
    rows, refused = [], 0
    for s in stances:
        t = s.t - s.t[0]
        t0 = time.perf_counter()
        direct = fit_lpm(build, start, t, s.fz)
        t_direct = time.perf_counter() - t0
        direct_nrmse = nrmse_pct(s.fz, model_grf(build, list(direct.params.values()),
                                                 list(direct.params), t))
        t0 = time.perf_counter()
        modal = fit_stance(s.t, s.fz)
        t1 = time.perf_counter()
        try:
            grf = identify(modal.params, modal.modes_used).grf(t)
        except NotIdentifiable:
            refused += 1
            continue
        t2 = time.perf_counter()
        rows.append((t_direct, direct_nrmse, t2 - t1, t2 - t0, nrmse_pct(s.fz, grf)))
    r = np.array(rows)
    med = np.median(r, axis=0)
    print(f'{len(stances)} real stances, body mass {body_mass:.1f} kg; '
          f'{refused} not identifiable (excluded from both columns)')
    print(f'{"method":44} {"median NRMSE %":>14} {"median ms/stance":>16}')
    print(f'{"direct fit of " + args.model:44} {med[1]:>14.2f} {1e3 * med[0]:>16.2f}')
    print(f'{"identification (given the modal fit)":44} {med[4]:>14.2f} {1e3 * med[2]:>16.3f}')
    print(f'{"modal fit + identification":44} {med[4]:>14.2f} {1e3 * med[3]:>16.2f}')
    print(f'speed-up: {med[0] / med[2]:.0f}x (identification alone), {med[0] / med[3]:.1f}x '
          f'(with its modal fit); NRMSE difference {med[4] - med[1]:+.2f} points')
    return 0


if __name__ == '__main__':
    sys.exit(main())
