"""grf_modal: modal decomposition of running vertical ground reaction forces (Zanetti 2021).

The Python API (imported when first used, so that ``import grf_modal`` costs every process
nothing): ``read(path)`` a recording, ``analyse(path)`` a table of its stances (pandas),
``fit_stance(t, f)`` one stance, ``identify(params)`` the two-mass body behind its modes,
``study(paths, meta=...)`` a study's stance and summary tables (as ``grf-modal batch``).
"""
from __future__ import annotations

_API = {'read': 'grf_modal.api', 'analyse': 'grf_modal.api', 'study': 'grf_modal.api',
        'fit_stance': 'grf_modal.fit.fitting', 'identify': 'grf_modal.model.identification'}
__all__ = sorted(_API)


def __getattr__(name: str):
    """Look up the API's functions and __version__ when first asked for.

    importlib.metadata costs every process ~40 ms of start-up, and only a version query
    needs it.
    """
    if name in _API:
        from importlib import import_module
        return getattr(import_module(_API[name]), name)
    if name != '__version__':
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version
    try:
        return version('grf_modal')
    except PackageNotFoundError:  # running from a source tree without an install
        return '0.0.0'


def __dir__():
    """List the module's names with the API's, which load lazily."""
    return sorted([*globals(), *_API, '__version__'])
