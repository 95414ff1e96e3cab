"""The study's figures and table (`grf-modal study-report STUDY_DIR --x speed --by subject`).

From a batch's summary.parquet: for every summarized feature and runner pole, a figure of each
recording's value (its median; the 95 % bootstrap interval, or +-2 standard errors for a runner
pole) against the covariate, one line per group and foot through the groups' medians at each
covariate value; and the table as Markdown (summary.md), beside the PNGs.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from grf_modal.errors import GrfModalError
from grf_modal.io.schema import SUMMARIZED
from grf_modal.io.schema import SUMMARY
from grf_modal.fit.runner import MAX_ORDER

UNITS = {f.name: f.unit for f in SUMMARY}
TABLE_FEATURES = ('contact_s', 'flight_s', 'active_peak_N', 'fn1_hz', 'fn2_hz')


def load(study_dir, x: str, by: str = ''):
    """Read a batch's summary.parquet (pandas), checking the covariate and grouping columns."""
    import pandas as pd
    path = Path(study_dir) / 'summary.parquet'
    if not path.exists():
        raise GrfModalError(f'{study_dir}: no summary.parquet (run grf-modal batch into it)')
    table = pd.read_parquet(path)
    extra = [c for c in table.columns if c not in UNITS]
    for name, what in ((x, '--x'), (by, '--by')):
        if name and name not in table.columns:
            raise GrfModalError(f'{what} {name!r} is not a column of {path} (metadata '
                                f'columns: {", ".join(extra) or "none"})')
    if not np.issubdtype(table[x].dtype, np.number):
        raise GrfModalError(f'--x {x!r} is not numeric in {path}')
    return table


def figures(table) -> list[tuple[str, str, str, str]]:
    """Give every figure's (name, value column, low column, high column) the table can fill."""
    out = [(f, f'{f}_median', f'{f}_ci_lo', f'{f}_ci_hi') for f in SUMMARIZED]
    for k in range(1, MAX_ORDER + 1):
        out += [(f'runner_fn{k}_hz', f'runner_fn{k}_hz', f'runner_se_fn{k}_hz', ''),
                (f'runner_zeta{k}', f'runner_zeta{k}', f'runner_se_zeta{k}', '')]
    return [f for f in out if f[1] in table and np.isfinite(table[f[1]].to_numpy(float)).any()]


def draw(table, figure, x: str, by: str, out: Path) -> Path:
    """Draw one figure into out/NAME.png; return its path."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    name, value, low, high = figure
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    fig.subplots_adjust(left=0.1, right=0.74, bottom=0.12, top=0.91)   # the legend beside
    groups = table.groupby([by, 'foot'] if by else ['foot'], sort=True)
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        v = g[value].to_numpy(float)
        if high:
            lo, hi = v - g[low].to_numpy(float), g[high].to_numpy(float) - v
        else:                                     # a runner pole: +-2 standard errors
            lo = hi = 2.0 * g[low].to_numpy(float)
        xs = g[x].to_numpy(float)
        label = (f'{by} {_text(key[0])}, ' if by else '') + f'foot {key[-1]}'
        bars = ax.errorbar(xs, v, yerr=[np.nan_to_num(lo), np.nan_to_num(hi)], fmt='o',
                           ms=4, capsize=2, alpha=0.7, label=label)
        at = np.unique(xs[np.isfinite(xs)])
        mid = [np.nanmedian(v[xs == u]) if np.isfinite(v[xs == u]).any() else np.nan
               for u in at]
        ax.plot(at, mid, '-', color=bars[0].get_color())
    unit = UNITS.get(value, '')
    ax.set_xlabel(x)
    ax.set_ylabel(f'{name}' + (f' ({unit})' if unit else ''))
    ax.set_title(f'{name} against {x}' + (f', by {by}' if by else ''))
    # a fixed layout, the legend outside the axes: tight_layout and the legend's search for
    # the best place had been half of a figure's time; PNG compression level 1 a tenth
    ax.legend(fontsize='small', loc='upper left', bbox_to_anchor=(1.01, 1.0))
    path = out / f'{name}.png'
    fig.savefig(path, dpi=110, pil_kwargs={'compress_level': 1})
    plt.close(fig)
    return path


def _text(v) -> str:
    return f'{v:g}' if isinstance(v, float) else str(v)


def markdown(table, x: str, by: str) -> str:
    """Give the study table as Markdown: keys, covariate, group, the main medians [95 % CI]."""
    head = ['source', 'plate', 'foot', 'n_stances', x] + ([by] if by else []) + \
        [f'{f} median [CI]' for f in TABLE_FEATURES] + ['runner poles (Hz)']
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for _, r in table.sort_values([c for c in (by, x, 'source', 'foot') if c]).iterrows():
        cells = [Path(str(r['source'])).name, str(r['plate']) or '-', str(r['foot']),
                 str(r['n_stances']), f'{r[x]:g}'] + ([_text(r[by])] if by else [])
        cells += [f'{r[f + "_median"]:.4g} [{r[f + "_ci_lo"]:.4g}, {r[f + "_ci_hi"]:.4g}]'
                  for f in TABLE_FEATURES]
        poles = [f'{r[f"runner_fn{k}_hz"]:.2f}' for k in range(1, int(r['runner_order']) + 1)]
        lines.append('| ' + ' | '.join(cells + [', '.join(poles) or '-']) + ' |')
    return '\n'.join(lines) + '\n'


_JOB: dict = {}                 # what a figure worker draws from (set before the fork)


def _draw(figure) -> Path:
    return draw(_JOB['table'], figure, _JOB['x'], _JOB['by'], _JOB['out'])


def study_report(study_dir, x: str, by: str = '', out=None, progress=None,
                 workers: int = 0) -> list[Path]:
    """Write the figures and summary.md of a batch into out (default STUDY_DIR/report).

    The figures are drawn in workers forked processes (0: one per core); progress(done,
    total) after each. The paths written, the table's last.
    """
    import multiprocessing as mp
    import os
    table = load(study_dir, x, by)
    out = Path(out) if out else Path(study_dir) / 'report'
    out.mkdir(parents=True, exist_ok=True)
    todo = figures(table)
    _JOB.update(table=table, x=x, by=by, out=out)
    workers = min(workers or os.cpu_count() or 1, len(todo))
    written = []
    if workers > 1:
        with mp.get_context('fork').Pool(workers) as pool:
            for path in pool.imap(_draw, todo):
                written.append(path)
                if progress:
                    progress(len(written), len(todo))
    else:
        for fig in todo:
            written.append(_draw(fig))
            if progress:
                progress(len(written), len(todo))
    md = out / 'summary.md'
    md.write_text(f'# Study: {len(table)} rows (recording x plate x foot) against {x}\n\n'
                  + markdown(table, x, by))
    return [*written, md]
