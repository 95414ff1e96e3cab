"""The study table: a row per recording, plate and foot (`batch`'s summary.parquet and .csv).

Its columns are grf_modal.io.schema.SUMMARY's, then the metadata's. Each summarized stance
field x (schema.SUMMARIZED) gives x_median, x_q25, x_q75 over the fitted stances (status ok,
finite values) and x_ci_lo, x_ci_hi, the 95 % percentile bootstrap interval of the median
(BOOTSTRAP resamples of the stances, seeded by the recording's content key, plate, foot and
field: the same table every run, on any machine or cluster, whatever the file's name).
fn2_hz and zeta2 are summarized over the stances whose mode2_pole is the foot's dominant one
(schema.MODE2_ONLY), never over a mix of components. The runner columns are the plate's
runner model of that foot.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from grf_modal.io.schema import FLIGHT
from grf_modal.io.schema import MODE2_ONLY
from grf_modal.io.schema import parquet_kinds
from grf_modal.io.schema import SUMMARIZED
from grf_modal.io.schema import SUMMARY
from grf_modal.io.schema import SUMMARY_COLUMNS
from grf_modal.model.runner import MAX_ORDER

BOOTSTRAP = 2000
PARTIAL = 'partial'
NEEDED = ('source', 'file_key', 'plate', 'foot', 'index', 'status', 'touchdown_s', 'liftoff_s',
          'mode2_pole', *(x for x in SUMMARIZED if x != FLIGHT.name))


def flight_times(touchdown, liftoff) -> np.ndarray:
    """Give each contact's flight (s): the next touchdown minus its liftoff, in time order.

    NaN for the last contact and where the next one starts before it ends.
    """
    touchdown, liftoff = np.asarray(touchdown, float), np.asarray(liftoff, float)
    order = np.argsort(touchdown, kind='stable')
    out = np.full(touchdown.size, np.nan)
    nxt = touchdown[order][1:] - liftoff[order][:-1]
    out[order[:-1]] = np.where(nxt > 0, nxt, np.nan)
    return out


def stats(values, seed: int) -> dict[str, float]:
    """Give median, q25, q75 and the bootstrap interval of the median (keys of schema.STATS)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if not v.size:
        return dict.fromkeys(('median', 'q25', 'q75', 'ci_lo', 'ci_hi'), float('nan'))
    q25, med, q75 = np.quantile(v, [0.25, 0.5, 0.75])
    idx = np.random.default_rng(seed).integers(0, v.size, (BOOTSTRAP, v.size))
    lo, hi = np.quantile(np.median(v[idx], axis=1), [0.025, 0.975])
    return {'median': float(med), 'q25': float(q25), 'q75': float(q75), 'ci_lo': float(lo),
            'ci_hi': float(hi)}


def _seed(*keys) -> int:
    return int.from_bytes(hashlib.sha256('|'.join(map(str, keys)).encode()).digest()[:8], 'little')


def _runner_columns(model: dict | None, body_mass_kg) -> dict:
    row = {'runner_order': 0, 'trial_body_mass_kg': float(body_mass_kg)}
    poles = (model or {}).get('poles', [])
    row['runner_order'] = len(poles)
    for k in range(1, MAX_ORDER + 1):
        p = poles[k - 1] if k <= len(poles) else {}
        for name, key, empty in (('fn{}_hz', 'fn_hz', np.nan), ('zeta{}', 'zeta', np.nan),
                                 ('se_fn{}_hz', 'se_fn_hz', np.nan),
                                 ('se_zeta{}', 'se_zeta', np.nan), ('varies{}', 'varies', False),
                                 ('source{}', 'source', '')):
            row['runner_' + name.format(k)] = p.get(key, empty)
    return row


def _present(v):
    """Give a metadata value, None for a missing one (pandas' None or NaN)."""
    return None if v is None or (isinstance(v, float) and np.isnan(v)) else v


def summary_rows(stances, files: list[dict], meta_columns=()) -> list[dict]:
    """Give the study table's rows from the stance table (pandas) and the files' summaries."""
    plates = {(f['source'], p['plate']): p for f in files for p in f.get('by_plate', ())}
    out = []
    for source, rec in stances[stances['index'] >= 0].groupby('source', sort=True):
        flight = flight_times(rec['touchdown_s'], rec['liftoff_s'])
        rec = rec.assign(**{FLIGHT.name: flight})
        for (plate, foot), g in rec.groupby(['plate', 'foot'], sort=True):
            if foot not in (1, 2):
                continue
            ok = g[g['status'] == 'ok']
            modes = ok['mode2_pole'][ok['mode2_pole'] > 0]
            dominant = int(modes.mode().min()) if len(modes) else 0
            row = {'source': source, 'plate': plate, 'foot': int(foot), 'n_stances': len(ok),
                   'n_rejected': int(((g['status'] != 'ok') & (g['status'] != PARTIAL)).sum()),
                   'mode2_pole': dominant,
                   'mode2_share': float((ok['mode2_pole'] == dominant).mean())
                   if dominant and len(ok) else float('nan')}
            for x in SUMMARIZED:
                sel = ok[ok['mode2_pole'] == dominant] if x in MODE2_ONLY and dominant else ok
                seed = _seed(rec['file_key'].iloc[0], plate, foot, x)
                row.update((f'{x}_{k}', v) for k, v in stats(sel[x], seed).items())
            p = plates.get((source, plate), {})
            row.update(_runner_columns((p.get('runner') or {}).get(str(foot)),
                                       p.get('body_mass_kg', np.nan)))
            row.update({c: _present(g[c].iloc[0]) for c in meta_columns})
            out.append(row)
    return out


def write_summary(out_dir: Path, files: list[dict], meta_kinds: dict) -> list[dict]:
    """Write out_dir/summary.parquet and summary.csv from its stance table and files."""
    import pandas as pd
    import pyarrow.parquet as pq
    from grf_modal.offline.arrow import table
    out_dir = Path(out_dir)
    columns = [*NEEDED, *meta_kinds]
    parts = sorted((out_dir / 'stances').glob('part-*.parquet'))
    frames = [pq.read_table(p, columns=columns).to_pandas() for p in parts]
    stances = pd.concat(frames, ignore_index=True) if frames else \
        pd.DataFrame({c: [] for c in columns})
    rows = summary_rows(stances, files, tuple(meta_kinds))
    kinds = {**parquet_kinds(SUMMARY), **meta_kinds}
    tab = table(rows, kinds)
    pq.write_table(tab, out_dir / 'summary.parquet')
    tab.to_pandas().to_csv(out_dir / 'summary.csv', index=False,
                           columns=[*SUMMARY_COLUMNS, *meta_kinds])
    return rows
