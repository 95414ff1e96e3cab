"""Ctrl-C taken between stances, not inside a fit.

A KeyboardInterrupt raised within a compiled solver or a MINPACK callback would surface as some
other error. Inside ``DeferredInterrupt()`` the first SIGINT only sets a flag, which ``check()``
(called after every fit and every row) turns into KeyboardInterrupt; a second SIGINT interrupts at
once.
"""
from __future__ import annotations

import signal
import threading

_requested = False


def check() -> None:
    """Raise KeyboardInterrupt if Ctrl-C was pressed since it was deferred."""
    global _requested
    if _requested:
        _requested = False
        raise KeyboardInterrupt


def _handler(signum, frame):
    global _requested
    if _requested:
        raise KeyboardInterrupt
    _requested = True


class DeferredInterrupt:
    """Defer Ctrl-C to the next check() while in this context (main thread only)."""

    def __enter__(self) -> DeferredInterrupt:
        global _requested
        _requested = False
        self._previous = None
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, _handler)
        return self

    def __exit__(self, *_) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
