"""Exceptions of grf_modal, one class per concern (the core raises, nodes and CLI report)."""
from __future__ import annotations

import traceback


class GrfModalError(Exception):
    """Base class of every grf_modal error."""


class ConfigError(GrfModalError, ValueError):
    """An invalid parameter value; the message names the parameter and the rule."""


class DataError(GrfModalError, ValueError):
    """A recording that cannot be read or interpreted (missing column, unknown units, ...)."""


class UnloadedError(DataError):
    """A plate that carries no load at all (nothing to tell its sign from)."""


class BagError(GrfModalError):
    """A bag that cannot be opened, written or repaired."""


class CodecError(GrfModalError, ValueError):
    """A Float64MultiArray whose layout does not match the expected one."""


def stopped_by(where: str, exc: BaseException) -> str:
    """Return why a thread stopped: 'stopped by an error <where>: <type>: <exc>' + traceback."""
    return (f'stopped by an error {where}: {type(exc).__name__}: {exc}\n'
            f'{"".join(traceback.format_tb(exc.__traceback__))}')
