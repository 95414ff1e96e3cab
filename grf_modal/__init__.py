"""grf_modal: modal decomposition of running vertical ground reaction forces (Zanetti 2021)."""
from __future__ import annotations


def __getattr__(name: str):
    """__version__, looked up when asked for: importlib.metadata costs every process ~40 ms
    of start-up, and only a version query needs it."""
    if name != '__version__':
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version
    try:
        return version('grf_modal')
    except PackageNotFoundError:  # running from a source tree without an install
        return '0.0.0'
