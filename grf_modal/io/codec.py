"""Self-describing Float64MultiArray layouts, encoded and decoded here only.

A layout is a list of (label, size) pairs; the message's layout.dim[i] has label = field name,
size = number of values, stride = offset of the field in data (so a reader needs no table).
Stamps are float seconds; see the README for every layout.
"""
from __future__ import annotations

import numpy as np

from grf_modal.errors import CodecError
from grf_modal.fit_status import STATUSES
from grf_modal.modal_model import FEATURE_NAMES
from grf_modal.modal_model import PARAM_NAMES
from grf_modal.uncertainty import SE_NAMES

WINDOW_HEAD = ('stream', 'index', 'touchdown_s', 'liftoff_s', 'rate_hz', 'offset_N', 'flags',
               'foot', 'flight_noise_N')
WINDOW_ARRAYS = ('t_s', 'fz_N')
MODES_FIELDS = ('index', 'touchdown_s', 'liftoff_s', *PARAM_NAMES, 'nrmse_pct', 'rmse_N',
                'fit_ms', 'status', 'iterations', 'flags', 'foot', *FEATURE_NAMES, *SE_NAMES,
                'ambiguous', 'prior', 'modes_used', 'bic_margin')
COMPARISON_FIELDS = ('index', 'touchdown_s', 'lpm_nrmse_pct', 'modal_nrmse_pct')


def encode(fields: dict) -> tuple[list[tuple[str, int, int]], list[float]]:
    """(dims as (label, size, offset), flat data) of an ordered mapping label -> value(s)."""
    dims, data = [], []
    for label, value in fields.items():
        arr = np.atleast_1d(np.asarray(value, dtype=float))
        dims.append((label, int(arr.size), len(data)))
        data.extend(arr.tolist())
    return dims, data


def decode(dims, data, expected: tuple[str, ...]) -> dict:
    """label -> value (float, or ndarray for sized fields) checked against expected labels."""
    labels = [d[0] for d in dims]
    if tuple(labels) != tuple(expected):
        raise CodecError(f'layout labels {labels} do not match {list(expected)}')
    data = np.asarray(data, dtype=float)
    out = {}
    for label, size, offset in dims:
        if offset < 0 or offset + size > data.size:
            raise CodecError(f'field {label!r} [{offset}:{offset + size}] is outside the '
                             f'data of length {data.size}')
        chunk = data[offset:offset + size]
        out[label] = chunk.copy() if label in WINDOW_ARRAYS else (
            float(chunk[0]) if size == 1 else chunk.copy())
    return out


def window_fields(stance, stream: int = 0) -> dict:
    """stance/window fields; stream identifies the segmenter run (an integer < 2**53)."""
    return {'stream': stream, 'index': stance.index, 'touchdown_s': stance.touchdown_s,
            'liftoff_s': stance.liftoff_s, 'rate_hz': stance.rate_hz,
            'offset_N': stance.offset_N, 'flags': stance.flags, 'foot': stance.foot,
            'flight_noise_N': stance.flight_noise_N, 't_s': stance.t,
            'fz_N': stance.fz}


def decode_window(dims, data) -> dict:
    out = decode(dims, data, WINDOW_HEAD + WINDOW_ARRAYS)
    if out['t_s'].size != out['fz_N'].size:
        raise CodecError(f"t_s has {out['t_s'].size} values but fz_N {out['fz_N'].size}")
    return out


def status_code(status: str) -> int:
    return STATUSES.index(status)


def status_name(code: float) -> str:
    i = int(code)
    return STATUSES[i] if 0 <= i < len(STATUSES) else f'unknown({i})'


def modes_fields(index, touchdown_s, liftoff_s, flags, fit, feats: dict | None,
                 foot: int = 0) -> dict:
    """stance/modes fields from a FitResult (NaN parameters when the fit failed)."""
    params = fit.params.as_array() if fit.params is not None else np.full(12, np.nan)
    out = {'index': index, 'touchdown_s': touchdown_s, 'liftoff_s': liftoff_s}
    out.update(zip(PARAM_NAMES, params.tolist()))
    out.update({'nrmse_pct': fit.nrmse_pct, 'rmse_N': fit.rmse_N,
                'fit_ms': 1e3 * fit.wall_time_s, 'status': status_code(fit.status),
                'iterations': fit.iterations, 'flags': flags, 'foot': foot})
    feats = feats or {}
    out.update({name: feats.get(name, float('nan')) for name in FEATURE_NAMES})
    out.update({name: fit.se.get(name, float('nan')) for name in SE_NAMES})
    out.update({'ambiguous': float(fit.ambiguous), 'prior': float(fit.prior),
                'modes_used': float(fit.modes_used), 'bic_margin': fit.bic_margin})
    return out
