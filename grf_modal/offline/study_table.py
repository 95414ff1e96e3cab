"""The study table: a row per recording, plate and foot (`batch`'s summary.parquet and .csv).

Its columns are grf_modal.io.schema.SUMMARY's, then the metadata's. Each summarized stance
field x (schema.SUMMARIZED) gives x_median, x_q25, x_q75 over the fitted stances (status ok,
finite values) and x_ci_lo, x_ci_hi, the 95 % percentile bootstrap interval of the median
(BOOTSTRAP resamples of the stances, seeded by the recording's content key, plate and foot:
the same table every run, on any machine or cluster, whatever the file's name).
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
from grf_modal.io.schema import STATS
from grf_modal.io.schema import SUMMARIZED
from grf_modal.io.schema import SUMMARY
from grf_modal.fit.runner import MAX_ORDER

BOOTSTRAP = 2000
COMMON = tuple(x for x in SUMMARIZED if x not in MODE2_ONLY)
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


def stats(matrix, seed: int) -> np.ndarray:
    """Give each column's median, q25, q75 and bootstrap interval of the median: (F, 5).

    matrix: (stances, F), NaN where a stance has no value (left out). The resamples' medians
    come from order statistics: each column sorted once, the resample's indices sorted; the
    columns with the same number of values share a draw (seeded by seed and that number).
    """
    m = np.asarray(matrix, float).reshape(len(matrix), -1)
    out = np.full((m.shape[1], 5), np.nan)
    ordered = np.sort(m, axis=0)                      # NaN last
    counts = np.isfinite(m).sum(axis=0)
    for c in np.unique(counts[counts > 0]):
        cols = counts == c
        v = ordered[:c, cols]
        idx = np.random.default_rng([seed, int(c)]).integers(0, c, (BOOTSTRAP, c))
        idx.sort(axis=1)
        medians = 0.5 * (v[idx[:, (c - 1) // 2]] + v[idx[:, c // 2]])
        out[cols, 0] = np.median(v, axis=0)
        out[cols, 1:3] = np.quantile(v, [0.25, 0.75], axis=0).T
        out[cols, 3:5] = np.quantile(medians, [0.025, 0.975], axis=0).T
    return out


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
    """Give a metadata value, None for a missing one (None or NaN)."""
    return None if v is None or (isinstance(v, float) and np.isnan(v)) else v


def _groups(keys) -> dict:
    """Give key -> the indices of the rows with that key, keys in sorted order."""
    out: dict = {}
    for i, k in enumerate(keys):
        out.setdefault(k, []).append(i)
    return {k: np.array(out[k]) for k in sorted(out)}


def summary_rows(stances: dict, files: list[dict], meta_columns=()) -> list[dict]:
    """Give the study table's rows from the stance table's columns and the files' summaries.

    stances: column name -> numpy array (NEEDED and the metadata's columns).
    """
    plates = {(f['source'], p['plate']): p for f in files for p in f.get('by_plate', ())}
    keep = np.flatnonzero(np.asarray(stances['index']) >= 0)
    col = {k: np.asarray(v)[keep] for k, v in stances.items()}
    col['mode2_pole'] = np.nan_to_num(col['mode2_pole'].astype(float)).astype(np.int64)
    out = []
    for source, rows in _groups(col['source'].tolist()).items():
        flight = flight_times(col['touchdown_s'][rows], col['liftoff_s'][rows])
        flights = dict(zip(rows.tolist(), flight))
        plate_foot = list(zip(col['plate'][rows].tolist(), col['foot'][rows].tolist()))
        for (plate, foot), sub in _groups(plate_foot).items():
            if foot not in (1, 2):
                continue
            g = rows[sub]
            status = col['status'][g]
            ok = g[status == 'ok']
            poles = col['mode2_pole'][ok]
            found = np.bincount(poles[poles > 0]) if (poles > 0).any() else np.zeros(1)
            dominant = int(np.argmax(found)) if found.any() else 0
            row = {'source': source, 'plate': plate, 'foot': int(foot), 'n_stances': ok.size,
                   'n_rejected': int(np.sum((status != 'ok') & (status != PARTIAL))),
                   'mode2_pole': dominant,
                   'mode2_share': float(np.mean(poles == dominant))
                   if dominant and ok.size else float('nan')}
            seed = _seed(col['file_key'][g[0]], plate, foot)
            mode2 = ok[poles == dominant] if dominant else ok
            for fields, sel, salt in ((COMMON, ok, 0), (MODE2_ONLY, mode2, 1)):
                matrix = np.column_stack([np.array([flights[i] for i in sel.tolist()])
                                          if x == FLIGHT.name else col[x][sel].astype(float)
                                          for x in fields]) if sel.size else \
                    np.empty((0, len(fields)))
                values = stats(matrix, seed + salt)
                row.update((f'{x}_{k}', float(v)) for x, vs in zip(fields, values)
                           for k, v in zip(STATS, vs))
            p = plates.get((source, plate), {})
            row.update(_runner_columns((p.get('runner') or {}).get(str(foot)),
                                       p.get('body_mass_kg', np.nan)))
            row.update({c: _present(col[c][g[0]]) for c in meta_columns})
            out.append(row)
    return out


def write_summary(out_dir: Path, files: list[dict], meta_kinds: dict) -> list[dict]:
    """Write out_dir/summary.parquet and summary.csv from its stance table and files."""
    import csv
    import pyarrow as pa
    import pyarrow.parquet as pq
    from grf_modal.offline.arrow import table
    out_dir = Path(out_dir)
    columns = [*NEEDED, *meta_kinds]
    parts = sorted((out_dir / 'stances').glob('part-*.parquet'))
    joined = pa.concat_tables([pq.read_table(p, columns=columns) for p in parts]) \
        if parts else None
    stances = {c: (joined.column(c).to_numpy(zero_copy_only=False) if joined is not None
                   else np.array([])) for c in columns}
    rows = summary_rows(stances, files, tuple(meta_kinds))
    kinds = {**parquet_kinds(SUMMARY), **meta_kinds}
    pq.write_table(table(rows, kinds), out_dir / 'summary.parquet')
    with (out_dir / 'summary.csv').open('w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=list(kinds), extrasaction='ignore')
        w.writeheader()
        w.writerows({k: ('' if v is None else v) for k, v in r.items()} for r in rows)
    return rows
