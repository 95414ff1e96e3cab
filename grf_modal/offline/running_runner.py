"""A foot's runner model re-estimated as its stances come: the live decomposer's runner/modes.

After each stance of a foot, its runner model (grf_modal.fit.runner.estimate) is re-estimated
from the foot's last `window` stances -- after each of its first FIRST stances from the second
on (MIN_STANCES), then after every `every`-th, the estimate carried over between -- in a worker
process started with its node, so that the next stances' fits do not wait for it. A stance's
runner fields and mode2_pole are computed under its foot's estimate after the foot's previous
stance, and past the foot's FIRST-th (the estimates of many stances, made every `every`-th)
under the one after its stance `every` before it (waited for if it is not done yet: an
estimate made `every` strides, seconds, before it is needed is ready even on busy cores,
where one stride, and two, were not): what a stance is given depends on the stances before
it, never on timing.
"""
from __future__ import annotations

from collections import deque
from concurrent.futures import Future
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
import multiprocessing
import os
import signal
import threading
import time

import numpy as np

from grf_modal.fit import runner
from grf_modal.fit.fitting import FitResult
from grf_modal.offline.runners import runner_fields
from grf_modal.offline.runners import stance_body
from grf_modal.segment import Stance

FIRST = 10          # a foot's stances after each of which the model is re-estimated
MIN_STANCES = 2     # the first estimate: early, so that a foot's third stance has a mode2_pole


@dataclass(frozen=True)
class Estimate:
    """A foot's runner model after one of its stances (index); model None: too few stances."""

    foot: int
    index: int
    model: runner.RunnerModel | RunnerFailed | None


def _estimate(bodies, plate_modes_hz):
    return runner.estimate(bodies, plate_modes_hz=plate_modes_hz, min_stances=MIN_STANCES)


def _worker_start(parent: int) -> None:
    """Start a worker of the node of pid parent: Ctrl-C is the node's, the worker ends with it.

    Ctrl-C in a terminal (SIGINT to the process group) is ignored: the node stops the worker;
    a node killed outright (SIGKILL) leaves the worker reparented, which it sees within a
    second and exits (at once if the node died while the worker started).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch():
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(0)
    threading.Thread(target=watch, daemon=True).start()


def _warm() -> None:
    """Load the runner's kernels (compiled, or numba's JIT) with an estimate of three stances."""
    t = np.arange(100) / 500.0
    runner.estimate([runner.StanceBody(t, (1.0 + 0.1 * k) * np.sin(np.pi * t / t[-1])
                                       + 0.1 * np.sin(60.0 * np.pi * t), -1.0, np.pi / t[-1],
                                       float('nan')) for k in range(3)])


def _result(job):
    """Give a job's model (None: too few stances), or a RunnerFailed where the job failed."""
    try:
        return job.result()
    except Exception as exc:          # a broken worker: the node goes on without the runner
        return RunnerFailed(str(exc) or type(exc).__name__)


@dataclass(frozen=True)
class RunnerFailed:
    """An estimate that failed (its worker died): what the node logs and counts."""

    reason: str


class _Now:
    """An executor that runs each job at once (no worker process)."""

    def submit(self, fn, *args) -> Future:
        future: Future = Future()
        future.set_result(fn(*args))
        return future

    def shutdown(self, **_) -> None:
        pass


class RunningRunner:
    """Each foot's runner model as its stances come.

    window: the foot's last stances it is estimated from; every: re-estimated after every
    every-th stance past the first FIRST; worker: in a worker process (else at once, in this
    one); plate_modes_hz: a plate's known resonances (grf_modal.fit.runner.estimate).
    """

    def __init__(self, *, window: int = 60, every: int = 5, worker: bool = True,
                 plate_modes_hz: tuple[float, ...] = ()):
        self.window, self.every = window, every
        self.plate_modes_hz = tuple(plate_modes_hz)
        self._bodies: dict[int, deque] = {}
        self._count: dict[int, int] = {}
        self._after: dict[int, deque] = {}           # foot -> the jobs current after its last
        self.waited_s = 0.0          # `every` stances; how long the last fields() waited
        self._pending: deque = deque()               # (foot, index, job) in stance order
        self._worker = worker
        self._pool = None

    def start(self) -> None:
        """Start the worker now and load its kernels.

        So that the first estimate does not wait for them: a spawned worker imports and loads
        for 1-2 s, numba's JIT longer.
        """
        self._executor().submit(_warm)

    def model(self, foot: int) -> runner.RunnerModel | None:
        """Give the estimate the foot's next stance is given (waits; None: none yet).

        The foot's estimate after its last stance, from its FIRST-th on after its stance
        `every` before the next one; waited_s: how long it took.
        """
        jobs = self._after.get(foot, ())
        lag = self.every if self._count.get(foot, 0) >= FIRST else 1
        job = jobs[-lag] if len(jobs) >= lag else None
        start = time.monotonic()
        model = _result(job) if job is not None else None
        self.waited_s = time.monotonic() - start
        return None if isinstance(model, RunnerFailed) else model

    def fields(self, s: Stance, fit: FitResult | None) -> dict:
        """Give the stance's runner fields and mode2_pole under the estimate it is given."""
        return runner_fields(self.model(s.foot), s, fit)

    def add(self, s: Stance, fit: FitResult | None) -> None:
        """Take a published stance (in stance order): re-estimate its foot's model when due.

        Only complete stances with parameters count; every stance taken gets an Estimate
        (ready() gives it), the foot's current one where none was due.
        """
        if fit is None or fit.params is None or not s.complete:
            return
        bodies = self._bodies.setdefault(s.foot, deque(maxlen=self.window))
        bodies.append(stance_body(s, fit))
        n = self._count[s.foot] = self._count.get(s.foot, 0) + 1
        after = self._after.setdefault(s.foot, deque(maxlen=self.every))
        job = self._submit(list(bodies)) if n >= MIN_STANCES and (
            n <= FIRST or n % self.every == 0) else (after[-1] if after else None)
        self._pending.append((s.foot, s.index, job))
        after.append(job)

    def ready(self, wait: bool = False) -> list[Estimate]:
        """Give the estimates done since the last call, in stance order (wait: all of them)."""
        out = []
        while self._pending and (wait or self._pending[0][2] is None
                                 or self._pending[0][2].done()):
            foot, index, job = self._pending.popleft()
            out.append(Estimate(foot, index, _result(job) if job is not None else None))
        return out

    def close(self) -> None:
        """Stop the worker process (its unfinished estimates are dropped)."""
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def _submit(self, bodies) -> Future:
        """Submit an estimate; a worker that died is replaced (the job then fails at once)."""
        try:
            return self._executor().submit(_estimate, bodies, self.plate_modes_hz)
        except Exception as exc:           # BrokenProcessPool: the next job gets a new worker
            self.close()
            job: Future = Future()
            job.set_exception(exc)
            return job

    def _executor(self):
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                1, mp_context=multiprocessing.get_context('spawn'), initializer=_worker_start,
                initargs=(os.getpid(),)) \
                if self._worker else _Now()
        return self._pool
