"""The compiled search of the fit (grf_modal.fit.search_kernels, on grf_modal.fit.varpro),
loaded the fastest way available.

The ahead-of-time build (``_search_aot``, made by ``python -m grf_modal.fit.aot``, which
scripts/setup.sh runs) is a plain extension module: importing it costs no numba, where numba's
import, its LLVM start and the cached kernels take ~0.8 s of every process's start-up. It is
used when it was built from the current source (its SHA-256 is stored beside it); otherwise,
or when it does not load, numba compiles the search just in time (cached on disk after the
first run). The two give the same results (tested). Arrays passed to the ahead-of-time build
must be C-contiguous float64.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

SOURCES = ('varpro.py', 'search_kernels.py', 'search_space.py', 'terms.py', 'aot.py')
HERE = Path(__file__).resolve().parent
AOT_HASH = HERE / '_search_aot.sha256'     # the source the ahead-of-time build was made from


def source_hash() -> str:
    """SHA-256 of the search's source (SOURCES: its kernels, their constants, the build's entry
    points)."""
    h = hashlib.sha256()
    for name in SOURCES:
        h.update((HERE / name).read_bytes())
    return h.hexdigest()


def _load():
    """(the kernels module, 'aot' or 'jit')."""
    try:
        if AOT_HASH.read_text().strip() == source_hash():
            from grf_modal.fit import _search_aot
            return _search_aot, 'aot'
    except (OSError, ImportError):
        pass
    from grf_modal.fit import search_kernels
    return search_kernels, 'jit'


_kernels, SOURCE = _load()
stagewise = _kernels.stagewise
free_fit = _kernels.free_fit
refit = _kernels.refit
