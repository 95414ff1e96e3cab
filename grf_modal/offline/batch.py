"""Large studies: many recordings analysed into one Parquet dataset (`grf-modal batch`).

Each recording is one task: the streaming analysis of grf_modal.offline.analysis (the same rows as
`grf-modal fit`), written by the task itself as one Parquet file per recording, named by the
recording's content (a SHA-256 of its bytes), in row groups as the stances are fitted; a JSON
summary of the recording goes beside it. Tasks run in forked processes on this machine (a
process that dies costs only its recording, which is retried once), or on a Dask distributed
cluster the user started (the same function, so identical rows). A failing recording becomes
a row with its status and error; the others are untouched. --resume skips recordings whose
content is already in the output.

Layout of DIR: stances/part-<key>.parquet (the dataset: pandas.read_parquet(DIR / 'stances')),
files/<key>.json (per recording), files.csv and files.parquet (the per-recording summary).
"""
from __future__ import annotations

from collections import deque
from contextlib import suppress
import glob
import hashlib
import json
import os
from dataclasses import replace
from pathlib import Path
import time

from grf_modal import heap
from grf_modal.offline.arrow import table
from grf_modal.offline.analysis import analyse_stream
from grf_modal.offline.meta import Meta
from grf_modal.offline.meta import PLATES
from grf_modal.offline.plates import parse as parse_plates
from grf_modal.offline.plates import plan
from grf_modal.offline.study_table import write_summary
from grf_modal.offline.runners import TrialRunner
from grf_modal.errors import GrfModalError
from grf_modal.errors import UnloadedError
from grf_modal.io.formats import SUFFIXES
from grf_modal.io.recording import open_recording
from grf_modal.io.schema import parquet_kinds
from grf_modal.io.schema import ROW_COLUMNS
from grf_modal.io.schema import SUMMARY_COLUMNS
from grf_modal.segment import SegmenterConfig

ROW_GROUP = 2048                 # stances per Parquet row group
COLUMNS = ('source', 'file_key', 'plate', *ROW_COLUMNS, 'error')
STATUS_FILE_ERROR = 'file_error'          # the row of a recording that could not be analysed
DIED = 'worker_died'
DUPLICATE = 'duplicate'                   # the same content as an earlier input: not redone
MISSING_FILE = 'missing'                  # a file of the metadata that is not among the inputs
RESERVED = frozenset({*COLUMNS, *SUMMARY_COLUMNS})   # no metadata column may be named so


def expand(inputs) -> list[str]:
    """Expand inputs into the recordings they name, in order, each once.

    Recordings named by inputs: files, directories (searched recursively; a directory with a
    metadata.yaml or .mcap files is one bag) and glob patterns, in order, each once. A name
    that matches nothing is kept, to be reported as a failing recording.
    """
    out: list[str] = []

    def add(p: Path):
        if p.is_dir():
            if (p / 'metadata.yaml').exists() or any(p.glob('*.mcap')):
                out.append(str(p))
                return
            for child in sorted(p.iterdir()):
                if child.is_dir() or child.suffix.lower() in SUFFIXES:
                    add(child)
        else:
            out.append(str(p))

    for name in map(str, inputs):
        matches = sorted(glob.glob(name, recursive=True)) if glob.has_magic(name) else [name]
        for m in matches or [name]:
            add(Path(m))
    seen: set = set()
    return [p for p in out if not (p in seen or seen.add(p))]


def content_key(path: str) -> str:
    """SHA-256 (first 20 hex digits) of a recording's bytes (a bag: its files, by name)."""
    h = hashlib.sha256()
    p = Path(path)
    files = sorted(f for f in p.iterdir() if f.is_file()) if p.is_dir() else [p]
    for f in files:
        if p.is_dir():
            h.update(f.name.encode() + b'\0')
        with f.open('rb') as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b''):
                h.update(chunk)
    return h.hexdigest()[:20]


def _kinds(meta_kinds: dict | None = None) -> dict[str, str]:
    """Column -> grf_modal.offline.arrow kind of the stance table (grf_modal.io.schema's).

    The metadata's columns (meta_kinds) follow the stance's.
    """
    return {**dict.fromkeys(COLUMNS, 'string'), **parquet_kinds(), **(meta_kinds or {})}


_KIND = {str: 'string', int: 'int64', float: 'float64'}    # of a summary's values
MISSING = 'missing-'           # key prefix of a recording that cannot be read to be hashed
# analyse_file's options, not analyse_stream's
FILE_OPTIONS = ('reader', 'plate_modes_hz', 'runner', 'remove_instrument', 'plates', 'meta',
                'meta_kinds')
RUNNER_KINDS = {'source': 'string', 'plate': 'string', 'foot': 'int64', 'pole': 'int64',
                'fn_hz': 'float64', 'zeta': 'float64', 'se_fn_hz': 'float64', 'se_zeta': 'float64',
                'varies': 'bool', 'pole_source': 'string', 'order': 'int64',
                'overdamped': 'bool', 'n_stances': 'int64', 'nrmse_pct_median': 'float64',
                'body_mass_kg': 'float64'}


def summary_of(source: str, status: str = 'ok', error: str = '', **values) -> dict:
    """Return a recording's summary, every column of files.csv (zeros until measured)."""
    return {'source': source, 'file_key': '', 'status': status, 'error': error, 'stances': 0,
            'fitted': 0, 'seconds': 0.0, 'attempts': 1, 'warnings': '', 'plates': '',
            'empty_plates': 0, 'meta': '', **values}


def file_key(path: str) -> tuple[str, str]:
    """Return a recording's content key, or a key from its name and why it cannot be read.

    (content_key(path), ''), or for a recording that cannot be read (a key from its name, why
    not).
    """
    try:
        return content_key(path), ''
    except OSError as exc:
        return MISSING + _path_hash(path), f'{path}: {exc.strerror or exc}'


def analyse_file(path: str, out: str, options: dict, attempt: int = 1) -> dict:
    """Analyse one recording into the dataset at out; return its summary.

    It writes out/stances/part-<key>.parquet and out/files/<key>.json, each to a temporary
    name, then renamed: complete or absent.

    options: 'reader' (open_recording options), 'plates' (grf_modal.offline.plates' spec),
    'meta' (the recording's metadata values, joined to every row) and 'meta_kinds' (every
    metadata column's kind), and analyse_stream's keywords.
    """
    import pyarrow.parquet as pq
    start = time.perf_counter()
    out_dir = Path(out)
    key, unreadable = file_key(path)
    summary = summary_of(path, file_key=key, attempts=attempt,
                         meta='ok' if options.get('meta') else 'none')
    if unreadable:
        summary.update(status=STATUS_FILE_ERROR, error=unreadable)
    part = out_dir / 'stances' / f'part-{key}.parquet'
    tmp = part.with_name(part.name + f'.{os.getpid()}.tmp')
    kinds = _kinds(options.get('meta_kinds', {}))
    base = {'source': path, 'file_key': key, **(options.get('meta') or {})}
    rows: list = []
    with pq.ParquetWriter(tmp, table([], kinds).schema) as writer:
        def write(row):
            rows.append(row)
            if len(rows) == ROW_GROUP:
                writer.write_table(table(rows, kinds))
                rows.clear()
        if summary['status'] == 'ok':
            try:
                _analyse_plates(path, options, base, summary, write)
            except (GrfModalError, ValueError, OSError) as exc:
                summary.update(status=STATUS_FILE_ERROR, error=str(exc))
        if summary['status'] == STATUS_FILE_ERROR:
            rows.append({**base, 'index': -1, 'status': STATUS_FILE_ERROR,
                         'error': summary['error']})
        if rows:
            writer.write_table(table(rows, kinds))
    tmp.replace(part)
    summary['seconds'] = time.perf_counter() - start
    _write_json(out_dir / 'files' / f'{key}.json', summary)
    return summary


def _analyse_plates(path: str, options: dict, base: dict, summary: dict, write) -> None:
    """Run one pipeline per plate of the recording, each row to write; fill its summary.

    A file error in any plate ends the file, its rows and counts up to it kept.
    """
    analysis = {k: v for k, v in options.items() if k not in FILE_OPTIONS}
    config = analysis.pop('config', None) or SegmenterConfig()
    plates, warnings = [], []
    planned = plan(path, options.get('plates', 'auto'), options.get('reader', {}))
    for plate in planned:
        runner = TrialRunner(plate_modes_hz=options.get('plate_modes_hz', ()),
                             on=options.get('runner', True), one_foot=bool(plate.foot),
                             remove_instrument=options.get('remove_instrument', False))
        cfg = replace(config, foot=plate.foot) if plate.foot else config
        done = {'plate': plate.name, 'foot': plate.foot, 'stances': 0, 'fitted': 0}
        plates.append(done)
        try:
            stream = open_recording(path, **plate.reader)
            for r in analyse_stream(stream, runner=runner, config=cfg, **analysis):
                write({**base, 'plate': plate.name, **r.row()})
                for d in (done, summary):
                    d['stances'] += r.stance.complete
                    d['fitted'] += r.fit is not None and r.fit.ok
        except UnloadedError as exc:          # one of several plates carries nothing
            if len(planned) == 1:
                raise
            warnings.append(f'{plate.name}: {exc}')
            continue
        warnings += [f'{plate.name}: {w}' if plate.name else w for w in stream.warnings]
        if runner.on:
            done.update(runner.tail())
    summary['warnings'] = ' | '.join(warnings)
    summary['plates'] = ','.join(f'{p["plate"] or "-"}:{p["stances"]}' for p in plates)
    summary['empty_plates'] = sum(not p['stances'] for p in plates)
    summary['by_plate'] = plates
    if len(plates) == 1 and 'runner' in plates[0]:
        summary.update(runner=plates[0]['runner'], body_mass_kg=plates[0]['body_mass_kg'])
    if not summary['stances']:
        summary.update(status='no_stance', error=f'{path}: no complete stance')


def _warm(paths) -> None:
    """Load the fit kernels and the tasks' lazy imports before the workers fork.

    Each forked process then starts ready (each would otherwise load the kernels, import
    pyarrow, ~0.1 s, and its recordings' reader), their objects kept out of the workers'
    collections.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq
    from grf_modal.fit.fitting import warm_up
    warm_up()
    pq.write_table(table([], _kinds()), pa.BufferOutputStream())
    kinds = {}
    for p in paths:
        kinds.setdefault(Path(p).suffix.lower() or 'bag', p)
    for p in kinds.values():
        try:
            open_recording(p)           # imports the reader; reads nothing
        except GrfModalError:
            pass                        # reported by the task
    heap.freeze()


def _write_json(path: Path, obj) -> None:
    tmp = path.with_name(path.name + f'.{os.getpid()}.tmp')
    tmp.write_text(json.dumps(obj, indent=1))
    tmp.replace(path)


def _worker(conn):
    """Analyse every task a forked worker receives, until it receives None.

    A forked worker: analyses every task (path, out, options, attempt) it receives, each
    summary back through conn, until it receives None.
    """
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)       # Ctrl-C is the parent's to handle
    for task in iter(conn.recv, None):
        conn.send(analyse_file(*task))


def _local(paths, out, options_of, workers, done):
    """Run the tasks in up to workers forked processes, each kept for the next task.

    A fork per recording cost ~10 ms of its 120 (the copied pages of the parent). A task whose
    process dies is retried once, in a new process, then reported as worker_died.
    """
    import multiprocessing as mp
    from multiprocessing.connection import wait
    ctx = mp.get_context('fork')
    todo = deque((p, 1) for p in paths)
    idle: list = []                    # (connection, process) of the workers waiting
    busy: dict = {}                    # connection -> (process, path, attempt)

    def start():
        conn, child = ctx.Pipe()
        proc = ctx.Process(target=_worker, args=(child,), daemon=True)
        proc.start()
        child.close()
        return conn, proc

    try:
        while todo or busy:
            while todo and len(busy) < workers:
                conn, proc = idle.pop() if idle else start()
                path, attempt = todo.popleft()
                conn.send((path, out, options_of(path), attempt))
                busy[conn] = (proc, path, attempt)
            for conn in wait(list(busy)):
                proc, path, attempt = busy.pop(conn)
                try:
                    summary = conn.recv()
                except EOFError:                       # the process died mid-recording
                    proc.join()
                    conn.close()
                    if attempt < 2:
                        todo.append((path, attempt + 1))
                    else:
                        done(summary_of(path, DIED, f'{path}: the worker process died twice '
                                        f'(exit code {proc.exitcode})', attempts=attempt))
                    continue
                idle.append((conn, proc))
                done(summary)
    finally:
        for proc, _, _ in busy.values():
            proc.terminate()
        for conn, proc in idle:
            with suppress(OSError):
                conn.send(None)
            proc.join()


def _dask(paths, out, options_of, address, done):
    """Run the tasks on the Dask cluster at address (one retry by Dask for a lost worker)."""
    from dask.distributed import as_completed
    from dask.distributed import Client
    with Client(address, timeout=30) as client:
        futures = {client.submit(analyse_file, p, out, options_of(p), pure=False, retries=1): p
                   for p in paths}
        for future in as_completed(futures):
            try:
                done(future.result())
            except Exception as exc:       # KilledWorker and the like: the cluster's report
                path = futures[future]
                done(summary_of(path, DIED, f'{path}: {type(exc).__name__}: {exc}',
                                attempts=2))


def run_batch(inputs, out, *, options: dict, workers: int = 0, scheduler: str = '',
              resume: bool = False, progress=None, meta: Meta | None = None) -> list[dict]:
    """Analyse every recording of inputs into the dataset at out.

    It returns the per-recording summaries, also written to out/files.csv and out/files.parquet
    (after an error or Ctrl-C too), and the study table out/summary.parquet and summary.csv;
    progress(summary, n_done, n_total) after each (first with None, 0, n_total). meta: the
    study's metadata (grf_modal.offline.meta), joined to every row; GrfModalError before
    anything is fitted for a name pattern that matches no recording or a bad --plates.
    """
    out_dir = Path(out)
    meta = meta or Meta()
    parse_plates(options.get('plates', 'auto'))
    inputs = expand(inputs)
    if meta.pattern is not None and inputs and not any(meta.raw(p) for p in inputs):
        raise GrfModalError(f'--meta-from-name: the pattern {meta.pattern.pattern!r} matches '
                            f'none of the {len(inputs)} recordings (e.g. {Path(inputs[0]).name})')
    values, meta_kinds = meta.join(inputs)
    for v in values.values():
        parse_plates((v or {}).get(PLATES) or 'auto')
    if (out_dir / 'files').exists() and not resume:
        raise GrfModalError(f'{out_dir} already holds a batch: pass --resume to continue it, '
                            'or choose another directory')
    for sub in ('stances', 'files'):
        (out_dir / sub).mkdir(parents=True, exist_ok=True)
    for stale in (out_dir / 'files').glob('meta-*.json'):
        stale.unlink()
    for name in meta.unmatched(inputs):
        _write_json(out_dir / 'files' / f'meta-{_path_hash(name)}.json', summary_of(
            name, MISSING_FILE, f'{name}: in the metadata, not among the inputs', meta='ok'))

    def options_of(path):
        own = values.get(path) or {}
        return {**options, 'meta': values.get(path), 'meta_kinds': meta_kinds,
                'plates': own.get(PLATES) or options.get('plates', 'auto')}

    keyed = [(p, file_key(p)[0]) for p in inputs]
    have = set()
    if resume:                  # done before: not died, not a copy, not an unreadable name
        for f in (out_dir / 'files').glob('*.json'):
            summary = json.loads(f.read_text())
            if summary['status'] not in (DIED, DUPLICATE) and \
                    not summary['file_key'].startswith(MISSING):
                have.add(summary['file_key'])
    first: dict = {}
    for path, key in keyed:            # the same content twice: analysed once, said twice
        if key in first:
            if not key.startswith(MISSING):
                _write_json(out_dir / 'files' / f'dup-{_path_hash(path)}.json', summary_of(
                    path, DUPLICATE, f'{path}: the same content as {first[key]}',
                    file_key=key))
        elif key not in have:
            first[key] = path
    paths = list(first.values())
    n_done = 0
    if progress:
        progress(None, 0, len(paths))

    def done(summary):
        nonlocal n_done
        n_done += 1
        if summary['status'] == DIED:        # recorded, and run again by --resume
            key = file_key(summary['source'])[0]
            _write_json(out_dir / 'files' / f'{key}.json', {**summary, 'file_key': key})
        if progress:
            progress(summary, n_done, len(paths))

    try:
        if paths and scheduler:
            _dask(paths, str(out_dir), options_of, scheduler, done)
        elif paths:
            _warm(paths)
            _local(paths, str(out_dir), options_of, workers or os.cpu_count() or 1, done)
    finally:
        table = write_file_table(out_dir)
    write_summary(out_dir, table, meta_kinds)
    return table


def _path_hash(path: str) -> str:
    return hashlib.sha256(path.encode()).hexdigest()[:12]


def write_file_table(out_dir: Path) -> list[dict]:
    """out/files.csv and files.parquet from every recording's summary; the summaries, by source."""
    import csv
    import pyarrow.parquet as pq
    rows = sorted((json.loads(f.read_text()) for f in (out_dir / 'files').glob('*.json')),
                  key=lambda s: s['source'])
    names = list(summary_of(''))
    with (out_dir / 'files.csv').open('w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=names, extrasaction='ignore')
        w.writeheader()
        w.writerows(rows)
    pq.write_table(table(rows, {k: _KIND[type(v)] for k, v in summary_of('').items()}),
                   out_dir / 'files.parquet')
    pq.write_table(table(runner_rows(rows), RUNNER_KINDS), out_dir / 'runner.parquet')
    return rows


def runner_rows(summaries) -> list[dict]:
    """Return the runner table: a row per recording, foot and runner pole (RUNNER_KINDS)."""
    out = []
    for s, plate in ((s, p) for s in summaries for p in s.get('by_plate', ())):
        for foot, m in sorted((plate.get('runner') or {}).items()):
            for k, p in enumerate((m or {}).get('poles', ()), start=1):
                out.append({'source': s['source'], 'plate': plate['plate'], 'foot': int(foot),
                            'pole': k,
                            **{n: p[n] for n in ('fn_hz', 'zeta', 'se_fn_hz', 'se_zeta',
                                                 'varies')},
                            'pole_source': p['source'], 'order': m['order'],
                            'overdamped': m['overdamped'], 'n_stances': m['n_stances'],
                            'nrmse_pct_median': m['nrmse_pct_median'],
                            'body_mass_kg': plate.get('body_mass_kg', float('nan'))})
    return out
