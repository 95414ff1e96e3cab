"""A process's start-up objects, kept out of the garbage collector."""
from __future__ import annotations

import gc


def freeze() -> None:
    """Collect what start-up left, then freeze the rest out of every later full collection.

    Numba's JIT leaves ~120 000 objects, whose full collection took 20-40 ms (~4 ms with the
    ahead-of-time build: bench/gc_pause.py). Frozen before a fork, they are neither scanned
    nor copied by the children's collections.
    """
    gc.collect()
    gc.freeze()
