"""grf_modal: modal decomposition of running vertical ground reaction forces (Zanetti 2021)."""
from __future__ import annotations

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version

try:
    __version__ = version('grf_modal')
except PackageNotFoundError:  # running from a source tree without an install
    __version__ = '0.0.0'
