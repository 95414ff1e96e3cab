"""Offline analysis of a whole recording: segment, then fit every complete stance
(optionally over several processes, with results identical to serial)."""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from grf_modal.fitting import fit_stance
from grf_modal.fitting import FitResult
from grf_modal.io.recording import Recording
from grf_modal.modal_model import features
from grf_modal.modal_model import PARAM_NAMES
from grf_modal.stance import flag_names
from grf_modal.stance import segment
from grf_modal.stance import SegmenterConfig
from grf_modal.stance import Stance

STATUS_PARTIAL = 'partial'


@dataclass(frozen=True)
class StanceFit:
    stance: Stance
    fit: FitResult | None      # None for a partial stance (not fitted as if whole)

    def row(self) -> dict:
        """Flat record: index, touchdown_s, liftoff_s, G1..a3, nrmse_pct, fit_ms, status, ..."""
        s, f = self.stance, self.fit
        row = {'index': s.index, 'foot': s.foot, 'touchdown_s': s.touchdown_s,
               'liftoff_s': s.liftoff_s}
        values = f.params.as_array() if f is not None and f.params else [np.nan] * 12
        row.update(zip(PARAM_NAMES, map(float, values)))
        row['nrmse_pct'] = f.nrmse_pct if f is not None else float('nan')
        row['fit_ms'] = 1e3 * f.wall_time_s if f is not None else 0.0
        row['status'] = f.status if f is not None else STATUS_PARTIAL
        row['flags'] = ','.join(flag_names(s.flags))
        row['offset_N'] = s.offset_N
        row['flight_noise_N'] = s.flight_noise_N
        if f is not None and f.params:
            row.update(features(f.params, s.liftoff_s - s.touchdown_s))
        return row


def _fit(args):
    t, fz, method = args
    return fit_stance(t, fz, method=method)


def analyse(rec: Recording, *, config: SegmenterConfig | None = None, method: str = 'joint',
            workers: int = 1, progress=None) -> list[StanceFit]:
    """Segment rec and fit each complete stance; partial stances are kept unfitted.

    workers > 1 fits in that many processes; progress(n_done, n_total) is called as fits end.
    """
    stances = segment(rec.t, rec.fz, config=config or SegmenterConfig())
    todo = [s for s in stances if s.complete]
    jobs = [(s.t, s.fz, method) for s in todo]
    fits: list[FitResult] = []
    if workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for k, res in enumerate(pool.map(_fit, jobs, chunksize=4), start=1):
                fits.append(res)
                if progress:
                    progress(k, len(jobs))
    else:
        for k, job in enumerate(jobs, start=1):
            fits.append(_fit(job))
            if progress:
                progress(k, len(jobs))
    by_index = {s.index: f for s, f in zip(todo, fits)}
    return [StanceFit(s, by_index.get(s.index)) for s in stances]
