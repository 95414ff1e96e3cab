"""The compiled search of the fit, loaded the fastest way available.

The search is grf_modal.fit.search_kernels, on grf_modal.fit.varpro; the runner model's inner
loops, grf_modal.fit.shared_kernels, come with it (``runner_kernels``). The ahead-of-time build
(``_search_aot``, made by ``python -m grf_modal.fit.aot``: scripts/setup.sh and a pip install
where numba and a C compiler exist) is a plain extension module: importing it costs no numba,
where numba's import, its LLVM start and the cached kernels take ~0.8 s of every process's
start-up. It is used when it was built from the current source on this CPU (the source's
SHA-256 and the CPU's signature are stored beside it); otherwise, or when it does not load,
numba compiles the search just in time (cached on disk after the first run). The two give the
same results (tested). Arrays passed to the ahead-of-time build must be C-contiguous float64.
Each entry point's results come back named (Stagewise, FreeFitOut, Refit); their order is the
kernels' and grf_modal.fit.aot's signatures'.
"""
from __future__ import annotations

import hashlib
from pathlib import Path
import platform
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

SOURCES = ('varpro.py', 'search_kernels.py', 'search_space.py', 'terms.py', 'aot.py',
           'shared_kernels.py')
HERE = Path(__file__).resolve().parent
AOT_HASH = HERE / '_search_aot.sha256'     # the source the ahead-of-time build was made from


def source_hash() -> str:
    """Give the SHA-256 of the search's source.

    SOURCES: its kernels, their constants, the build's entry points.
    """
    h = hashlib.sha256()
    for name in SOURCES:
        h.update((HERE / name).read_bytes())
    return h.hexdigest()


def cpu_signature() -> str:
    """Give a digest of what the build's instructions depend on: the CPU's model and flags.

    The ahead-of-time build targets the CPU it was made on (as numba's JIT does): a wheel
    carried to another CPU must not load it.
    """
    try:
        lines = Path('/proc/cpuinfo').read_text().splitlines()
    except OSError:
        lines = [platform.machine(), platform.processor()]
    keys = dict.fromkeys(x for x in lines if x.startswith(('model name', 'flags', 'Features',
                                                          'CPU part', 'vendor_id')))
    return hashlib.sha256('\n'.join(keys or lines).encode()).hexdigest()[:16]


def build_stamp() -> str:
    """Give what AOT_HASH holds for a build of the current source on this CPU."""
    return f'{source_hash()}\ncpu {cpu_signature()}\n'


def _load():
    """Give (the search's kernels, the runner's kernels, 'aot' or 'jit')."""
    try:
        if AOT_HASH.read_text() == build_stamp():
            from grf_modal.fit import _search_aot
            return _search_aot, _search_aot, 'aot'
    except (OSError, ImportError):
        pass
    from grf_modal.fit import search_kernels
    from grf_modal.fit import shared_kernels
    return search_kernels, shared_kernels, 'jit'


class Stagewise(NamedTuple):
    """What the stagewise kernel returns (params: the 12-vector of Eq. 126)."""

    params: NDArray[np.float64]
    nfev: int
    ok: bool


class FreeFitOut(NamedTuple):
    """What the free fit kernel returns: the stagewise fit, then the free joint fit.

    theta: a1 w1 a2 w2 a3; params: the 12-vector; rss in N^2; others: up to two materially
    different runs, rows of theta, best first.
    """

    stage: NDArray[np.float64]
    stage_ok: bool
    stage_nfev: int
    theta: NDArray[np.float64]
    params: NDArray[np.float64]
    rss: float
    others: NDArray[np.float64]
    ok: bool
    ambiguous: bool
    nfev: int


class Refit(NamedTuple):
    """What the refit kernel returns: the three-mode fit, then the two-mode one.

    The three-mode fit is with the prior, else the free one; the two-mode fit (NaN without
    two_modes) comes with its residual sum of squares (N^2).
    """

    three: NDArray[np.float64]
    ok3: bool
    two: NDArray[np.float64]
    rss2: float
    ok2: bool
    nfev: int


_kernels, runner_kernels, SOURCE = _load()


def stagewise(t, dt, f, i0: int, max_nfev: int) -> Stagewise:
    """Fit a stance the thesis' stagewise way (grf_modal.fit.search_kernels.stagewise)."""
    return Stagewise(*_kernels.stagewise(t, dt, f, i0, max_nfev))


def free_fit(t, dt, f, i0: int, max_nfev: int, probe_nfev: int) -> FreeFitOut:
    """Fit a stance stagewise, then free and joint (grf_modal.fit.search_kernels.free_fit)."""
    return FreeFitOut(*_kernels.free_fit(t, dt, f, i0, max_nfev, probe_nfev))


def refit(t, dt, f, stage, free_theta, free_params, others, mu, w, with_prior: bool,
          two_modes: bool, max_nfev: int, probe_nfev: int) -> Refit:
    """Fit a stance again, with a prior and/or two modes (search_kernels.refit)."""
    return Refit(*_kernels.refit(t, dt, f, stage, free_theta, free_params, others, mu, w,
                                 with_prior, two_modes, max_nfev, probe_nfev))
