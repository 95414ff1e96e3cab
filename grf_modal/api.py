"""The Python API for notebooks and scripts.

Read a recording, analyse it into a table, fit one stance, identify the body behind its
modes; exported lazily from ``grf_modal``.
"""
from __future__ import annotations

from grf_modal.fit.status import PRIOR_BUDGET_PCT


def read(path, **options):
    """Read a force-plate recording of any supported format.

    Parameters
    ----------
    path : str or Path
        A .csv, .mot/.sto, .c3d file or a bag (.mcap file or rosbag2 folder).
    **options
        Reader options: ``column`` (.csv/.mot: one plate's vertical force), ``plate``,
        ``units``, ``vertical_sign`` (.c3d), ``topic`` (bags), ``strict``.

    Returns
    -------
    grf_modal.io.recording.Recording
        Stamps ``t`` (s, strictly increasing), vertical force ``fz`` (N, z up) and the
        reader's ``warnings`` (one line each: what it skipped, and where).
    """
    from grf_modal.io.recording import read_recording
    return read_recording(path, **options)


def analyse(path, *, prior: str = 'trial', method: str = 'joint', modes: str = 'auto',
            prior_budget_pct: float = PRIOR_BUDGET_PCT, workers: int = 1, config=None,
            plate_modes_hz: tuple[float, ...] = (), remove_instrument: bool = False,
            **options):
    """Segment a recording and fit the modal model to every stance.

    Parameters
    ----------
    path : str, Path or Recording
        A recording file (see ``read``) or a Recording already read.
    prior : {'trial', 'running', 'none'}
        The repeatable fit (a prior toward each foot's consensus over the trial), the live
        decomposer's running consensus, or the free fit.
    method : {'joint', 'stagewise'}
        All modes at once, or the thesis' stagewise method.
    modes : {'auto', '3'}
        With or without the overdamped mode by BIC, or always three.
    prior_budget_pct : float
        The most NRMSE (points) the prior may cost a stance against its free fit.
    workers : int
        Processes for the fits (0: one per core); the results do not depend on it.
    config : grf_modal.segment.SegmenterConfig, optional
        The segmenter's levels (N); its defaults otherwise.
    plate_modes_hz : tuple of float
        The plate's known resonances (Hz): runner poles within 5 % are flagged instrument.
    remove_instrument : bool
        With the trial prior: each stance fitted again, free, with the part of its force its
        foot's instrument poles hold removed (the rows are of that force).
    **options
        Reader options (see ``read``).

    Returns
    -------
    pandas.DataFrame
        One row per stance, the columns of ``grf-modal fit --json`` (declared in
        grf_modal.io.schema, listed in docs/messages.md: index, foot, touchdown_s, liftoff_s,
        t0_s, t1_s, the 12 parameters and their standard errors, nrmse_pct, ..., the
        features and the identified body, the runner fields); NaN where a stance has no
        value (a partial stance is not fitted). ``attrs['runner']``: each foot's runner model
        (the JSON object of ``grf-modal fit --json``'s ``runner``), ``attrs['body_mass_kg']``:
        the mean vertical force over whole strides / g.
    """
    import pandas as pd

    from grf_modal.io.recording import Block
    from grf_modal.io.recording import open_recording
    from grf_modal.io.recording import Recording
    from grf_modal.offline.analysis import analyse_stream
    from grf_modal.io.schema import ROW_COLUMNS
    from grf_modal.offline.runners import TrialRunner
    blocks = [Block(path.t, path.fz)] if isinstance(path, Recording) else \
        open_recording(path, **options)
    runner = TrialRunner(plate_modes_hz=plate_modes_hz, remove_instrument=remove_instrument)
    rows = [r.row() for r in analyse_stream(blocks, config=config, method=method,
                                            workers=workers, prior=prior, modes=modes,
                                            prior_budget_pct=prior_budget_pct, runner=runner)]
    table = pd.DataFrame(rows, columns=list(ROW_COLUMNS))
    table.attrs.update(runner.tail())
    return table


def study(paths, *, meta=None, meta_from_name: str = '', plates: str = 'auto',
          out=None, workers: int = 0, prior: str = 'trial', scheduler: str = ''):
    """Analyse a study's recordings as ``grf-modal batch`` does; its stance and summary tables.

    Parameters
    ----------
    paths : str, Path or list of them
        Recordings, directories (searched recursively) or glob patterns.
    meta : str or Path, optional
        The study's metadata CSV: a ``file`` column (a recording's path, name or stem) and
        any others (subject, speed, ...), joined to every row.
    meta_from_name : str
        A name pattern such as ``'{subject}_v{speed}_r{repeat}'``, parsed from each name.
    plates : str
        ``'auto'``, ``'sum'`` or the plates named with their feet (``'fz_belt1_N:1,...'``).
    out : str or Path, optional
        The batch's output directory (kept); a temporary one otherwise.
    workers, prior, scheduler
        As ``grf-modal batch``'s --workers, --prior and --scheduler.

    Returns
    -------
    (pandas.DataFrame, pandas.DataFrame)
        The stance rows (batch's DIR/stances: a row per stance, ``source`` and ``plate``
        first, then the columns of ``analyse``, then the metadata's) and the study table
        (DIR/summary.parquet: a row per recording, plate and foot; grf_modal.io.schema.SUMMARY
        and the metadata's columns).
    """
    import tempfile
    from pathlib import Path

    import pandas as pd

    from grf_modal.offline import meta as study_meta
    from grf_modal.offline.batch import RESERVED
    from grf_modal.offline.batch import run_batch
    inputs = [paths] if isinstance(paths, (str, Path)) else list(paths)
    info = study_meta.read(meta, meta_from_name, reserved=RESERVED)
    with tempfile.TemporaryDirectory(prefix='grf_study_') as tmp:
        where = Path(out) if out else Path(tmp) / 'study'
        run_batch(inputs, where, options={'prior': prior, 'plates': plates},
                  workers=workers, scheduler=scheduler, meta=info)
        stances = pd.read_parquet(where / 'stances')
        summary = pd.read_parquet(where / 'summary.parquet')
    return stances, summary
