"""Offline analysis of a recording of any length, stance by stance as it is read.

The online segmenter is fed block by block and each stance fitted as it completes (optionally over
several processes, with results identical to serial), by default in two passes: free fits, then
every stance again with a prior toward its foot's consensus (grf_modal.fit.consensus). Memory is
bounded whatever the length.
"""
from __future__ import annotations

from collections import Counter
from collections import deque
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from dataclasses import field
from dataclasses import replace
from multiprocessing import get_context
import os
import signal
from typing import Iterator

from grf_modal import heap
from grf_modal.errors import GrfModalError
from grf_modal.offline import interrupt
from grf_modal.fit.consensus import PRIOR_MODES
from grf_modal.fit.consensus import RunningConsensus
from grf_modal.fit.consensus import TrialConsensus
from grf_modal.fit.fitting import fit_stance
from grf_modal.fit.fitting import FitResult
from grf_modal.fit.status import PRIOR_BUDGET_PCT
from grf_modal.fit.fitting import warm_up
from grf_modal.io.recording import Block
from grf_modal.io.recording import Recording
from grf_modal.offline.rows import fit_row
from grf_modal.offline.runners import TrialRunner
from grf_modal.offline.spool import Spool
from grf_modal.segment import SegmenterConfig
from grf_modal.segment import Stance
from grf_modal.segment import StanceSegmenter


@dataclass(frozen=True)
class StanceFit:
    stance: Stance
    fit: FitResult | None      # None for a partial stance (not fitted as if whole)
    fitted_row: dict | None = field(default=None, repr=False, compare=False)  # by the fitter
    runner: dict | None = field(default=None, repr=False, compare=False)   # its runner fields

    def row(self) -> dict:
        """Return the stance's named values (grf_modal.offline.rows.fit_row)."""
        row = self.fitted_row if self.fitted_row is not None else fit_row(self.stance, self.fit)
        return {**row, **self.runner} if self.runner else row


CHUNK = 4              # stances per task sent to a worker process
IN_FLIGHT = 4          # tasks queued per worker: bounds the stances held in memory


def stances_of(blocks, segmenter: StanceSegmenter) -> Iterator[Stance]:
    """Yield the stances of a stream of Blocks as the segmenter completes them, then flush."""
    for b in blocks:
        yield from segmenter.feed(b.t, b.fz)
    yield from segmenter.flush()


def _fit_chunk(jobs):
    """Fit a chunk of jobs, making each row in the worker.

    (FitResult, its row or None) of (stance, fit_stance options, row wanted) jobs; None for a
    None job. The row is made here, in the worker, not in the process that writes it.
    """
    out = []
    for job in jobs:
        if job is None:
            out.append(None)
            continue
        stance, options, with_row = job
        fit = fit_stance(stance.t, stance.fz, **options)
        out.append((fit, fit_row(stance, fit) if with_row else None))
    return out


def _ignore_sigint():
    """Worker processes leave Ctrl-C to the main one, which closes the output validly."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _in_order(items, job, pool, workers: int) -> Iterator[tuple]:
    """Yield each item with its fit and row, in the order of items.

    (item, job(item)'s (fit, row) or None) in the order of items, fitted in the pool's
    processes (here when pool is None; workers is its size) with a bounded queue (items are
    consumed as the fits keep up, never all at once).
    """
    if pool is None:
        for item in items:
            args = job(item)
            yield item, _fit_chunk([args])[0]
        return
    pending: deque = deque()
    chunk: list = []

    def submit():
        jobs = [job(x) for x in chunk]
        pending.append((list(chunk), pool.submit(_fit_chunk, jobs)))
        chunk.clear()

    for item in items:
        chunk.append(item)
        if len(chunk) == CHUNK:
            submit()
        while len(pending) > IN_FLIGHT * workers:
            done, future = pending.popleft()
            yield from zip(done, future.result())
    if chunk:
        submit()
    while pending:
        done, future = pending.popleft()
        yield from zip(done, future.result())


@contextmanager
def _pool(workers: int):
    """Return a pool of forked processes that inherit the compiled kernels, or None.

    None for one worker, else a pool of forked processes that inherit the compiled fit kernels,
    loaded here first (each process would otherwise load them: ~0.4 s apiece).
    """
    if workers <= 1:
        yield None
        return
    warm_up()
    heap.freeze()
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context('fork'),
                             initializer=_ignore_sigint) as pool:
        yield pool


def _running_fits(stances, budget_pct: float, method: str, modes: str):
    """Yield each stance with its final fit under the live decomposer's running consensus.

    (stance, its fit or None) with the live decomposer's running consensus, each once it is
    final (its revisions made: it has left its foot's window), in stance order.
    """
    consensus = RunningConsensus(budget_pct=budget_pct)
    waiting: dict[int, list] = {}            # id(stance) -> [stance, fit], in stance order
    for s in stances:
        waiting[id(s)] = [s, None]
        if s.complete:
            fit, revised = consensus.fit(s.t, s.fz, s.foot, key=s, method=method, modes=modes)
            waiting[id(s)][1] = fit
            for stance, refit in revised:
                waiting[id(stance)][1] = refit
        open_ = {id(k) for k in consensus.revisable}
        while waiting and next(iter(waiting)) not in open_:
            yield tuple(waiting.pop(next(iter(waiting))))
    yield from map(tuple, waiting.values())


def analyse_stream(blocks, *, config: SegmenterConfig | None = None, method: str = 'joint',
                   workers: int = 1, progress=None, prior: str = 'trial',
                   prior_budget_pct: float = PRIOR_BUDGET_PCT, modes: str = 'auto',
                   segmenter: StanceSegmenter | None = None, profile: dict | None = None,
                   on_priors=None, runner: TrialRunner | None = None) -> Iterator[StanceFit]:
    """Yield the StanceFits of a stream of Blocks in stance order, as they are fitted.

    StanceFits of a stream of Blocks, in stance order, as they are fitted: memory does not grow
    with the recording. Partial stances come unfitted.

    prior: 'trial' (default) free fits, then each stance again with a prior toward its foot's
    consensus (the stances wait in a spool in between: beyond the first 2048, on disk);
    'running' the live decomposer's running consensus (the same fits it gives); 'none' the
    free fit; profile (foot -> Prior, grf_modal.fit.profile) one pass with those priors instead
    (prior is then not used). on_priors(foot -> Prior) is called with the trial's consensus
    once the first pass is done. modes: 'auto' (with or without the overdamped mode, by BIC)
    or '3'. workers > 1 fits in that many processes (0: one per core), with results identical
    to one. progress(found, fitted, total) is called as fits end (total: the fits to make, once
    known, else None).
    """
    if prior not in PRIOR_MODES:
        raise ValueError(f"prior must be one of {', '.join(PRIOR_MODES)}, got {prior!r}")
    workers = workers or os.cpu_count() or 1
    seg = segmenter or StanceSegmenter(config or SegmenterConfig())
    runner = runner or TrialRunner(on=False)
    stances = stances_of(blocks, seg)
    count = Counter()

    def report(total=None):
        interrupt.check()               # a deferred Ctrl-C, taken between fits
        if progress:
            progress(count['found'], count['fitted'], total)

    def found(items):
        for s in items:
            count['found'] += 1
            yield s

    def job(second_pass: bool = False, **options):
        """Make the fit job of an item: a stance, or (stance, FreeFit or None) with its prior."""
        def make(item):
            s, free = item if second_pass else (item, None)
            if not s.complete:
                return None
            extra = {'prior': priors.get(s.foot), 'free': free} if second_pass else {}
            return (s, {'method': method, 'modes': modes, **options, **extra},
                    not options.get('free_only', False))
        return make

    def fitted(s, result) -> StanceFit:
        count['fitted'] += result is not None
        return StanceFit(s, *(result or (None, None)))
    priors: dict = {}
    if prior == 'running':
        for s, fit in _running_fits(found(stances), prior_budget_pct, method, modes):
            count['fitted'] += fit is not None
            report()
            runner.add(s, fit)
            yield StanceFit(s, fit)
        runner.estimate()
        return
    with _pool(workers) as pool:
        if profile is not None or prior == 'none' or method != 'joint':     # one pass
            priors = profile or {}
            items = ((s, None) for s in found(stances))
            for (s, _), result in _in_order(items, job(second_pass=True), pool, workers):
                done = fitted(s, result)
                report()
                runner.add(s, done.fit)
                yield done
            runner.estimate(pool)
            return
        trial = TrialConsensus()
        with Spool() as spool:     # each stance and its free fit, waiting for the second pass
            failed = _first_pass(_in_order(found(stances), job(free_only=True), pool, workers),
                                 fitted, report, trial, runner, spool)
            priors = trial.priors(prior_budget_pct)
            runner.estimate(pool)      # the feet at once, in the pool's processes
            if on_priors is not None:
                on_priors(priors)
            total = 2 * count['fitted']
            second = job(second_pass=True)
            items = iter(spool)
            if runner.remove_instrument:      # the instrument's part removed, fitted free
                priors = {}
                items = ((runner.without_instrument(s), None) for s, _ in spool)
            for (s, _), result in _in_order(items, second, pool, workers):
                done = fitted(s, result)
                report(total)
                yield replace(done, runner=runner.row(s, done.fit)) if runner.on else done
        if failed is not None:
            raise failed


def _first_pass(results, fitted, report, trial: TrialConsensus, runner: TrialRunner, spool):
    """Take the first pass's free fits into the trial's consensus, the runner and the spool.

    Give the error of a recording that fails half-way (its stances so far go on to the second
    pass), else None.
    """
    try:
        for s, result in results:
            fit = fitted(s, result).fit
            trial.add(s.foot, fit)
            runner.add(s, fit)
            spool.append((s, fit.free_fit if fit is not None else None))
            report()
    except (GrfModalError, OSError) as exc:
        return exc
    return None


def analyse(rec: Recording, **options) -> list[StanceFit]:
    """analyse_stream of a whole recording, as a list."""
    return list(analyse_stream([Block(rec.t, rec.fz)], **options))
