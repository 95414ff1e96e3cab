"""Offline report of a recording: tables, summaries, figures and the LPM comparison.

Per-stance CSV/JSON, a Table-6-like summary, the thesis' Fig. 27 panels for one stance, an overlay
of all stances, parameters over stance index; and the LPM comparison of the thesis' Appendix A on
any data.
"""
from __future__ import annotations

from array import array
import json
import math
from pathlib import Path
import sys

import numpy as np

from grf_modal.offline import interrupt
from grf_modal.offline.analysis import analyse_stream
from grf_modal.offline.runners import TrialRunner
from grf_modal.offline.analysis import StanceFit
from grf_modal.fit.fitting import fit_stance
from grf_modal.fit.status import PRIOR_BUDGET_PCT
from grf_modal.model.gravity import GRAVITY
from grf_modal.model.identification import VALUE_NAMES
from grf_modal.offline.interrupt import DeferredInterrupt
from grf_modal.io.recording import open_recording
from grf_modal.io.recording import read_recording
from grf_modal.io.results import CsvRows
from grf_modal.io.results import ended_by
from grf_modal.io.results import JsonRows
from grf_modal.lpm import fittable
from grf_modal.lpm.fitting import fit_lpm
from grf_modal.model.modal_model import evaluate
from grf_modal.model.modal_model import FEATURE_NAMES
from grf_modal.model.modal_model import modes
from grf_modal.model.modal_model import PARAM_NAMES
from grf_modal.offline.progress import progress_for
from grf_modal.io.schema import ROW_COLUMNS
from grf_modal.io.schema import STANCE
from grf_modal.offline.spool import Spool
from grf_modal.segment.noise import MAD_TO_SD
from grf_modal.segment import segment
from grf_modal.segment import SegmenterConfig
from grf_modal.fit.uncertainty import SE_NAMES


OVERLAY_MAX = 200      # stances drawn in overlay.png (evenly spaced when there are more)
ID_VALUES = tuple(f'id_{n}' for n in VALUE_NAMES)      # the identified two-mass LPM
ID_SE = tuple(f'id_se_{n}' for n in VALUE_NAMES)         # and their standard errors
UNDETERMINED_REL = 0.25   # an identified value whose median relative error exceeds this
NUMERIC = (*PARAM_NAMES, *SE_NAMES, 'nrmse_pct', *FEATURE_NAMES, *ID_VALUES, *ID_SE,
           'bic_margin', 'modes_used', 'foot', 'index', 'touchdown_s', 'mode2_pole',
           'runner_nrmse_pct')


def robust_cv(values) -> float | None:
    """1.4826 MAD / |median| (a robust coefficient of variation); None when the median is 0."""
    v = np.asarray(values, dtype=float)
    med = float(np.median(v)) if v.size else 0.0
    return MAD_TO_SD * float(np.median(np.abs(v - med))) / abs(med) if med else None


class Table:
    """The numeric columns of per-stance rows, 8 bytes a value.

    They include whether each fit is ok: what the summaries and the parameter figure need of a
    day of stances.
    """

    def __init__(self):
        self._cols = {k: array('d') for k in NUMERIC}
        self._ok = array('b')

    def add(self, row: dict) -> None:
        for k, col in self._cols.items():
            v = row.get(k)
            col.append(math.nan if v is None else float(v))
        self._ok.append(row['status'] == 'ok')

    def __len__(self) -> int:
        return len(self._ok)

    def __getitem__(self, key: str) -> np.ndarray:
        return np.frombuffer(self._cols[key], dtype=float) if len(self) else np.zeros(0)

    @property
    def ok(self) -> np.ndarray:
        return np.frombuffer(self._ok, dtype=np.int8).astype(bool) if len(self) else \
            np.zeros(0, bool)


MODE2_KEYS = ('G2', 'a2', 'w2', 'p2', 'E2', 'fn2_hz', 'zeta2', *ID_VALUES)   # of mode 2


def summary(table: Table, where=None, *, mode2: bool = False) -> dict:
    """Summarise every parameter and feature over the fitted stances.

    mean, sd and robust CV (1.4826 MAD / |median|) over fitted stances (and where) of every
    parameter, feature, the NRMSE and the identified LPM's values (over identifiable ones); for
    these also the median relative standard error of one stance's value (median_rel_se) and
    whether it exceeds UNDETERMINED_REL (undetermined: the modes do not tell it). Mode 2's
    values and those identified from it (MODE2_KEYS) only with mode2, where the stances share
    one runner pole of mode 2 (by_mode2_pole): over stances of two components they are no one
    runner's.
    """
    keys = [k for k in (*PARAM_NAMES, 'nrmse_pct', *FEATURE_NAMES, *ID_VALUES)
            if mode2 or k not in MODE2_KEYS]
    fitted = table.ok if where is None else table.ok & where
    out = {}
    for k in keys:
        v = table[k][fitted]
        v = v[np.isfinite(v)]
        out[k] = {'mean': float(v.mean()) if v.size else None,
                  'sd': float(v.std(ddof=1)) if v.size > 1 else None, 'robust_cv': robust_cv(v),
                  'n': int(v.size)}
    for k, se in zip(ID_VALUES, ID_SE) if mode2 else ():
        value, err = table[k][fitted], table[se][fitted]
        keep = np.isfinite(value) & np.isfinite(err) & (value != 0)
        rel = float(np.median(err[keep] / np.abs(value[keep]))) if keep.any() else None
        out[k].update({'median_rel_se': rel,
                       'undetermined': rel is not None and rel > UNDETERMINED_REL})
    return out


def by_foot(table: Table) -> dict:
    """Summarise per foot, with the symmetry index of every feature.

    Per-foot summaries (feet 1 and 2 of the segmenter's alternation) and the symmetry index of
    every feature, 100 (foot 1 - foot 2) / mean of both (%; Robinson et al. 1987); mode 2's
    values per runner pole only (by_mode2_pole).
    """
    feet = {foot: summary(table, table['foot'] == foot) for foot in (1, 2)}
    asymmetry = {}
    for k in (k for k in FEATURE_NAMES if k not in MODE2_KEYS):
        a, b = feet[1][k]['mean'], feet[2][k]['mean']
        ok = a is not None and b is not None and a + b != 0
        asymmetry[k] = 100.0 * (a - b) / (0.5 * (a + b)) if ok else None
    return {'feet': {str(f): s for f, s in feet.items()}, 'asymmetry_pct': asymmetry}


def by_mode2_pole(table: Table) -> dict:
    """Summarise the thesis parameters per foot and per runner pole its mode 2 holds.

    foot -> mode2_pole -> the summary of those stances (never mean +- sd over mixed
    components) with their share of the foot's fitted stances.
    """
    out = {}
    for foot in (1, 2):
        mine = table.ok & (table['foot'] == foot)
        n = int(mine.sum())
        poles = sorted({int(k) for k in table['mode2_pole'][mine]})
        out[str(foot)] = {str(k): {'share': float(np.sum(table['mode2_pole'][mine] == k)) / n,
                                   **summary(table, mine & (table['mode2_pole'] == k),
                                             mode2=True)}
                          for k in poles}
    return out


def mode_selection(table: Table) -> dict:
    """Summarise the choice of modes against the loading rate.

    Share of fitted stances that need no overdamped mode, and the Spearman correlation of the
    BIC margin (favouring three modes) with the loading rate (thesis sec. 6.2: faster loading,
    smoother impact-to-active transitions need no third mode).
    """
    fitted = table.ok & np.isfinite(table['bic_margin'])
    n = int(fitted.sum())
    out = {'two_mode_share': float(np.sum(table['modes_used'][fitted] == 2)) / n if n else None,
           'bic_margin_vs_loading_rate_spearman': None}
    rate = table['loading_rate_N_per_s']
    pairs = fitted & np.isfinite(rate)
    if pairs.sum() > 2:
        from scipy.stats import spearmanr
        out['bic_margin_vs_loading_rate_spearman'] = float(
            spearmanr(table['bic_margin'][pairs], rate[pairs])[0])
    return {'mode_selection': out}


def write_report(path, out_dir, *, workers: int = 0, stance: int = -1,
                 method: str = 'joint', options: dict | None = None,
                 config: SegmenterConfig | None = None, prior: str = 'trial',
                 prior_budget_pct: float = PRIOR_BUDGET_PCT,
                 modes: str = 'auto', plate_modes_hz: tuple[float, ...] = (),
                 remove_instrument: bool = False) -> list[Path]:
    """Analyse the recording at path and write its report into out_dir.

    It writes stances.csv, stances.json, summary.json and features.png, fig27.png, overlay.png,
    parameters.png (see _figures), runner.png (each foot's runner model: its stabilization
    diagram and BIC per order) and returns the paths. Rows are written as the stances are
    fitted, the fitted stances wait in a spool (grf_modal.offline.spool: beyond the first 2048,
    on disk) for the figures: memory does not grow with the recording. On an error or Ctrl-C
    the tables hold the stances done so far.
    """
    stream = open_recording(path, **(options or {}))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bar = progress_for(stream, passes=2 if prior == 'trial' else 1)
    runner = TrialRunner(plate_modes_hz=plate_modes_hz, remove_instrument=remove_instrument)
    results = analyse_stream(stream, config=config, method=method, workers=workers,
                             progress=bar, prior=prior, modes=modes,
                             prior_budget_pct=prior_budget_pct, runner=runner)
    paths = [out / 'stances.csv', out / 'stances.json', out / 'summary.json']
    table, fitted = Table(), Spool()
    tail: dict = {}
    with paths[0].open('w', newline='') as fc, paths[1].open('w') as fj, fitted:
        csv_rows = CsvRows(fc, ROW_COLUMNS)
        json_rows = JsonRows(fj, {'source': str(path), 'method': method})
        try:
            with DeferredInterrupt():
                for r in results:
                    _add(r, csv_rows, json_rows, table, fitted)
        except BaseException as exc:
            tail = ended_by(exc)
            raise
        finally:
            json_rows.close(**tail)
            csv_rows.close()
            if bar:
                bar.close()
            for warning in stream.warnings:
                print(f'warning: {warning}', file=sys.stderr)
        paths[2].write_text(json.dumps({'source': str(path), **runner.tail(),
                                        'stances': len(table),
                                        'fitted': int(table.ok.sum()),
                                        'by_mode2_pole': by_mode2_pole(table),
                                        'summary': summary(table), **by_foot(table),
                                        **mode_selection(table)}, indent=1))
        paths += _figures(fitted, table, out, stance)
        if any(m is not None for m in runner.models.values()):
            paths.append(_runner_figure(runner.models, out / 'runner.png'))
    return paths


def _add(r, csv_rows, json_rows, table, fitted) -> None:
    """One stance into the tables (and the spool of fitted ones, for the figures)."""
    row = r.row()
    csv_rows.write(row)
    json_rows.write(row)
    table.add(row)
    if r.fit is not None and r.fit.ok:
        fitted.append(StanceFit(r.stance, r.fit))      # the figures need no row
    interrupt.check()


def _figures(fitted: Spool, table: Table, out: Path, chosen: int) -> list[Path]:
    """Draw the report's figures.

    features.png (what people compare, per foot over the trial), fig27.png (one stance's
    modes), overlay.png (the stances and their fits), parameters.png (the raw parameters).
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    if not len(fitted):
        return []
    paths = []
    for name, draw in (('features', _features), ('fig27', _fig27), ('overlay', _overlay),
                       ('parameters', _parameters)):
        fig = draw(plt, fitted, table, chosen)
        paths.append(out / f'{name}.png')
        fig.savefig(paths[-1], dpi=110 if name in ('fig27', 'overlay') else 100)
        plt.close(fig)
    return paths


# (field, its standard error field or None, scale to the axis' unit, the axis' unit)
FEATURE_PANELS = (('contact_s', None, 1e3, 'ms'), ('impact_peak_N', None, 1.0, 'N'),
                  ('active_peak_N', None, 1.0, 'N'),
                  ('loading_rate_N_per_s', None, 1e-3, 'kN/s'),
                  ('fn1_hz', None, 1.0, 'Hz'), ('zeta1', None, 1.0, ''),
                  ('fn2_hz', None, 1.0, 'Hz'), ('zeta2', None, 1.0, ''),
                  ('id_k_leg_per_kg', 'id_se_k_leg_per_kg', 1e-3, 'kN/m/kg'),
                  ('id_k_ground_per_kg', 'id_se_k_ground_per_kg', 1e-3, 'kN/m/kg'),
                  ('id_mass_ratio', 'id_se_mass_ratio', 1.0, ''),
                  ('nrmse_pct', None, 1.0, '%'))


def _per_foot(ax, x, foot, y, err):
    """Plot y against x with a colour per foot.

    y (with its standard errors err, or None) against x, a colour per foot; the axis spans the
    values (2nd to 98th percentile and a margin), not the widest error bar.
    """
    for f, color in ((1, 'C0'), (2, 'C1'), (0, '0.5')):
        on = foot == f
        if on.any():
            ax.errorbar(x[on], y[on], yerr=None if err is None else np.nan_to_num(err[on]),
                        fmt='.', ms=3, lw=0.6, color=color,
                        label=f'foot {f}' if f else 'foot unknown')
    finite = y[np.isfinite(y)]
    if err is not None and finite.size:
        lo, hi = np.percentile(finite, [2, 98])
        margin = 0.25 * (hi - lo) or 0.1 * abs(hi) or 1.0
        ax.set_ylim(lo - margin, hi + margin)


def _per_pole(ax, x, foot, pole, y):
    """Plot y against x, a colour per foot and a marker per runner pole of mode 2."""
    for f, color in ((1, 'C0'), (2, 'C1'), (0, '0.5')):
        for k in sorted({int(v) for v in pole[foot == f]}):
            on = (foot == f) & (pole == k)
            ax.plot(x[on], y[on], MARKERS[k % len(MARKERS)], ms=3, color=color,
                    label=f'foot {f}, pole {k}' if k else f'foot {f}, no runner')
    ax.legend(fontsize=6)


MARKERS = ('x', 'o', 's', '^', 'v', 'D')      # per mode2_pole (0: none)


def _features(plt, fitted, table, chosen):
    """Plot what people compare, per foot against touchdown time.

    Contact time, peaks, loading rate, f_n and zeta of the two underdamped modes (mode 2's with
    a marker per runner pole it holds, mode2_pole: never one cloud of two components), the
    identified stiffnesses and mass ratio (with their standard errors) and the NRMSE, per foot
    against touchdown time, in the units of the axis.
    """
    has = np.isfinite(table['G1'])
    t, foot, pole = table['touchdown_s'][has], table['foot'][has], table['mode2_pole'][has]
    fig, ax = plt.subplots(3, 4, figsize=(13, 8), sharex=True)
    for a, (name, se, scale, unit) in zip(ax.ravel(), FEATURE_PANELS):
        if name in ('fn2_hz', 'zeta2'):
            _per_pole(a, t, foot, np.nan_to_num(pole), scale * table[name][has])
        else:
            _per_foot(a, t, foot, scale * table[name][has],
                      None if se is None else scale * table[se][has])
        a.set_title(f'{name} ({unit})' if unit else name, fontsize=9)
        a.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=7)
    for a in ax[-1]:
        a.set_xlabel('touchdown (s)')
    fig.tight_layout()
    return fig


def _fig27(plt, fitted, table, chosen):
    """Draw the thesis' Fig. 27 panels for the median stance (or the chosen one)."""
    has = np.isfinite(table['G1'])             # the stances in `fitted`: with parameters
    nrmse, index = table['nrmse_pct'][has], table['index'][has]
    if chosen < 0:
        order = np.argsort(nrmse)
        pick = fitted[int(order[len(order) // 2])]
    else:
        at = np.flatnonzero(index == chosen)
        pick = fitted[int(at[0]) if at.size else 0]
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
    return fig


def _overlay(plt, fitted, table, chosen):
    """Draw the stances (all, or OVERLAY_MAX evenly spaced) and their modal fits."""
    fig, ax = plt.subplots(figsize=(8, 5))
    n = len(fitted)
    drawn = np.unique(np.linspace(0, n - 1, min(n, OVERLAY_MAX)).round().astype(int))
    for k in drawn:
        r = fitted[int(k)]
        tt = r.stance.t - r.stance.t[0]
        ax.plot(tt, r.stance.fz, color='0.6', lw=0.5)
        ax.plot(tt, evaluate(r.fit.params, tt), color='C3', lw=0.5, alpha=0.6)
    ax.set_xlabel('time from touchdown (s)')
    ax.set_ylabel('vertical GRF (N)')
    shown = f'{n} stances' if drawn.size == n else f'{drawn.size} of {n} stances (evenly spaced)'
    ax.set_title(f'{shown} (grey) and their modal fits (red)')
    return fig


def _parameters(plt, fitted, table, chosen):
    """Draw the 12 raw parameters of Eq. (126) with their standard errors, per foot."""
    has = np.isfinite(table['G1'])
    idx, foot = table['index'][has], table['foot'][has]
    units = {f.name: f.unit for f in STANCE}
    fig, ax = plt.subplots(4, 3, figsize=(12, 9), sharex=True)
    for a, name, se in zip(ax.ravel(), PARAM_NAMES, SE_NAMES):
        _per_foot(a, idx, foot, table[name][has], table[se][has])
        a.set_title(f'{name} ({units[name]})', fontsize=9)
    ax[0, 0].legend(fontsize=7)
    for a in ax[-1]:
        a.set_xlabel('stance index')
    fig.tight_layout()
    return fig


def _runner_figure(models: dict, path: Path) -> Path:
    """Draw each foot's runner model: its stabilization diagram and its BIC per order.

    Top: every LSCE candidate pole (f_n against the linear prediction's order, coloured by
    zeta) and the model's poles (f_n +- 2 standard errors); bottom: the trial's BIC at each
    runner order tried, the chosen one marked.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    feet = [f for f, m in sorted(models.items()) if m is not None]
    fig, ax = plt.subplots(2, len(feet), figsize=(6 * len(feet), 7), squeeze=False,
                           gridspec_kw={'height_ratios': [3, 1]})
    for j, foot in enumerate(feet):
        m, top, bottom = models[foot], ax[0, j], ax[1, j]
        if m.stabilization:
            order, fn, zeta = np.array(m.stabilization).T
            dots = top.scatter(fn, order, c=zeta, s=10, cmap='viridis', vmin=0, vmax=0.3)
            fig.colorbar(dots, ax=top, label='zeta of the candidate')
        for p in m.poles:
            top.axvspan(p.fn_hz - 2 * p.se_fn_hz, p.fn_hz + 2 * p.se_fn_hz, color='C3', alpha=0.25)
            top.axvline(p.fn_hz, color='C3', lw=1)
            top.text(p.fn_hz, top.get_ylim()[1], f' {p.fn_hz:.1f} Hz\n zeta {p.zeta:.3f}'
                     f'{chr(10) + " varies" if p.varies else ""}'
                     f'{chr(10) + " " + p.source if p.source != "body" else ""}',
                     fontsize=7, va='top')
        top.set_xscale('log')
        top.set_xlabel('f_n (Hz)')
        top.set_ylabel('LSCE order')
        top.set_title(f'foot {foot}: runner poles (red, +- 2 se) on the stabilization diagram',
                      fontsize=9)
        orders = sorted(m.bic)
        bottom.plot(orders, [m.bic[k] for k in orders], 'k.-')
        if m.order in m.bic:
            bottom.plot([m.order], [m.bic[m.order]], 'o', color='C3', label='chosen')
            bottom.legend(fontsize=7)
            for k in orders:
                if k > m.order:         # the step that ended the search
                    why = 'a pole at a bound' if m.bic[k] < m.bic[m.order] else 'BIC rose'
                    bottom.annotate(f'stopped: {why}', (k, m.bic[k]), fontsize=7,
                                    xytext=(-4, 6), textcoords='offset points', ha='right')
        bottom.set_xticks(orders)
        bottom.set_xlabel('runner order (underdamped poles)')
        bottom.set_ylabel("trial's BIC")
        for a in (top, bottom):
            a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def lpm_compare(path, model: str, *, body_mass_kg: float = 0.0) -> list[dict]:
    """Fit model's free parameters to every full stance; its NRMSE beside the modal model's."""
    rec = read_recording(path)
    stances = [s for s in segment(rec.t, rec.fz) if s.complete]
    if not stances:
        raise ValueError(f'{path}: no complete stance')
    if body_mass_kg <= 0:     # mean force over whole steps = body weight
        span = slice(np.searchsorted(rec.t, stances[0].touchdown_s),
                     np.searchsorted(rec.t, stances[-1].touchdown_s))
        body_mass_kg = float(np.mean(rec.fz[span] - stances[0].offset_N)) / GRAVITY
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
