"""Fit an LPM's free parameters to a target GRF.

Fitting an LPM's free parameters to a target GRF (the thesis' pattern-search step, done with
bounded least squares on log-parameters: every LPM parameter here is positive).
"""
from __future__ import annotations

from dataclasses import dataclass
import time
from typing import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from grf_modal.model.modal_model import nrmse_pct


@dataclass(frozen=True)
class LpmFit:
    """Best parameters (name -> value), the NRMSE (%) against the target, and the cost."""

    params: dict[str, float]
    nrmse_pct: float
    start_nrmse_pct: float
    evaluations: int
    wall_time_s: float
    success: bool


def model_grf(build, values, names, t):
    """GRF of the model built from values at t, zero after its liftoff (ground pushes only)."""
    model = build(**dict(zip(names, values)))
    f = model.grf(t)
    loaded = np.flatnonzero(f > 0.1 * np.max(f)) if np.max(f) > 0 else np.array([], int)
    if loaded.size:
        off = np.flatnonzero(f[loaded[0]:] <= 0.0)
        if off.size:
            f = f.copy()
            f[loaded[0] + off[0]:] = 0.0
    return np.maximum(f, 0.0)


def fit_lpm(build: Callable[..., object], start: dict[str, float], t: NDArray[np.float64],
            target: NDArray[np.float64], *, spread: float = 20.0, max_nfev: int = 400) -> LpmFit:
    """Fit the parameters named in ``start`` (all > 0) so build(**params).grf(t) matches target.

    Parameters
    ----------
    build : callable returning a model with ``grf(t)`` from keyword parameters.
    start : initial values; each may move within [start / spread, start * spread].
    t, target : times (s from touchdown) and GRF (N) to match.
    """
    begin = time.perf_counter()
    names = list(start)
    x0 = np.log(np.array([start[n] for n in names], dtype=float))
    if not np.all(np.isfinite(x0)):
        raise ValueError(f'every start value must be > 0, got {start}')
    target = np.asarray(target, dtype=float)

    def residual(logx):
        try:
            return model_grf(build, np.exp(logx), names, t) - target
        except (ValueError, np.linalg.LinAlgError):
            return np.full(target.shape, 1e6)

    r0 = residual(x0)
    sol = least_squares(residual, x0, bounds=(x0 - np.log(spread), x0 + np.log(spread)),
                        x_scale=1.0, diff_step=1e-6, max_nfev=max_nfev, method='trf')
    best = np.exp(sol.x)
    return LpmFit(params=dict(zip(names, best.tolist())),
                  nrmse_pct=nrmse_pct(target, target + sol.fun),
                  start_nrmse_pct=nrmse_pct(target, target + r0),
                  evaluations=int(sol.nfev), wall_time_s=time.perf_counter() - begin,
                  success=bool(sol.status > 0))
