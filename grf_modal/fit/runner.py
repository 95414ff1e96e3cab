"""The runner model: the vertical modes that all stances of a foot share.

Experimental modal analysis estimates a structure's global poles from many records; here the
records are a foot's stances. Each stance i (t from its window's first sample, s) is

    f_i(t) = sum_k e^{a_k t} (A_ik sin w_k t + B_ik cos w_k t) + C_i e^{a_od,i t} + D_i

where pole 1 (the body's slow mode, which follows the contact time) and the overdamped rate
vary from stance to stance (started from each stance's thesis fit, Eq. 126, and refitted), and
the poles k = 2..order are shared by every stance of the foot, their amplitudes free per
stance. The numerics are grf_modal.fit.shared_poles'.

The estimate:

1. each stance's body part (its own pole 1, overdamped mode and offset, amplitudes by least
   squares) is refitted alone and removed; what is left holds the shared components;
2. a least-squares complex exponential (LSCE) over all stances at once -- one linear
   prediction shared by every record, stacked -- gives candidate poles at each model order;
   the poles that recur across orders (a stabilization diagram) join a grid of candidates;
3. poles are added one at a time, the candidate that lowers the trial's residual most, each
   set polished by Levenberg-Marquardt on the shared poles (variable projection: amplitudes
   linear) in turn with each stance's pole 1, while the trial's BIC falls (n ln(RSS/n) + k ln n
   over all samples of all stances, k counting every amplitude of every stance) and no
   polished pole sits at a bound;
4. whether pole 1 varies per stance, and whether the overdamped term stays, are decided by the
   same BIC;
5. the chosen model is polished jointly -- Levenberg-Marquardt on the shared poles with every
   stance's own pole 1 and overdamped rate profiled out, the step through a Schur complement,
   as bundle adjustment does -- where the alternation of step 3 stops short of the optimum
   (left there, it biased the poles by several standard errors);
   standard errors of the shared poles are cluster-robust at that optimum (a sandwich over
   stances of each stance's profile score: the stance-to-stance variation of the residual
   enters, not only the noise within a stance, and each stance's own parameters are profiled
   out);
6. a pole at one f_n under both feet (within 2 standard errors, or SAME_POLE_REL) with zeta
   below INSTRUMENT_ZETA, or within PLATE_MODE_REL of a declared plate mode, is flagged
   ``instrument``; the others ``body``.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from grf_modal.fit import shared_poles as sp
from grf_modal.fit.shared_poles import natural

MAX_ORDER = 5                 # underdamped poles, pole 1 included
INSTRUMENT_ZETA = 0.05        # below it, a pole common to both feet may be the instrument's
PLATE_MODE_REL = 0.05         # a pole within 5 % of a declared plate mode is the instrument's
# two feet's poles this close in f_n are one mode whatever their standard errors: modal
# analysis's usual frequency tolerance (a plate's mode shifts a little with where it is
# loaded, and the errors shrink with every stance added, a test by them alone with them)
SAME_POLE_REL = 0.01
BOUND_ZETA = 1e-3            # a shared pole polished to below this is pinned at a = 0
# a pole pinned at a = 0 is a mode (the plate's lightly damped one) only where a window holds
# this many of its cycles; over fewer, an undamped sinusoid with free amplitudes per stance
# stands in for the shape that mode 1 leaves, not for a mode
MIN_CYCLES = 5.0


@dataclass(frozen=True)
class RunnerPole:
    """One pole of the runner model: f_n (Hz), damping ratio, their standard errors.

    varies: estimated per stance (the values are then the median over stances and the
    standard error that of the median); source: body or instrument.
    """

    fn_hz: float
    zeta: float
    se_fn_hz: float
    se_zeta: float
    varies: bool
    source: str = 'body'

    def as_dict(self) -> dict:
        return {'fn_hz': self.fn_hz, 'zeta': self.zeta, 'se_fn_hz': self.se_fn_hz,
                'se_zeta': self.se_zeta, 'varies': self.varies, 'source': self.source}


@dataclass(frozen=True)
class StanceBody:
    """What a stance brings to the runner model: its window and its thesis fit's body part.

    t (s, from the window's first sample), f (N, baseline removed), mode 1's decay rate a1
    (1/s) and angular frequency w1 (rad/s), the overdamped rate a_od (1/s, NaN: none); inner:
    the samples within the contact (between the edge crossings), which the poles are estimated
    from. The window's first and last samples lie outside the crossings, a flight's force that
    no sum of modes holds: kept, they biased the shared poles by a few standard errors.
    """

    t: NDArray[np.float64]
    f: NDArray[np.float64]
    a1: float
    w1: float
    a_od: float
    inner: slice = field(default_factory=lambda: slice(None))


@dataclass(frozen=True)
class RunnerModel:
    """A foot's runner model and how it was chosen.

    poles lowest f_n first; overdamped: whether the model has the overdamped term; the
    per-stance values (one entry per stance given, in order): each stance's own pole 1 (a, w),
    its overdamped rate (NaN without), its NRMSE (%, over all its samples); bic: the trial's
    BIC at each order tried (order -> BIC); stabilization: (LSCE order, f_n Hz, zeta) of every
    candidate pole.
    """

    order: int
    poles: tuple[RunnerPole, ...]
    overdamped: bool
    n_stances: int
    nrmse_pct: NDArray[np.float64]
    a1: NDArray[np.float64]
    w1: NDArray[np.float64]
    a_od: NDArray[np.float64]
    shared: NDArray[np.float64] = field(repr=False)     # rows (a, w) of the shared poles
    own_varies: bool = True       # pole 1 per stance (a1, w1), else shared (shared[0])
    bic: dict = field(default_factory=dict)
    stabilization: tuple = field(default=(), repr=False)

    @property
    def nrmse_pct_median(self) -> float:
        return float(np.nanmedian(self.nrmse_pct)) if self.nrmse_pct.size else float('nan')

    def as_dict(self) -> dict:
        """Give the JSON object of `grf-modal fit --json`'s runner, per foot."""
        return {'order': self.order, 'poles': [p.as_dict() for p in self.poles],
                'overdamped': self.overdamped, 'n_stances': self.n_stances,
                'nrmse_pct_median': self.nrmse_pct_median,
                'bic': {str(k): v for k, v in self.bic.items()}}


# --- the estimate ------------------------------------------------------------------------------

def _orders(b, own, a_od, overdamped: bool, max_order: int):
    """Add shared poles while the trial's BIC falls; ((own, a_od, shared, r), bic, diagram).

    Each step adds the scan's best pole (from a grid and the stable LSCE candidates) and
    polishes them all; a step whose polished poles include one pinned at zero damping
    (BOUND_ZETA) with fewer than MIN_CYCLES cycles in the median window, more damped than a
    mode (ZETA_MAX) or outside FN_MIN_HZ..FN_MAX_HZ (a pole standing in for a transient at the
    window's edges) ends the search, as a BIC that does not fall does.
    """
    N = own.shape[0]
    duration = float(np.median(b.lens) * (b.t[0, 1] - b.t[0, 0]))
    fx = sp.fixed(b, own, a_od)
    candidates, diagram = sp.candidates(b, fx, max_order)
    cand = sp.candidate_columns(b, candidates)
    cur = (own, a_od, np.empty((0, 2)), fx.f0)
    bic = {1: sp.bic(cur[3], sp.n_params(N, 0, True, overdamped), b.n)}
    for order in range(2, max_order + 1):
        o, od, shared = cur[0], cur[1], cur[2]
        fx = sp.fixed(b, o, od)
        start = np.vstack([shared, cand.poles[sp.scan(b, fx, shared, cand)]])
        nxt = sp.fit_shared(b, o, od, start)
        bic[order] = sp.bic(nxt[3], sp.n_params(N, order - 1, True, overdamped), b.n)
        fn, zeta = natural(*nxt[2].T)
        shape = (zeta < BOUND_ZETA) & (fn * duration < MIN_CYCLES)
        pinned = np.any(shape | (zeta > sp.ZETA_MAX) | (fn < sp.FN_MIN_HZ)
                        | (fn > sp.FN_MAX_HZ))
        if pinned or bic[order] >= bic[order - 1]:
            break
        cur = nxt
    return cur, bic, diagram


def _terms(b, fit, overdamped: bool):
    """Keep the overdamped term and a per-stance pole 1 only where the BIC says so.

    (own, a_od, shared, overdamped, own_varies): a shared pole 1 (the stances' median to
    start) is the first row of shared.
    """
    own, a_od, shared, resid = fit
    N, S = own.shape[0], len(shared)
    if overdamped:
        alt = sp.fit_shared(b, own, None, shared) if S else \
            (own, None, shared, sp.fixed(b, own, None).f0)
        if sp.bic(alt[3], sp.n_params(N, S, True, False), b.n) < \
                sp.bic(resid, sp.n_params(N, S, True, True), b.n):
            overdamped, (own, a_od, shared, resid) = False, alt
    start = np.vstack([np.median(own, axis=0)[None, :], shared])
    both, r_c = sp.polish(b, sp.fixed(b, None, a_od), start)
    if sp.bic(r_c, sp.n_params(N, S, False, overdamped), b.n) < \
            sp.bic(resid, sp.n_params(N, S, True, overdamped), b.n):
        return own, a_od, both, overdamped, False
    return own, a_od, shared, overdamped, True


def _poles(own, shared, cov, own_varies: bool, plate_modes_hz) -> tuple[RunnerPole, ...]:
    """Name the model's poles, lowest f_n first, with their standard errors."""
    poles = []
    for k, (a, w) in enumerate(shared):
        fn, z = natural(a, w)
        se_fn, se_z = sp.pole_se(a, w, cov[2 * k:2 * k + 2, 2 * k:2 * k + 2])
        plate = any(abs(fn / p - 1) <= PLATE_MODE_REL for p in plate_modes_hz)
        poles.append(RunnerPole(float(fn), float(z), se_fn, se_z, False,
                                'instrument' if plate else 'body'))
    if own_varies:
        fn1, z1 = natural(own[:, 0], own[:, 1])
        scale = 1.2533 / np.sqrt(own.shape[0])        # the standard error of a median
        poles.append(RunnerPole(float(np.median(fn1)), float(np.median(z1)),
                                float(scale * np.std(fn1, ddof=1)),
                                float(scale * np.std(z1, ddof=1)), True))
    return tuple(sorted(poles, key=lambda p: p.fn_hz))


def estimate(stances: list[StanceBody], *, max_order: int = MAX_ORDER,
             plate_modes_hz: tuple[float, ...] = (), min_stances: int = 3
             ) -> RunnerModel | None:
    """Estimate a foot's runner model from its stances (None for fewer than min_stances).

    The poles lowest f_n first; plate_modes_hz: a plate's known resonances (Hz), whose poles
    are flagged instrument. The order is chosen by the trial's BIC (module docstring).
    """
    used = [i for i, s in enumerate(stances) if s.t[s.inner].size >= 20
            and np.isfinite(s.f).all() and np.isfinite([s.a1, s.w1]).all()]
    if len(used) < max(min_stances, 2):
        return None
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:                # an install without it: BLAS threads as they are
        model = _estimate([stances[i] for i in used], max_order, plate_modes_hz)
    else:
        with threadpool_limits(1, user_api='blas'):     # small matrices: threads only contend
            model = _estimate([stances[i] for i in used], max_order, plate_modes_hz)
    if len(used) == len(stances):
        return model

    def spread(x):                    # the per-stance values in the stances' order, NaN unused
        out = np.full(len(stances), np.nan)
        out[used] = x
        return out
    return replace(model, nrmse_pct=spread(model.nrmse_pct), a1=spread(model.a1),
                   w1=spread(model.w1), a_od=spread(model.a_od))


def _estimate(stances: list[StanceBody], max_order: int, plate_modes_hz) -> RunnerModel:
    b = sp.batch([(s.t[s.inner] - s.t[s.inner][0], s.f[s.inner]) for s in stances])
    N = len(stances)
    od_all = np.array([s.a_od for s in stances], dtype=float)
    overdamped = bool(np.isfinite(od_all).any())
    a_od = np.where(np.isfinite(od_all), od_all, np.nanmedian(od_all)) if overdamped else None
    own, a_od = sp.refine_own(b, np.array([[s.a1, s.w1] for s in stances]), a_od,
                              np.empty((0, 2)))
    fit, bic, diagram = _orders(b, own, a_od, overdamped, max_order)
    own, a_od, shared, overdamped, own_varies = _terms(b, fit, overdamped)
    joint = sp.joint_fit(b, own if own_varies else None, a_od, shared)
    own = joint.own if own_varies else own
    a_od, shared, cov = joint.a_od, joint.shared, joint.cov
    poles = _poles(own, shared, cov, own_varies, plate_modes_hz)
    model = RunnerModel(order=len(poles), poles=poles, overdamped=overdamped, n_stances=N,
                        nrmse_pct=np.empty(0), a1=own[:, 0].copy(), w1=own[:, 1].copy(),
                        a_od=a_od.copy() if a_od is not None else np.full(N, np.nan),
                        shared=np.asarray(shared, dtype=float).reshape(-1, 2),
                        own_varies=own_varies, bic=bic, stabilization=diagram)
    nrmse = np.array([stance_values(model, i, s.t - s.t[0], s.f)[2]
                      for i, s in enumerate(stances)])
    return replace(model, nrmse_pct=nrmse)


def design(poles, a_od: float, t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Give the runner model's columns at t (s from the window's first sample).

    Each pole (a, w)'s e^{a t} sin w t and e^{a t} cos w t, e^{a_od t} (unless a_od is NaN),
    and 1.
    """
    cols = []
    for a, w in poles:
        e = np.exp(a * t)
        cols += [e * np.sin(w * t), e * np.cos(w * t)]
    if np.isfinite(a_od):
        cols.append(np.exp(a_od * t))
    cols.append(np.ones_like(t))
    return np.column_stack(cols)


def stance_fit(poles, a_od: float, t, f) -> tuple[NDArray[np.float64], float]:
    """Fit a window (t s from its start, f N) by least squares: (the force N, NRMSE %)."""
    X = design(poles, a_od, t)
    coef, *_ = np.linalg.lstsq(X, f, rcond=None)
    fitted = X @ coef
    return fitted, float(100.0 * np.sqrt(np.mean((f - fitted) ** 2)) / np.max(f))


def stance_values(model: RunnerModel, i: int | None, t, f, start=None):
    """(poles [(a, w)] lowest f_n first, a_od 1/s, NRMSE %) of a stance under the model.

    i: the stance's place among those given to the estimate; None (or a stance the estimate
    left out): another stance (t s from its window's start, f N), whose own pole 1 and
    overdamped rate are fitted with the shared poles fixed, from start = (a1, w1, a_od) (its
    thesis fit's).
    """
    if i is not None and not np.isfinite(model.a1[i]):
        i = None
    if i is None:
        a1, w1, od = start
        if model.own_varies:
            b = sp.batch([(t, f)])
            od0 = np.array([od if np.isfinite(od) else np.nanmedian(model.a_od)]) \
                if model.overdamped else None
            own, od1 = sp.refine_own(b, np.array([[a1, w1]]), od0, model.shared)
            a1, w1 = own[0]
        else:
            od1 = np.array([np.nanmedian(model.a_od)]) if model.overdamped else None
        a_od = float(od1[0]) if od1 is not None else float('nan')
        own = [(a1, w1)] if model.own_varies else []
    else:
        a_od = float(model.a_od[i]) if model.overdamped else float('nan')
        own = [(model.a1[i], model.w1[i])] if model.own_varies else []
    poles = sorted([*own, *map(tuple, model.shared)], key=lambda p: np.hypot(*p))
    return poles, a_od, stance_fit(poles, a_od, t, f)[1]


def instrument_part(model: RunnerModel, i: int | None, t, f, start=None) -> NDArray[np.float64]:
    """Give the part of a stance's force (N, at t) that the model's instrument poles hold.

    The runner model's least squares on the window (stance_values' i and start), summed over
    the poles flagged instrument (zeros where none is).
    """
    poles, a_od, _ = stance_values(model, i, t, f, start)
    X = design(poles, a_od, t)
    coef, *_ = np.linalg.lstsq(X, f, rcond=None)
    part = np.zeros_like(np.asarray(f, dtype=float))
    for k, p in enumerate(model.poles):       # poles and the columns' pairs: lowest f_n first
        if p.source == 'instrument':
            part += X[:, 2 * k:2 * k + 2] @ coef[2 * k:2 * k + 2]
    return part


def flag_instrument(models: dict, *, zeta_max: float = INSTRUMENT_ZETA) -> dict:
    """Flag instrument the shared poles found under both feet at one f_n.

    One f_n: within 2 standard errors of the difference or SAME_POLE_REL of f_n; both damped
    below zeta_max. models: foot -> RunnerModel.
    """
    feet = [k for k, m in models.items() if m is not None]
    if len(feet) != 2:
        return models
    m1, m2 = models[feet[0]], models[feet[1]]

    def same(p, q):
        both = not p.varies and not q.varies and max(p.zeta, q.zeta) < zeta_max
        near = max(2.0 * np.hypot(p.se_fn_hz, q.se_fn_hz), SAME_POLE_REL * max(p.fn_hz, q.fn_hz))
        return both and abs(p.fn_hz - q.fn_hz) <= near

    def flagged(m, other):
        poles = tuple(replace(p, source='instrument') if any(same(p, q) for q in other.poles)
                      else p for p in m.poles)
        return replace(m, poles=poles)
    out = dict(models)
    out[feet[0]], out[feet[1]] = flagged(m1, m2), flagged(m2, m1)
    return out


def nearest_pole(model: RunnerModel | None, a: float, w: float) -> int:
    """Give the 1-based pole of model nearest in f_n to a pole (a, w) (0 without a model)."""
    if model is None or not model.poles or not np.isfinite([a, w]).all():
        return 0
    fn = natural(a, w)[0]
    return 1 + int(np.argmin([abs(p.fn_hz - fn) for p in model.poles]))
