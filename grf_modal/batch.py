"""Offline analysis of a whole recording: segment, then fit every complete stance
(optionally over several processes, with results identical to serial), by default in two
passes: free fits, then every stance again with a prior toward its foot's consensus
(grf_modal.consensus)."""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from grf_modal.consensus import PRIOR_MODES
from grf_modal.consensus import RunningConsensus
from grf_modal.consensus import trial_priors
from grf_modal.fitting import fit_stance
from grf_modal.fitting import Prior
from grf_modal.fitting import FitResult
from grf_modal.io.recording import Recording
from grf_modal.modal_model import features
from grf_modal.modal_model import PARAM_NAMES
from grf_modal.stance import flag_names
from grf_modal.stance import segment
from grf_modal.stance import SegmenterConfig
from grf_modal.stance import Stance
from grf_modal.uncertainty import SE_NAMES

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
        row.update(f.se if f is not None and f.se else dict.fromkeys(SE_NAMES, np.nan))
        row['nrmse_pct'] = f.nrmse_pct if f is not None else float('nan')
        row['ambiguous'] = bool(f is not None and f.ambiguous)
        row['prior'] = bool(f is not None and f.prior)
        row['modes_used'] = f.modes_used if f is not None else 0
        row['bic_margin'] = f.bic_margin if f is not None else float('nan')
        row['fit_ms'] = 1e3 * f.wall_time_s if f is not None else 0.0
        row['status'] = f.status if f is not None else STATUS_PARTIAL
        row['flags'] = ','.join(flag_names(s.flags))
        row['offset_N'] = s.offset_N
        row['flight_noise_N'] = s.flight_noise_N
        if f is not None and f.params:
            row.update(features(f.params, s.liftoff_s - s.touchdown_s))
        return row


def _fit(args):
    t, fz, method, prior, modes = args
    return fit_stance(t, fz, method=method, prior=prior, modes=modes)


def _fit_all(jobs, workers, progress, done=0, total=None):
    total = total or len(jobs)
    fits: list[FitResult] = []
    if workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for k, res in enumerate(pool.map(_fit, jobs, chunksize=4), start=1):
                fits.append(res)
                if progress:
                    progress(done + k, total)
    else:
        for k, job in enumerate(jobs, start=1):
            fits.append(_fit(job))
            if progress:
                progress(done + k, total)
    return fits


def analyse(rec: Recording, *, config: SegmenterConfig | None = None, method: str = 'joint',
            workers: int = 1, progress=None, prior: str = 'trial',
            prior_weight: float = Prior.weight, modes: str = 'auto') -> list[StanceFit]:
    """Segment rec and fit each complete stance; partial stances are kept unfitted.

    prior: 'trial' (default) free fits, then each stance again with a prior toward its foot's
    consensus; 'running' the live decomposer's running consensus (the same fits it gives);
    'none' the free fit. modes: 'auto' (with or without the overdamped mode, by BIC) or '3'.
    workers > 1 fits in that many processes; progress(n_done, n_total)
    is called as fits end.
    """
    if prior not in PRIOR_MODES:
        raise ValueError(f"prior must be one of {', '.join(PRIOR_MODES)}, got {prior!r}")
    stances = segment(rec.t, rec.fz, config=config or SegmenterConfig())
    todo = [s for s in stances if s.complete]
    if prior == 'running':
        consensus, fits = RunningConsensus(weight=prior_weight), []
        for k, s in enumerate(todo, start=1):
            fits.append(consensus.fit(s.t, s.fz, s.foot, method=method, modes=modes))
            if progress:
                progress(k, len(todo))
    else:
        passes = 2 if prior == 'trial' and method == 'joint' else 1
        fits = _fit_all([(s.t, s.fz, method, None, modes) for s in todo], workers, progress,
                        total=passes * len(todo))
        if passes == 2:
            priors = trial_priors([s.foot for s in todo], fits, weight=prior_weight)
            fits = _fit_all([(s.t, s.fz, method, priors.get(s.foot), modes) for s in todo],
                            workers, progress, done=len(todo), total=2 * len(todo))
    by_index = {s.index: f for s, f in zip(todo, fits)}
    return [StanceFit(s, by_index.get(s.index)) for s in stances]
