"""Offline report of a recording: per-stance CSV/JSON, a Table-6-like summary, the thesis'
Fig. 27 panels for one stance, an overlay of all stances, parameters over stance index; and the
LPM comparison of the thesis' Appendix A on any data."""
from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
import sys

import numpy as np

from grf_modal.batch import analyse
from grf_modal.fitting import fit_stance
from grf_modal.io.recording import read_recording
from grf_modal.lpm import fittable
from grf_modal.lpm.fitting import fit_lpm
from grf_modal.modal_model import evaluate
from grf_modal.modal_model import FEATURE_NAMES
from grf_modal.modal_model import modes
from grf_modal.modal_model import PARAM_NAMES
from grf_modal.stance import MAD_TO_SD
from grf_modal.stance import segment
from grf_modal.stance import SegmenterConfig
from grf_modal.uncertainty import SE_NAMES

G = 9.81


def _progress(total: int):
    """A tqdm bar on a terminal, nothing otherwise."""
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm
    bar = tqdm(total=total, unit='stance', file=sys.stderr)
    return lambda done, _total: bar.update(done - bar.n)


def robust_cv(values) -> float | None:
    """1.4826 MAD / |median| (a robust coefficient of variation); None when the median is 0."""
    v = np.asarray(values, dtype=float)
    med = float(np.median(v)) if v.size else 0.0
    return MAD_TO_SD * float(np.median(np.abs(v - med))) / abs(med) if med else None


def summary(rows: list[dict]) -> dict:
    """mean, sd and robust CV (1.4826 MAD / |median|) over fitted stances of every parameter,
    feature and the NRMSE."""
    keys = [*PARAM_NAMES, 'nrmse_pct', *FEATURE_NAMES]
    fitted = [r for r in rows if r['status'] == 'ok']
    out = {}
    for k in keys:
        v = np.array([r[k] for r in fitted if k in r and math.isfinite(r[k])])
        out[k] = {'mean': float(v.mean()) if v.size else None,
                  'sd': float(v.std(ddof=1)) if v.size > 1 else None, 'robust_cv': robust_cv(v),
                  'n': int(v.size)}
    return out


def by_foot(rows: list[dict]) -> dict:
    """Per-foot summaries (feet 1 and 2 of the segmenter's alternation) and the symmetry index
    of every feature, 100 (foot 1 - foot 2) / mean of both (%; Robinson et al. 1987)."""
    feet = {foot: summary([r for r in rows if r.get('foot') == foot]) for foot in (1, 2)}
    asymmetry = {}
    for k in FEATURE_NAMES:
        a, b = feet[1][k]['mean'], feet[2][k]['mean']
        ok = a is not None and b is not None and a + b != 0
        asymmetry[k] = 100.0 * (a - b) / (0.5 * (a + b)) if ok else None
    return {'feet': {str(f): s for f, s in feet.items()}, 'asymmetry_pct': asymmetry}


def mode_selection(rows: list[dict]) -> dict:
    """Share of fitted stances that need no overdamped mode, and the Spearman correlation of
    the BIC margin (favouring three modes) with the loading rate (thesis sec. 6.2: faster
    loading, smoother impact-to-active transitions need no third mode)."""
    fitted = [r for r in rows if r['status'] == 'ok' and math.isfinite(r['bic_margin'])]
    out = {'two_mode_share': (sum(r['modes_used'] == 2 for r in fitted) / len(fitted))
           if fitted else None, 'bic_margin_vs_loading_rate_spearman': None}
    pairs = np.array([(r['bic_margin'], r['loading_rate_N_per_s']) for r in fitted
                      if math.isfinite(r.get('loading_rate_N_per_s', math.nan))])
    if len(pairs) > 2:
        from scipy.stats import spearmanr
        out['bic_margin_vs_loading_rate_spearman'] = float(spearmanr(pairs[:, 0],
                                                                     pairs[:, 1])[0])
    return {'mode_selection': out}


def write_report(path, out_dir, *, workers: int = 0, stance: int = -1,
                 method: str = 'joint', options: dict | None = None,
                 config: SegmenterConfig | None = None, prior: str = 'trial',
                 modes: str = 'auto') -> list[Path]:
    """Analyse the recording at path and write stances.csv, stances.json, summary.json and
    fig27.png, overlay.png, parameters.png into out_dir; returns the paths."""
    rec = read_recording(path, **(options or {}))
    for warning in rec.warnings:
        print(f'warning: {warning}', file=sys.stderr)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    workers = workers or os.cpu_count() or 1
    n_est = max(1, int(rec.duration_s / 0.3))
    results = analyse(rec, config=config, method=method, workers=workers,
                      progress=_progress(2 * n_est), prior=prior, modes=modes)
    rows = [r.row() for r in results]
    cols = list(rows[0]) if rows else []
    for r in rows:
        cols += [k for k in r if k not in cols]
    paths = [out / 'stances.csv', out / 'stances.json', out / 'summary.json']
    with paths[0].open('w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    clean = [{k: (None if isinstance(v, float) and not math.isfinite(v) else v)
              for k, v in r.items()} for r in rows]
    paths[1].write_text(json.dumps({'source': str(path), 'method': method, 'stances': clean},
                                   indent=1))
    paths[2].write_text(json.dumps({'source': str(path), 'stances': len(rows),
                                    'fitted': sum(r['status'] == 'ok' for r in rows),
                                    'summary': summary(rows), **by_foot(rows),
                                    **mode_selection(rows)}, indent=1))
    paths += _figures(results, out, stance)
    return paths


def _figures(results, out: Path, chosen: int) -> list[Path]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fitted = [r for r in results if r.fit is not None and r.fit.ok]
    if not fitted:
        return []
    if chosen < 0:
        order = np.argsort([r.fit.nrmse_pct for r in fitted])
        pick = fitted[int(order[len(order) // 2])]
    else:
        pick = next((r for r in fitted if r.stance.index == chosen), fitted[0])
    s, fit = pick.stance, pick.fit
    t = s.t - s.t[0]
    p, stage = fit.params, fit.stagewise
    m_stage = modes(stage, t)
    m = modes(p, t)
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    act = t >= fit.active_start_s
    ax[0, 0].plot(t, s.fz, 'k', lw=1, label='measured')
    ax[0, 0].plot(t[act], m_stage[0][act], 'r--', label='mode 1 (active-peak region)')
    ax[0, 0].set_title('(b) mode 1 on the active-peak region')
    ax[0, 1].plot(t, s.fz - m_stage[0], 'k', lw=1, label='residual')
    ax[0, 1].plot(t, m_stage[1] + m_stage[2], 'r--', label='modes 2 + 3')
    ax[0, 1].set_title('(c) residual vs modes 2 + 3 (stagewise)')
    for k, name in enumerate(('mode 1', 'mode 2', 'mode 3')):
        ax[1, 0].plot(t, m[k], label=name)
    ax[1, 0].plot(t, m.sum(axis=0), 'k', lw=1.5, label='sum')
    ax[1, 0].set_title('(d) the three modes (joint fit) and their sum')
    ax[1, 1].plot(t, s.fz, 'k', lw=1, label='measured')
    ax[1, 1].plot(t, evaluate(p, t), 'r--', label=f'model, NRMSE {fit.nrmse_pct:.2f} %')
    ax[1, 1].set_title('(a) measured vs total model')
    for a in ax.ravel():
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
        a.set_ylabel('vertical GRF (N)')
    for a in ax[1]:
        a.set_xlabel('time from touchdown (s)')
    fig.suptitle(f'stance {s.index} (touchdown {s.touchdown_s:.3f} s)')
    fig.tight_layout()
    paths = [out / 'fig27.png', out / 'overlay.png', out / 'parameters.png']
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 5))
    for r in fitted:
        tt = r.stance.t - r.stance.t[0]
        ax.plot(tt, r.stance.fz, color='0.6', lw=0.5)
        ax.plot(tt, evaluate(r.fit.params, tt), color='C3', lw=0.5, alpha=0.6)
    ax.set_xlabel('time from touchdown (s)')
    ax.set_ylabel('vertical GRF (N)')
    ax.set_title(f'{len(fitted)} stances (grey) and their modal fits (red)')
    fig.savefig(paths[1], dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(4, 3, figsize=(12, 9), sharex=True)
    idx = np.array([r.stance.index for r in fitted])
    foot = np.array([r.stance.foot for r in fitted])
    values = np.array([r.fit.params.as_array() for r in fitted])
    errors = np.array([[r.fit.se.get(n, np.nan) for n in SE_NAMES] for r in fitted])
    for k, a in enumerate(ax.ravel()):
        for f, color in ((1, 'C0'), (2, 'C1'), (0, '0.5')):
            on = foot == f
            if on.any():
                a.errorbar(idx[on], values[on, k], yerr=np.nan_to_num(errors[on, k]), fmt='.',
                           ms=3, lw=0.6, color=color,
                           label=f'foot {f}' if f else 'foot unknown')
        a.set_title(PARAM_NAMES[k], fontsize=9)
    ax[0, 0].legend(fontsize=7)
    for a in ax[-1]:
        a.set_xlabel('stance index')
    fig.tight_layout()
    fig.savefig(paths[2], dpi=100)
    plt.close(fig)
    return paths


def lpm_compare(path, model: str, *, body_mass_kg: float = 0.0) -> list[dict]:
    """Fit model's free parameters to every full stance; its NRMSE beside the modal model's."""
    rec = read_recording(path)
    stances = [s for s in segment(rec.t, rec.fz) if s.complete]
    if not stances:
        raise ValueError(f'{path}: no complete stance')
    if body_mass_kg <= 0:     # mean force over whole steps = body weight
        span = slice(np.searchsorted(rec.t, stances[0].touchdown_s),
                     np.searchsorted(rec.t, stances[-1].touchdown_s))
        body_mass_kg = float(np.mean(rec.fz[span] - stances[0].offset_N)) / G
    build, start = fittable(model, body_mass_kg)
    rows = []
    for s in stances:
        t = s.t - s.t[0]
        res = fit_lpm(build, start, t, s.fz)
        modal = fit_stance(s.t, s.fz)
        rows.append({'index': s.index, 'touchdown_s': s.touchdown_s,
                     'lpm_nrmse_pct': res.nrmse_pct, 'modal_nrmse_pct': modal.nrmse_pct,
                     'lpm_params': res.params})
    return rows
