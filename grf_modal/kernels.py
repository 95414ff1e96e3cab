"""The compiled kernels of the fit (grf_modal.varpro), loaded the fastest way available.

The ahead-of-time build (``_varpro_aot``, made by ``python -m grf_modal.aot``, which
scripts/setup.sh runs) is a plain extension module: importing it costs no numba, where numba's
import, its LLVM start and the cached kernels take ~0.8 s of every process's start-up. It is
used when it was built from the current varpro.py (the source's SHA-256 is stored beside it);
otherwise, or when it does not load, numba compiles varpro just in time (cached on disk after
the first run). The two give the same results (tested). Arrays passed to the ahead-of-time
build must be C-contiguous float64 (int64 for a screen's kinds and counts).
"""
from __future__ import annotations

import hashlib
from pathlib import Path

from grf_modal.terms import CONST  # noqa: F401 (re-exported: the term kinds of a screen)
from grf_modal.terms import EXP  # noqa: F401
from grf_modal.terms import OSC  # noqa: F401

HERE = Path(__file__).resolve().parent
AOT_HASH = HERE / '_varpro_aot.sha256'     # the varpro.py the ahead-of-time build was made from


def source_hash() -> str:
    """SHA-256 of the kernels' source: varpro.py, the term kinds it uses, the build's entry
    points."""
    h = hashlib.sha256()
    for name in ('varpro.py', 'terms.py', 'aot.py'):
        h.update((HERE / name).read_bytes())
    return h.hexdigest()


def _load():
    """(the kernels module, 'aot' or 'jit')."""
    try:
        if AOT_HASH.read_text().strip() == source_hash():
            from grf_modal import _varpro_aot
            return _varpro_aot, 'aot'
    except (OSError, ImportError):
        pass
    from grf_modal import varpro
    return varpro, 'jit'


_kernels, SOURCE = _load()
levenberg_marquardt = _kernels.levenberg_marquardt
multistart = _kernels.multistart
screen = _kernels.screen
residual_jacobian = _kernels.residual_jacobian
