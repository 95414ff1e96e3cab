"""Per-stance fitting of the modal model (Eq. 126), fully automatic.

Two methods share one solver:

* ``stagewise`` -- the thesis' method: mode 1 on the active-peak region (from the dip between
  impact and active peak to the end of stance; the whole stance when there is no dip), then
  modes 2 and 3 jointly on the residual of the whole stance.
* ``joint`` (default) -- all modes at once, started from the stagewise fit and from a screened
  grid, keeping the best. It removes the stagewise bias (mode 1 is fitted while modes 2 and 3
  still shape the active region).

Solver: amplitudes, phases and offsets enter linearly, G sin(w t + p) = A sin(w t) + B cos(w t),
so every fit is a separable least-squares problem (variable projection, Golub & Pereyra). Only the
decay rates and angular frequencies are nonlinear unknowns; for each trial of those the linear
coefficients are the least-squares solution. Starts come from screens of the projected cost over
grids of the nonlinear parameters (grf_modal.fit.search_space); a Levenberg-Marquardt compiled with
numba (grf_modal.fit.varpro: MINPACK lmder's scaling and tests, Kaufman's analytic Jacobian of the
projected residual) runs the multi-start, and a fresh run of it from the best start has the
last word. The whole search of a stance is compiled (grf_modal.fit.search_kernels); this module
checks the samples, finds the active region, weighs the prior and chooses the number of modes.

Degeneracy: E1 and E2 enter the total only as their sum, so the joint model has 11 identifiable
parameters. The joint fit estimates the sum E = E1 + E2 as one linear coefficient and keeps E2 at
the value the stagewise residual fit gave it (E1 = E - E2), so the split stays the thesis' one.
Every decay rate is bounded to a <= 0 (a passive system's modes decay); the overdamped mode's is
bounded away from zero (a3 <= A3_MAX) so that it cannot degenerate into a second offset or a
linear trend.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import time

import numpy as np
from numpy.typing import NDArray

from grf_modal.fit import search
from grf_modal.fit.status import PRIOR_BUDGET_PCT
from grf_modal.fit.status import STATUS_ERROR
from grf_modal.fit.status import STATUS_NO_LOAD
from grf_modal.fit.status import STATUS_NOT_CONVERGED
from grf_modal.fit.status import STATUS_NOT_FINITE
from grf_modal.fit.status import STATUS_OK
from grf_modal.fit.status import STATUS_TOO_SHORT
from grf_modal.median import median
from grf_modal.model.modal_model import evaluate
from grf_modal.model.modal_model import ModalParams
from grf_modal.model.modal_model import nrmse_pct
from grf_modal.fit.search_space import PROBE_NFEV
from grf_modal.fit.uncertainty import covariance
from grf_modal.fit.uncertainty import standard_errors

METHODS = ('joint', 'stagewise')
MODES = ('auto', '3')
MIN_SAMPLES = 20
# Fits run on at most this rate's worth of samples: above it every k-th sample is used (k the
# whole ratio, 2 at 2-2.9 kHz). The modes lie below W2_MAX (120 Hz), so a 1 kHz grid resolves
# them 4x over; the cost of every evaluation halves at 2 kHz. NRMSE is on all the samples.
FIT_RATE_HZ = 1000.0
THETA_NAMES = ('a1', 'w1', 'a2', 'w2', 'a3')     # the joint fit's nonlinear parameters
RSS_FLOOR_REL = 1e-12    # rounding error of an evaluation of Eq. (126), relative to the peak


FAMILY_REL = 0.3      # a fit is of a consensus' family if its f_n2 lies within 30 % of it


@dataclass(frozen=True)
class Prior:
    """A Gaussian prior on the joint fit's angular frequencies w1 and w2 (rad/s).

    w1 and w2 set the decomposition's family. The prior is centred on a consensus (per-foot
    medians of earlier fits) and entered as augmented residuals w (theta - mu) of the
    variable-projection least squares; the decay rates are left to the data.

    Widths: 15 % of the consensus. Weight, from the stance's residual level and the budget:
    with the free fit's rmse r over n samples and the peak P, the budget b (NRMSE points)
    allows the sum of squares to grow by D = n ((r + b P / 100)^2 - r^2) (r of the free fit
    with its choice of modes, the growth from the free three-mode fit). A deviation of one
    width costs D, and the free fit's whole deviation d (in widths) costs at most D (the weight
    is D / max(d^2, 1)). The free fit is a start of the prior's search, so the prior's optimum
    has a sum of squares at most D above the free one: its NRMSE at most b points above, on a
    clean stance as on a 5 % sprint stance. It decides only between decompositions the data
    cannot tell apart by more than the budget.
    """

    mu: NDArray[np.float64]
    budget_pct: float = PRIOR_BUDGET_PCT

    @classmethod
    def from_params(cls, params: list[ModalParams],
                    budget_pct: float = PRIOR_BUDGET_PCT) -> Prior:
        """Make the consensus of params (see from_theta)."""
        return cls.from_theta(np.array([[getattr(p, n) for n in THETA_NAMES] for p in params]),
                              budget_pct)

    @classmethod
    def from_theta(cls, theta: NDArray[np.float64],
                   budget_pct: float = PRIOR_BUDGET_PCT) -> Prior:
        """Make the consensus of fits' nonlinear parameters from their largest family.

        The consensus of fits' nonlinear parameters (rows a1, w1, a2, w2, a3): their median
        over the largest family, the fits whose mode-2 natural frequency lies within 30 %
        of the value that has the most others within 30 % (free fits of one foot can split
        into two families of nearly equivalent decompositions; a median across both would
        lie in neither). O(n log n): a day of stances has its consensus in bounded memory.
        """
        theta = np.asarray(theta, dtype=float).reshape(-1, len(THETA_NAMES))
        fn2 = np.hypot(theta[:, 2], theta[:, 3])
        best = int(np.argmax(_within_counts(fn2, FAMILY_REL)))
        return cls(np.median(theta[_in_family(fn2, fn2[best])], axis=0), budget_pct)

    @property
    def centre(self) -> float:
        """|lambda_2| of the consensus (rad/s): the centre of its mode-2 family."""
        return float(np.hypot(self.mu[2], self.mu[3]))

    def weights(self, rss_free: float, theta_free: NDArray[np.float64], n: int,
                peak_N: float, rss_ref: float) -> NDArray[np.float64]:
        """Weights of the prior residuals that keep a stance's cost within the budget.

        w of the prior residuals w (theta - mu) of (a1, w1, a2, w2, a3) for a stance whose
        free three-mode fit has the sum of squares rss_free (N^2) over n samples at
        theta_free, its free fit (the choice of modes made) rss_ref >= rss_free, its peak
        force peak_N (N); zero for the decay rates.
        """
        rmse = np.sqrt(rss_ref / n)
        allowed = n * (rmse + self.budget_pct * peak_N / 100.0) ** 2 - rss_free
        w = np.zeros(5)
        w[[1, 3]] = 1.0 / (0.15 * np.abs(self.mu[[1, 3]]))      # one over the widths
        d2 = float(np.sum((w * (theta_free - self.mu)) ** 2))
        return np.sqrt(max(allowed, 0.0) / max(d2, 1.0)) * w


def mode2_rad_s(params: ModalParams) -> float:
    """|lambda_2| = hypot(a2, w2) of a fit (rad/s): where its mode-2 family is told."""
    return float(np.hypot(params.a2, params.w2))


def _in_family(fn2, centre):
    """Tell whether mode-2 natural frequencies lie within FAMILY_REL of centre.

    Whether mode-2 natural frequencies fn2 (rad/s, array or scalar) lie within FAMILY_REL of
    centre.
    """
    return np.abs(fn2 / centre - 1.0) <= FAMILY_REL


def _within_counts(x: NDArray[np.float64], rel: float) -> NDArray[np.int64]:
    """Count, for each positive x[i], the values within rel of it.

    For each x[i] > 0: how many x[j] satisfy |x[j] / x[i] - 1| <= rel (itself included), by
    bisection of the sorted values, the predicate evaluated exactly at the boundaries.
    """
    xs = np.sort(x)
    counts = np.empty(x.size, dtype=np.int64)
    for i, v in enumerate(x):
        lo = int(np.searchsorted(xs, v * (1.0 - rel) * (1.0 - 1e-12)))
        hi = int(np.searchsorted(xs, v * (1.0 + rel) * (1.0 + 1e-12), side='right'))
        while lo < hi and not abs(xs[lo] / v - 1.0) <= rel:
            lo += 1
        while hi > lo and not abs(xs[hi - 1] / v - 1.0) <= rel:
            hi -= 1
        counts[i] = hi - lo
    return counts


@dataclass(frozen=True)
class FreeFit:
    """The prior-free part of a joint fit, kept so that a refit with a prior does not redo it.

    It holds the stagewise fit, the free joint fit and the best materially different runs, so
    that refitting the stance with a prior (the trial consensus' second pass) starts from them;
    the result is the same as a fit from scratch.
    """

    active_start: int                  # index of the active region's start (the dip)
    stage: ModalParams
    stage_ok: bool
    stage_nfev: int
    theta: NDArray[np.float64]         # the free fit's nonlinear parameters
    free: ModalParams
    rss: float
    others: NDArray[np.float64]        # up to two materially different runs (rows of theta)
    ok: bool
    ambiguous: bool
    nfev: int


@dataclass(frozen=True)
class FitResult:
    """Outcome of one stance fit; ``params`` is None when the status says the fit failed."""

    status: str
    method: str
    params: ModalParams | None = None
    nrmse_pct: float = float('nan')
    rmse_N: float = float('nan')
    iterations: int = 0
    wall_time_s: float = 0.0
    message: str = ''
    active_start_s: float = 0.0
    stagewise: ModalParams | None = field(default=None, repr=False)
    se: dict = field(default_factory=dict, repr=False)   # se_<name>, grf_modal.fit.uncertainty
    # covariance of the identifiable parameters (grf_modal.fit.uncertainty.identifiable order)
    cov: NDArray[np.float64] | None = field(default=None, repr=False, compare=False)
    ambiguous: bool = False       # a materially different decomposition fits within 0.05 pts
    prior: bool = False           # fitted with a consensus prior
    prior_reason: str = 'none'    # PRIOR_REASONS: what the prior did
    free: ModalParams | None = field(default=None, repr=False)   # the fit without the prior
    modes_used: int = 3           # 2: no overdamped mode (G3 = a3 = 0), chosen by BIC
    bic_margin: float = float('nan')   # BIC(2 modes) - BIC(3 modes); > 0 favours 3
    free_fit: FreeFit | None = field(default=None, repr=False)   # see fit_stance(free_only)
    revised: bool = False         # a refit, toward a later consensus, of a stance fitted before

    @property
    def ok(self) -> bool:
        """True when parameters are available (converged or not)."""
        return self.params is not None


# --- signal features -------------------------------------------------------------------------

def _smooth(f, n):
    if n < 2:
        return f
    kernel = np.ones(n) / n
    pad = np.concatenate([np.full(n, f[0]), f, np.full(n, f[-1])])
    return np.convolve(pad, kernel, mode='same')[n:-n]


def _prominent_maxima(x: NDArray[np.float64], height: float,
                      prominence: float) -> NDArray[np.int64]:
    """Find the local maxima of x as scipy.signal.find_peaks does.

    Indices of the local maxima of x at least height high and prominence prominent, as
    scipy.signal.find_peaks(x, height=, prominence=) gives them (a flat maximum at its middle,
    rounded down; the ends are never maxima; a maximum's prominence is its height above the
    higher of the lowest points between it and the nearest higher sample on either side).
    """
    change = np.empty(x.size, dtype=bool)                      # runs of equal values
    change[0] = True
    np.not_equal(x[1:], x[:-1], out=change[1:])
    start = np.flatnonzero(change)
    value = x[start]
    end = np.append(start[1:] - 1, x.size - 1)
    top = np.flatnonzero((value[1:-1] > value[:-2]) & (value[1:-1] > value[2:])) + 1
    found = []
    for k in top[value[top] >= height]:
        i, v = (start[k] + end[k]) // 2, value[k]
        higher_left = np.flatnonzero(x[:i] > v)
        higher_right = np.flatnonzero(x[i:] > v)
        left = x[higher_left[-1] + 1 if higher_left.size else 0:i + 1].min()
        right = x[i:i + higher_right[0] if higher_right.size else x.size].min()
        if v - max(left, right) >= prominence:
            found.append(i)
    return np.array(found, dtype=np.int64)


def active_region_start(t: NDArray[np.float64], f: NDArray[np.float64]) -> int:
    """Index of the dip between impact and active peak (0 when the stance has no impact peak).

    Found on a 10 ms moving average: the maxima of at least 30 % of the peak force and 2 % of it
    in prominence are the candidate peaks; with two or more, the dip is the lowest point between
    the first (impact) and the second (active). The impact peak may be the larger one.
    """
    dt = median(np.diff(t))
    fs = _smooth(f, max(1, int(round(0.010 / dt))))
    peak = float(np.max(fs))
    maxima = _prominent_maxima(fs, height=0.3 * peak, prominence=0.02 * peak)
    if maxima.size < 2:
        return 0
    return int(maxima[0] + np.argmin(fs[maxima[0]:maxima[1] + 1]))


# --- the methods (compiled: grf_modal.fit.search_kernels) -------------------------------------

def _free(tf, dt, fs, i0, max_nfev) -> FreeFit:
    """Fit stagewise, then jointly and free (grf_modal.fit.search_kernels.free_fit)."""
    out = search.free_fit(tf, dt, fs, i0, max_nfev, PROBE_NFEV)
    return FreeFit(i0, ModalParams(*out.stage), bool(out.stage_ok), int(out.stage_nfev),
                   out.theta, ModalParams(*out.params), float(out.rss), out.others, bool(out.ok),
                   bool(out.ambiguous), int(out.nfev))


def _refit(tf, dt, fs, free: FreeFit, prior: Prior | None, two_modes: bool, max_nfev,
           peak_N: float, rss_ref: float):
    """Call grf_modal.fit.search_kernels.refit and name its results.

    grf_modal.fit.search_kernels.refit: (three-mode params, converged, two-mode params or None,
    their residual sum of squares, converged, evaluations).
    """
    mu, w = (prior.mu, prior.weights(free.rss, free.theta, fs.size, peak_N, rss_ref)) \
        if prior else (np.zeros(5), np.zeros(5))
    out = search.refit(
        tf, dt, fs, free.stage.as_array(), free.theta, free.free.as_array(), free.others,
        np.ascontiguousarray(mu, dtype=float), w, prior is not None, two_modes, max_nfev,
        PROBE_NFEV)
    return (ModalParams(*out.three), bool(out.ok3),
            ModalParams(*out.two) if two_modes else None, float(out.rss2), bool(out.ok2),
            int(out.nfev))


def _choose(tf, dt, ts, fs, free: FreeFit, prior: Prior | None, auto: bool, max_nfev,
            peak_N: float, rss_ref: float):
    """Refit the stance with the prior and choose its modes.

    (params, converged, modes used, BIC margin, evaluations): the stance refitted with the
    prior (the free fit kept without one), then with or without the overdamped mode (auto; with
    a prior, two modes only in the three-mode fit's family: dropping a mode must not change the
    decomposition).
    """
    if prior is None and not auto:
        return free.free, free.ok, 3, float('nan'), 0
    three, ok3, two, rss2, ok2, nfev = _refit(tf, dt, fs, free, prior, auto, max_nfev, peak_N,
                                              rss_ref)
    params, ok = (three, ok3) if prior is not None else (free.free, free.ok)
    if not auto:
        return params, ok, 3, float('nan'), nfev
    rss3 = free.rss if prior is None else float(np.sum((fs - evaluate(params, ts)) ** 2))
    margin = bic(rss2, fs.size, 9, peak_N) - bic(rss3, fs.size, 11, peak_N)
    if margin <= 0 and (prior is None or _in_family(mode2_rad_s(two), mode2_rad_s(params))):
        return two, ok2, 2, margin, nfev
    return params, ok, 3, margin, nfev


def _within_budget(t, f, ts, fs, prior: Prior | None, choose):
    """Keep the fit with the prior while it costs at most the budget.

    choose(prior)'s (params, converged, modes used, BIC margin, evaluations), the prior's
    reason (grf_modal.fit.status.PRIOR_REASONS) and the model of those params on t (None
    without a prior): the fit with the prior while it costs at most prior.budget_pct points of
    NRMSE (on all the samples t, f) against the free fit as fit_stance gives it without a prior
    (the same choice of modes), else that free fit. choose(prior, rss_ref): see _choose; ts, fs
    are the fit's samples.
    """
    free_fit = choose(None, 0.0)
    if prior is None:
        return *free_fit, 'none', None
    fitted = choose(prior, float(np.sum((fs - evaluate(free_fit[0], ts)) ** 2)))
    p = fitted[0]
    kept = 'consensus' if _in_family(mode2_rad_s(p), prior.centre) else 'other_family'
    nfev = fitted[4] + free_fit[4]
    model, free_model = evaluate(p, t), evaluate(free_fit[0], t)
    if nrmse_pct(f, model) - nrmse_pct(f, free_model) <= prior.budget_pct:
        return *fitted[:4], nfev, kept, model
    return *free_fit[:4], nfev, 'over_budget', free_model


def bic(rss: float, n: int, k: int, peak_N: float = 0.0) -> float:
    """Bayesian information criterion of a least-squares fit with k parameters.

    With Gaussian residuals: n ln(RSS / n) + k ln n, RSS floored at what rounding leaves of an
    exact fit, n (1e-12 peak_N)^2 (two fits at rounding error then choose the one with fewer
    parameters, whatever the CPU's last digits).
    """
    rss = max(rss, n * (RSS_FLOOR_REL * peak_N) ** 2)
    return n * np.log(rss / n) + k * np.log(n)


def warm_up() -> float:
    """Load the compiled search by fitting a synthetic stance; return the seconds it took.

    It fits a synthetic stance free and then with a prior. The ahead-of-time build loads in
    ~0.05 s; without it numba compiles the search, ~30 s the first time, then loads it from its
    cache, ~0.5 s.
    """
    start = time.perf_counter()
    t = np.arange(250) / 1000.0
    f = (2000.0 * np.sin(np.pi * t / t[-1])
         + 400.0 * np.exp(-40.0 * t) * np.sin(2 * np.pi * 15.0 * t))
    free = fit_stance(t, f, free_only=True)
    fit_stance(t, f, prior=Prior.from_params([free.free]), free=free.free_fit)
    return time.perf_counter() - start


def _uniform(t):
    """(t, dt) with t rebuilt as i * dt when the stamps are uniform to 1e-9 dt, else (t, 0)."""
    dt = t[-1] / (t.size - 1)
    grid = np.arange(t.size) * dt
    if np.max(np.abs(t - grid)) <= 1e-9 * dt:
        return grid, dt
    return t, 0.0


def _unfittable(t, f) -> tuple[str, str] | None:
    """(status, message) of samples no fit can take, None for fittable ones."""
    if t.size != f.size:
        return STATUS_ERROR, f't and f differ in length ({t.size} vs {f.size})'
    if t.size < MIN_SAMPLES:
        return STATUS_TOO_SHORT, f'{t.size} samples, need >= {MIN_SAMPLES}'
    if not (np.isfinite(t).all() and np.isfinite(f).all()):
        return STATUS_NOT_FINITE, 'NaN or inf in the stance samples'
    if not (t[1:] > t[:-1]).all():
        return STATUS_ERROR, 'times are not strictly increasing'
    if not f.max() > 0:
        return STATUS_NO_LOAD, f'peak force {f.max():.3g} N is not positive'
    return None


def _fit_samples(t, f):
    """(t, f) the fit runs on: every k-th sample above FIT_RATE_HZ (t from 0 s)."""
    stride = max(1, int(t.size / (t[-1] * FIT_RATE_HZ) + 1e-6)) if t[-1] > 0 else 1
    if stride > 1 and t.size // stride >= MIN_SAMPLES:
        return np.ascontiguousarray(t[::stride]), np.ascontiguousarray(f[::stride])
    return t, f


def fit_stance(t: NDArray[np.float64], f: NDArray[np.float64], *, method: str = 'joint',
               max_nfev: int = 500, prior: Prior | None = None,
               modes: str = 'auto', free_only: bool = False,
               free: FreeFit | None = None) -> FitResult:
    """Fit Eq. (126) to one stance.

    Parameters
    ----------
    t : numpy.ndarray
        Times (s); the first sample is touchdown (t is shifted to start at 0).
    f : numpy.ndarray
        Vertical GRF (N), offset removed, one value per time.
    method : {'joint', 'stagewise'}
        All modes at once (default), or the thesis' stagewise method.
    max_nfev : int
        Evaluation budget of each least-squares run.
    prior : Prior, optional
        A consensus of the trial's fits (the joint method's repeatable fit); None: free.
    modes : {'auto', '3'}
        With or without the overdamped mode, by BIC (joint method), or always three.
    free_only : bool
        Stop after the free joint fit (no mode selection); its FreeFit is in free_fit, for
        a later fit of the same stance with a prior.
    free : FreeFit, optional
        That FreeFit, from a free_only fit of the same samples: not redone.

    Returns
    -------
    FitResult
        Parameters, NRMSE, standard errors and status; never raises for bad data: the status
        says why a fit failed.
    """
    start = time.perf_counter()
    if method not in METHODS:
        raise ValueError(f'method must be one of {METHODS}, got {method!r}')
    if modes not in MODES:
        raise ValueError(f'modes must be one of {MODES}, got {modes!r}')
    t = np.asarray(t, dtype=float).ravel()
    f = np.asarray(f, dtype=float).ravel()

    def failed(status, message):
        return FitResult(status=status, method=method, message=message,
                         wall_time_s=time.perf_counter() - start)

    bad = _unfittable(t, f)
    if bad:
        return failed(*bad)
    t = t - t[0]
    ts, fs = _fit_samples(t, f)
    try:
        tf, dt = _uniform(ts)
        ambiguous, used, margin, free_params = False, 3, float('nan'), None
        reason, model = 'none', None           # model: evaluate(params, t), where already made
        if method == 'stagewise':
            i0 = active_region_start(ts, fs)
            out = search.stagewise(tf, dt, fs, i0, max_nfev)
            nfev, ok = out.nfev, out.ok
            params = stage = ModalParams(*out.params)
        else:
            if free is None:
                free = _free(tf, dt, fs, active_region_start(ts, fs), max_nfev)
            i0, stage, free_params, ambiguous = free.active_start, free.stage, free.free, \
                free.ambiguous
            params, ok, nfev = free.free, free.ok, free.stage_nfev + free.nfev
            if not free_only and (prior is not None or modes == 'auto'):
                fitted = _within_budget(t, f, ts, fs, prior,
                                        lambda p, ref: _choose(tf, dt, ts, fs, free, p,
                                                               modes == 'auto', max_nfev,
                                                               float(f.max()), ref))
                params, ok, used, margin, n, reason, model = fitted
                nfev += n
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
        return failed(STATUS_ERROR, f'{type(exc).__name__}: {exc}')
    if model is None:
        model = evaluate(params, t)
    if not np.isfinite(model).all():
        return failed(STATUS_ERROR, 'the fitted model is not finite')
    rmse = float(np.sqrt(np.mean((f - model) ** 2)))
    cov = None if free_only else covariance(params, t, f, modes=used, model=model)
    se = {} if free_only else standard_errors(cov, modes=used)
    return FitResult(status=STATUS_OK if ok else STATUS_NOT_CONVERGED, method=method,
                     params=params, nrmse_pct=nrmse_pct(f, model), rmse_N=rmse,
                     iterations=int(nfev), wall_time_s=time.perf_counter() - start,
                     message='' if ok else 'least squares reached its evaluation budget',
                     active_start_s=float(ts[i0]), stagewise=stage,
                     se=se, cov=cov,
                     ambiguous=ambiguous,
                     prior=reason in ('consensus', 'other_family'), prior_reason=reason,
                     free=free_params or params, modes_used=used, bic_margin=float(margin),
                     free_fit=free if free_only else None)
