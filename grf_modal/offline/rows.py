"""One stance and its fit as named values: the rows, the tables and the message.

The fields of grf_modal.io.schema.STANCE: the row of `grf-modal fit --json`, the CSV/Parquet
tables, and (grf_modal.io.codec) the stance/modes message, all from one function.
"""
from __future__ import annotations

import numpy as np

from grf_modal.fit.fitting import FitResult
from grf_modal.model.identification import identified_row
from grf_modal.model.modal_model import features
from grf_modal.model.modal_model import PARAM_NAMES
from grf_modal.segment import flag_names
from grf_modal.segment import Stance
from grf_modal.fit.uncertainty import identifiable
from grf_modal.fit.uncertainty import SE_NAMES
from grf_modal.io.schema import STANCE
from grf_modal.fit import runner as runner_model

RUNNER_NAMES = tuple(f.name for f in STANCE if f.name.startswith('runner_'))

STATUS_PARTIAL = 'partial'      # a stance cut by the recording's start or end: not fitted


def fit_row(s: Stance, f: FitResult | None, *, identify: bool = True) -> dict:
    """Return the stance's row: every grf_modal.io.schema.STANCE field, in order.

    The stance's row: every grf_modal.io.schema.STANCE field, in order (the features NaN for a
    fit without parameters, the identified LPM only with identify).

    The fitted force at a stamp t (s) is Eq. (126) at t - t0_s plus offset_N: t0_s is the
    window's first sample (the last one at or before touchdown), offset_N the flight baseline
    the segmenter removed; nrmse_pct is over the samples from t0_s to t1_s.
    """
    row = {'index': s.index, 'foot': s.foot, 'touchdown_s': s.touchdown_s,
           'liftoff_s': s.liftoff_s, 't0_s': float(s.t[0]) if s.t.size else float('nan'),
           't1_s': float(s.t[-1]) if s.t.size else float('nan')}
    values = f.params.as_array() if f is not None and f.params else [np.nan] * 12
    row.update(zip(PARAM_NAMES, map(float, values)))
    row.update(f.se if f is not None and f.se else dict.fromkeys(SE_NAMES, np.nan))
    row['nrmse_pct'] = f.nrmse_pct if f is not None else float('nan')
    row['rmse_N'] = f.rmse_N if f is not None else float('nan')
    row['iterations'] = f.iterations if f is not None else 0
    row['ambiguous'] = bool(f is not None and f.ambiguous)
    row['prior'] = bool(f is not None and f.prior)
    row['prior_reason'] = f.prior_reason if f is not None else 'none'
    row['revised'] = bool(f is not None and f.revised)
    row['modes_used'] = f.modes_used if f is not None else 0
    row['bic_margin'] = f.bic_margin if f is not None else float('nan')
    row['fit_ms'] = 1e3 * f.wall_time_s if f is not None else 0.0
    row['status'] = f.status if f is not None else STATUS_PARTIAL
    row['flags'] = ','.join(flag_names(s.flags))
    row['offset_N'] = s.offset_N
    row['flight_noise_N'] = s.flight_noise_N
    if f is not None and f.params:
        row.update(features(f.params, s.liftoff_s - s.touchdown_s))
    if f is not None and identify:
        row.update(identified_row(f.params, f.modes_used, f.cov, identifiable(f.modes_used)))
    row.update(runner_row(None, None, s, f))
    return row


def runner_row(model, values, s: Stance, f: FitResult | None) -> dict:
    """Return the stance's runner fields (grf_modal.io.schema: runner_*, mode2_pole).

    model: its foot's runner model (None: NaN and mode2_pole 0); values: the stance's own
    (poles [(a, w)], a_od, NRMSE %) under it (grf_modal.fit.runner.stance_values).
    """
    row = {**dict.fromkeys(RUNNER_NAMES, float('nan')), 'mode2_pole': 0}
    if model is None or values is None:
        return row
    poles, a_od, nrmse = values
    for i, (a, w) in enumerate(poles, start=1):
        fn, z = runner_model.natural(a, w)
        row[f'runner_fn{i}_hz'], row[f'runner_zeta{i}'] = float(fn), float(z)
    row['runner_a_od'] = float(a_od)
    row['runner_nrmse_pct'] = float(nrmse)
    if f is not None and f.params is not None:
        row['mode2_pole'] = runner_model.nearest_pole(model, f.params.a2, f.params.w2)
    return row
