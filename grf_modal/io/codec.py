"""Self-describing Float64MultiArray layouts, encoded and decoded here only.

A layout is a list of (label, size) pairs; the message's layout.dim[i] has label = field name,
size = number of values, stride = offset of the field in data (so a reader needs no table).
Decoding goes by label: a field a layout lacks (a message of an earlier version) reads NaN
unless it is required, a field it adds is ignored (``unknown_labels`` names them), so bags
recorded before an upgrade stay readable. Stamps are float seconds; the layouts' fields are
declared in grf_modal.io.schema (docs/messages.md lists them).
"""
from __future__ import annotations

import numpy as np

from grf_modal.errors import CodecError
from grf_modal.fit.status import STATUSES
from grf_modal.io.schema import MODES
from grf_modal.io.schema import MODES_FIELDS
from grf_modal.io.schema import MODES_REQUIRED
from grf_modal.io.schema import RUNNER_MODES_FIELDS
from grf_modal.io.schema import RUNNER_MODES_REQUIRED
from grf_modal.io.schema import WINDOW_ARRAYS
from grf_modal.io.schema import WINDOW_HEAD
from grf_modal.segment import Stance


def encode(fields: dict) -> tuple[list[tuple[str, int, int]], list[float]]:
    """(dims as (label, size, offset), flat data) of an ordered mapping label -> value(s)."""
    dims, data = [], []
    for label, value in fields.items():
        arr = np.atleast_1d(np.asarray(value, dtype=float))
        dims.append((label, int(arr.size), len(data)))
        data.extend(arr.tolist())
    return dims, data


def unknown_labels(dims, expected: tuple[str, ...]) -> list[str]:
    """Return the labels of a layout that expected does not name (a later version's fields)."""
    known = set(expected)
    return [d[0] for d in dims if d[0] not in known]


def decode(dims, data, expected: tuple[str, ...], required: tuple[str, ...] | None = None
           ) -> dict:
    """Decode a message's fields by label.

    label -> value (float, or ndarray for sized fields) of every expected label, by label: a
    label the layout lacks reads NaN, one it adds is ignored. CodecError for a duplicate label,
    a field outside the data or a missing required label (default: every expected one).
    """
    labels = [d[0] for d in dims]
    if len(set(labels)) != len(labels):
        raise CodecError(f'layout labels {labels} repeat a label')
    missing = [x for x in (expected if required is None else required) if x not in labels]
    if missing:
        raise CodecError(f'layout labels {labels} do not match {list(expected)}: missing '
                         f'{missing}')
    data = np.asarray(data, dtype=float)
    out = dict.fromkeys(expected, float('nan'))
    wanted = set(expected)
    for label, size, offset in dims:
        if label not in wanted:
            continue
        if offset < 0 or offset + size > data.size:
            raise CodecError(f'field {label!r} [{offset}:{offset + size}] is outside the '
                             f'data of length {data.size}')
        chunk = data[offset:offset + size]
        out[label] = chunk.copy() if label in WINDOW_ARRAYS else (
            float(chunk[0]) if size == 1 else chunk.copy())
    return out


def window_fields(stance, stream: int | None = None) -> dict:
    """Return the stance/window fields of a Stance.

    stance/window fields (grf_modal.io.schema.WINDOW) of a Stance; stream identifies the
    segmenter run (an integer < 2**53; default the stance's own).
    """
    out = {name: getattr(stance, name) for name in WINDOW_HEAD}
    if stream is not None:
        out['stream'] = stream
    return {**out, 't_s': stance.t, 'fz_N': stance.fz}


def decode_window(dims, data) -> Stance:
    """Decode the Stance a stance/window message carries (CodecError if it is malformed)."""
    out = decode(dims, data, WINDOW_HEAD + WINDOW_ARRAYS)
    if out['t_s'].size != out['fz_N'].size:
        raise CodecError(f"t_s has {out['t_s'].size} values but fz_N {out['fz_N'].size}")
    if out['t_s'].size == 0:
        raise CodecError('a window without samples')
    return Stance(index=int(out['index']), t=out['t_s'], fz=out['fz_N'],
                  offset_N=out['offset_N'], rate_hz=out['rate_hz'], flags=int(out['flags']),
                  touchdown_s=out['touchdown_s'], liftoff_s=out['liftoff_s'],
                  flight_noise_N=out['flight_noise_N'], foot=int(out['foot']),
                  stream=int(out['stream']))


def status_name(code: float) -> str:
    i = int(code)
    return STATUSES[i] if 0 <= i < len(STATUSES) else f'unknown({i})'


def decode_modes(dims, data) -> dict:
    """Decode a stance/modes message by label.

    label -> value of a stance/modes message (every MODES_FIELDS label; NaN where an earlier
    version's layout lacks it); CodecError if it is malformed.
    """
    return decode(dims, data, MODES_FIELDS, MODES_REQUIRED)


def modes_fields(row: dict) -> dict:
    """Return the stance/modes fields of a stance's row, as wire values.

    stance/modes fields of a stance's row (grf_modal.offline.rows.fit_row): every
    grf_modal.io.schema.MODES field, as its wire value (NaN features when the fit has no
    parameters).
    """
    return {f.name: f.to_wire(row[f.name]) if f.name in row else float('nan') for f in MODES}


def runner_modes_fields(foot: int, index: int, model) -> dict:
    """Return the runner/modes fields of a foot's runner model after stance index.

    model: a grf_modal.fit.runner.RunnerModel, or None (order 0, every pole NaN).
    """
    out = {name: float('nan') for name in RUNNER_MODES_FIELDS}
    out.update(foot=float(foot), index=float(index), order=0.0, n_stances=0.0)
    if model is None:
        return out
    out.update(order=float(model.order), n_stances=float(model.n_stances))
    for k, p in enumerate(model.poles, start=1):
        out.update({f'fn{k}_hz': p.fn_hz, f'zeta{k}': p.zeta, f'se_fn{k}_hz': p.se_fn_hz,
                    f'se_zeta{k}': p.se_zeta, f'varies{k}': float(p.varies)})
    return out


def decode_runner_modes(dims, data) -> dict:
    """Decode a runner/modes message by label (CodecError if it is malformed)."""
    return decode(dims, data, RUNNER_MODES_FIELDS, RUNNER_MODES_REQUIRED)
