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
grids of the nonlinear parameters; a Levenberg-Marquardt compiled with numba
(grf_modal.varpro: MINPACK lmder's scaling and tests, Kaufman's analytic Jacobian of the
projected residual) runs the multi-start, and a fresh run of it from the best start has the
last word. Nothing of scipy is imported here: a process fitting one file starts faster.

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

from grf_modal import kernels
from grf_modal.fit_status import STATUS_ERROR
from grf_modal.fit_status import STATUS_NO_LOAD
from grf_modal.fit_status import STATUS_NOT_CONVERGED
from grf_modal.fit_status import STATUS_NOT_FINITE
from grf_modal.fit_status import STATUS_OK
from grf_modal.fit_status import STATUS_TOO_SHORT
from grf_modal.modal_model import evaluate
from grf_modal.modal_model import ModalParams
from grf_modal.modal_model import nrmse_pct
from grf_modal.uncertainty import standard_errors

METHODS = ('joint', 'stagewise')
MODES = ('auto', '3')
TWO_PI = 2.0 * np.pi

# Physical bounds of the nonlinear parameters (1/s for a, rad/s for w).
A_MIN = -400.0          # fastest decay of an underdamped mode
# The overdamped mode must decay within a stance (time constant <= 0.1 s): slower, it is a linear
# trend that cancels E with huge G3 (a3 <= -1 gave |G3| up to 10 kN and E1 up to 9.3 kN on the
# bundled data) for no gain (the median NRMSE is equal to 4 digits).
A3_MIN, A3_MAX = -2000.0, -10.0
W1_MIN, W1_MAX = TWO_PI * 0.3, TWO_PI * 12.0
W2_MIN, W2_MAX = TWO_PI * 3.0, TWO_PI * 120.0
MIN_SAMPLES = 20
# Fits run on at most this rate's worth of samples: above it every k-th sample is used (k the
# whole ratio, 2 at 2-2.9 kHz). The modes lie below W2_MAX (120 Hz), so a 1 kHz grid resolves
# them 4x over; the cost of every evaluation halves at 2 kHz. NRMSE is on all the samples.
FIT_RATE_HZ = 1000.0
PROBE_NFEV = 15       # evaluations each joint start gets before the best is refined
TOL = 1e-7            # ftol, xtol and gtol of every least-squares run (MINPACK's meaning)
AMBIGUOUS_PTS = 0.05  # NRMSE points within which another decomposition makes a fit ambiguous
THETA_NAMES = ('a1', 'w1', 'a2', 'w2', 'a3')     # the joint fit's nonlinear parameters


@dataclass(frozen=True)
class Prior:
    """A weak Gaussian prior on the joint fit's nonlinear parameters (a1, w1, a2, w2, a3),
    centred on a consensus (per-foot medians of earlier fits), entered as augmented residuals
    w (theta - mu) of the variable-projection least squares.

    Widths: 15 % of the consensus for w1 and w2, 20/s for a1 and a2, max(30 %, 20/s) for a3.
    Weight: a deviation of one width costs `weight` times the free fit's own sum of squares
    (n rmse_free^2 weight), so the prior pulls as hard on a clean low-passed stance as on a
    raw one: it decides only between decompositions the data cannot tell apart.
    """

    mu: NDArray[np.float64]
    weight: float = 0.25

    @classmethod
    def from_params(cls, params: list[ModalParams], weight: float = 0.25) -> Prior:
        """The consensus of params (see from_theta)."""
        return cls.from_theta(np.array([[getattr(p, n) for n in THETA_NAMES] for p in params]),
                              weight)

    @classmethod
    def from_theta(cls, theta: NDArray[np.float64], weight: float = 0.25) -> Prior:
        """The consensus of fits' nonlinear parameters (rows a1, w1, a2, w2, a3): their median
        over the largest family, the fits whose mode-2 natural frequency lies within 30 % of
        the value that has the most others within 30 % (free fits of one foot can split into
        two families of nearly equivalent decompositions; a median across both would lie in
        neither). O(n log n): a day of stances has its consensus in bounded memory."""
        theta = np.asarray(theta, dtype=float).reshape(-1, len(THETA_NAMES))
        fn2 = np.hypot(theta[:, 2], theta[:, 3])
        best = int(np.argmax(_within_counts(fn2, 0.3)))
        family = np.abs(fn2 / fn2[best] - 1.0) <= 0.3
        return cls(np.median(theta[family], axis=0), weight)

    def weights(self, rss_free: float) -> NDArray[np.float64]:
        """w of the prior residuals w (theta - mu), given the free fit's sum of squares."""
        mu = self.mu
        width = np.array([20.0, 0.15 * mu[1], 20.0, 0.15 * mu[3], max(0.3 * abs(mu[4]), 20.0)])
        return np.sqrt(self.weight * rss_free) / width


def _within_counts(x: NDArray[np.float64], rel: float) -> NDArray[np.int64]:
    """For each x[i] > 0: how many x[j] satisfy |x[j] / x[i] - 1| <= rel (itself included),
    by bisection of the sorted values, the predicate evaluated exactly at the boundaries."""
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
    """The prior-free part of a joint fit -- the stagewise fit, the free joint fit and the best
    materially different runs -- kept so that refitting the stance with a prior (the trial
    consensus' second pass) does not redo it; the result is the same as a fit from scratch."""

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
    se: dict = field(default_factory=dict, repr=False)   # se_<name>, grf_modal.uncertainty
    ambiguous: bool = False       # a materially different decomposition fits within 0.05 pts
    prior: bool = False           # fitted with a consensus prior
    free: ModalParams | None = field(default=None, repr=False)   # the fit without the prior
    modes_used: int = 3           # 2: no overdamped mode (G3 = a3 = 0), chosen by BIC
    bic_margin: float = float('nan')   # BIC(2 modes) - BIC(3 modes); > 0 favours 3
    free_fit: FreeFit | None = field(default=None, repr=False)   # see fit_stance(free_only)

    @property
    def ok(self) -> bool:
        """True when parameters are available (converged or not)."""
        return self.params is not None


# --- variable projection -------------------------------------------------------------------
# A basis is a tuple of kinds: 'osc' (nonlinear a, w; columns e^{at} sin wt, e^{at} cos wt),
# 'exp' (nonlinear a; column e^{at}); a constant column is always appended. The numerics are
# compiled in grf_modal.varpro; this module chooses starts, bounds and the order of the fits.

def _inside(theta, lower, upper, margin):
    """theta moved at least margin * (upper - lower) inside the box."""
    gap = margin * (upper - lower)
    return np.clip(theta, lower + gap, upper - gap)


def _lm(t, dt, y, kinds, theta0, lower, upper, budget, prior=None, margin=0.005):
    """One compiled VarPro LM run from theta0 moved margin (a share of the box) inside it (on
    a bound the sine transform's slope is zero and LM cannot move): ((theta, coef, cost,
    converged), evaluations); cost includes the prior residuals."""
    prior = prior or (np.zeros(lower.size), np.zeros(lower.size))
    th, coef, cost, nfev, ok = kernels.levenberg_marquardt(
        t, dt, y, kinds.count('osc'), kinds.count('exp'),
        _inside(np.asarray(theta0, float), lower, upper, margin), lower, upper, budget,
        TOL, TOL, TOL, prior[0], prior[1])
    return (th, coef, cost, ok), nfev


def _polish(t, dt, y, kinds, theta0, lower, upper, max_nfev, prior=None):
    """The final word on a fit: a fresh LM run (damping reset) from a converged multi-start
    best, moved only 1e-6 of the box inside: (theta, coef, cost, nfev, converged)."""
    (th, coef, cost, ok), nfev = _lm(t, dt, y, kinds, theta0, lower, upper, max_nfev, prior,
                                     margin=1e-6)
    return th, coef, cost, nfev, ok


def _multistart(t, dt, y, kinds, starts, lower, upper, max_nfev, probe_nfev=None,
                prior=None):
    """Compiled VarPro LM (grf_modal.varpro.multistart) from each start; every start gets
    probe_nfev evaluations (max_nfev when None) and the best then runs on to convergence.

    Returns ((theta, coef, cost, converged) of the lowest cost, evaluations of all runs, the
    (theta, cost) of every run).
    """
    prior = prior or (np.zeros(lower.size), np.zeros(lower.size))
    theta, coef, cost, ok, nfev, thetas, costs = kernels.multistart(
        t, dt, y, kinds.count('osc'), kinds.count('exp'),
        np.ascontiguousarray(starts, dtype=float), lower, upper, 0.005,
        probe_nfev or max_nfev, max_nfev, probe_nfev is not None, TOL, prior[0], prior[1])
    return (theta, coef, cost, ok), nfev, list(zip(thetas, costs))


def _best_starts(t, dt, y, kinds, candidates, lower, upper, n_best):
    """The n_best rows, lowest projected cost first, of the product of per-term candidates
    (grf_modal.varpro.screen): per term of kinds an array (n_i, 2) of (a, w) for 'osc' or
    (n_i,) of a for 'exp', clipped to the bounds; a constant term is always appended."""
    clipped, j = [], 0
    for kind, cand in zip(kinds, candidates):
        width = 2 if kind == 'osc' else 1
        clipped.append(np.clip(np.asarray(cand, float).reshape(-1, width), lower[j:j + width],
                               upper[j:j + width]))
        j += width
    counts = np.array([c.shape[0] for c in clipped] + [1])
    cand = np.zeros((counts.size, counts.max(), 2))
    for k, c in enumerate(clipped):
        cand[k, :c.shape[0], :c.shape[1]] = c
    codes = np.array([kernels.OSC if k == 'osc' else kernels.EXP for k in kinds]
                     + [kernels.CONST], dtype=np.int64)
    cost = kernels.screen(t, dt, y, codes, cand, counts)
    cost[~np.isfinite(cost)] = np.inf
    rows = np.unravel_index(np.argsort(cost, kind='stable')[:n_best], counts)
    return np.column_stack([c[r] for c, r in zip(clipped, rows)])


def _pairs(a, w):
    """All (a, w) pairs of the two axes, as rows (a slowest)."""
    a, w = np.asarray(a, dtype=float), np.asarray(w, dtype=float)
    return np.column_stack([np.repeat(a, w.size), np.tile(w, a.size)])


def _osc_params(a, w, coef_s, coef_c):
    """(G, a, w, p) of e^{at}(A sin wt + B cos wt) with G >= 0."""
    return float(np.hypot(coef_s, coef_c)), float(a), float(w), float(np.arctan2(coef_c, coef_s))


# --- signal features -------------------------------------------------------------------------

def _smooth(f, n):
    if n < 2:
        return f
    kernel = np.ones(n) / n
    pad = np.concatenate([np.full(n, f[0]), f, np.full(n, f[-1])])
    return np.convolve(pad, kernel, mode='same')[n:-n]


def _prominent_maxima(x: NDArray[np.float64], height: float,
                      prominence: float) -> NDArray[np.int64]:
    """Indices of the local maxima of x at least height high and prominence prominent, as
    scipy.signal.find_peaks(x, height=, prominence=) gives them (a flat maximum at its middle,
    rounded down; the ends are never maxima; a maximum's prominence is its height above the
    higher of the lowest points between it and the nearest higher sample on either side)."""
    start = np.flatnonzero(np.r_[True, x[1:] != x[:-1]])      # runs of equal values
    value = x[start]
    end = np.r_[start[1:] - 1, x.size - 1]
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
    dt = float(np.median(np.diff(t)))
    fs = _smooth(f, max(1, int(round(0.010 / dt))))
    peak = float(np.max(fs))
    maxima = _prominent_maxima(fs, height=0.3 * peak, prominence=0.02 * peak)
    if maxima.size < 2:
        return 0
    return int(maxima[0] + np.argmin(fs[maxima[0]:maxima[1] + 1]))


# --- the two methods ------------------------------------------------------------------------

def _fit_stagewise(t, dt, f, i0, max_nfev):
    """Thesis stagewise fit; returns (params, nfev, converged)."""
    contact = t[-1]
    ta, fa = t[i0:], f[i0:]
    w_lo = max(W1_MIN, TWO_PI * 0.25 / contact)
    kinds1 = ('osc',)
    lo1, hi1 = np.array([A_MIN, w_lo]), np.array([0.0, W1_MAX])
    cand1 = [_pairs([0.0, -2.0, -8.0, -25.0],
                    TWO_PI * np.linspace(w_lo / TWO_PI, 1.5 / contact, 16))]
    (th1, coef1, _, ok1), nfev1, _ = _multistart(
        ta, dt, fa, kinds1, _best_starts(ta, dt, fa, kinds1, cand1, lo1, hi1, 1), lo1, hi1,
        max_nfev)
    g1, a1, w1, p1 = _osc_params(th1[0], th1[1], coef1[0], coef1[1])
    e1 = float(coef1[2])
    mode1 = g1 * np.exp(a1 * t) * np.sin(w1 * t + p1) + e1
    resid = f - mode1

    kinds2 = ('osc', 'exp')
    lo2 = np.array([A_MIN, W2_MIN, A3_MIN])
    hi2 = np.array([0.0, W2_MAX, A3_MAX])
    cand2 = [_pairs([-5.0, -25.0, -70.0, -150.0], TWO_PI * np.geomspace(4.0, 60.0, 10)),
             [-8.0, -40.0, -150.0]]
    (th2, coef2, _, ok2), nfev2, _ = _multistart(
        t, dt, resid, kinds2, _best_starts(t, dt, resid, kinds2, cand2, lo2, hi2, 2), lo2, hi2,
        max_nfev)
    g2, a2, w2, p2 = _osc_params(th2[0], th2[1], coef2[0], coef2[1])
    params = ModalParams(g1, a1, w1, p1, e1, g2, a2, w2, p2, float(coef2[3]),
                         float(coef2[2]), float(th2[2]))
    return params, nfev1 + nfev2, ok1 and ok2


_JOINT_KINDS = ('osc', 'osc', 'exp')
_JOINT_LO = np.array([A_MIN, W1_MIN, A_MIN, W2_MIN, A3_MIN])
_JOINT_HI = np.array([0.0, W1_MAX, 0.0, W2_MAX, A3_MAX])


def _joint_bounds(w1, w2):
    """Box of the joint fit: the physical bounds, with modes 1 and 2 kept apart in frequency at
    the geometric mean of w1 and w2 (the stagewise fit's, or a prior's consensus). Two modes
    closer than a stance's spectral resolution (~1/T) are not separable: on the bundled data
    they cancelled each other with amplitudes of ~19 peak forces, for 0.1 points of NRMSE."""
    split = np.sqrt(w1 * w2) if w2 > w1 else 1.3 * w1
    lo, hi = _JOINT_LO.copy(), _JOINT_HI.copy()
    hi[1] = min(hi[1], split)
    lo[3] = max(lo[3], split)
    return lo, hi


def _joint_starts(t, dt, f, stage, lo, hi, n_best=3, n_coarse=3):
    """Starting points of the joint fit within [lo, hi]: the stagewise solution; the best few of
    a screen that
    keeps its modes 1 and 3 and scans mode 2 over decay rate and a frequency grid finer than the
    stance's spectral resolution (a weakly damped mode over a stance of length T has local
    minima every ~1/T Hz); and the best few of a coarse screen over all five nonlinear
    parameters (for stances where the stagewise mode 1 is far off: its best three instead of
    one lowered the NRMSE of 7 of the 94 bundled stances, by up to 0.38 points)."""
    contact = t[-1]
    base = np.array([stage.a1, stage.w1, stage.a2, stage.w2, stage.a3])
    local = [base[None, :2],
             _pairs([-1.0, -6.0, -20.0, -60.0],
                    TWO_PI * np.arange(W2_MIN / TWO_PI, 70.0, 0.4 / contact)),
             [stage.a3, -30.0, -150.0]]
    coarse = [_pairs([0.0, -5.0, -20.0], TWO_PI * np.linspace(0.4 / contact, 1.4 / contact, 6)),
              _pairs([-10.0, -40.0, -120.0], TWO_PI * np.geomspace(5.0, 50.0, 7)),
              [-10.0, -60.0]]
    return np.vstack([np.clip(base, lo, hi)[None, :],
                      _best_starts(t, dt, f, _JOINT_KINDS, local, lo, hi, n_best),
                      _best_starts(t, dt, f, _JOINT_KINDS, coarse, lo, hi, n_coarse)])


def _different(theta, other) -> bool:
    """A materially different decomposition: mode 1's natural frequency 10 % or mode 2's 30 %
    away (theta = a1, w1, a2, w2, a3)."""
    fn = np.hypot(theta[[0, 2]], theta[[1, 3]])
    fo = np.hypot(other[[0, 2]], other[[1, 3]])
    return bool(abs(fo[0] / fn[0] - 1) > 0.1 or abs(fo[1] / fn[1] - 1) > 0.3)


def _params(th, coef, e2) -> ModalParams:
    """ModalParams of a joint solution (theta, coef) with three modes, or two (theta of 4:
    G3 = a3 = 0); E2 kept at e2 (E1 = E - e2)."""
    g1, a1, w1, p1 = _osc_params(th[0], th[1], coef[0], coef[1])
    g2, a2, w2, p2 = _osc_params(th[2], th[3], coef[2], coef[3])
    g3, a3 = (float(coef[4]), float(th[4])) if th.size == 5 else (0.0, 0.0)
    return ModalParams(g1, a1, w1, p1, float(coef[-1]) - e2, g2, a2, w2, p2, e2, g3, a3)


def _joint_free(t, dt, f, i0, stage, stage_ok, stage_nfev, max_nfev,
                probe_nfev=PROBE_NFEV) -> FreeFit:
    """Two-phase multi-start (every start gets probe_nfev evaluations, the best runs on to
    convergence: most starts lead to the same basin), then MINPACK's LM from the best: the
    free fit. Ambiguous when the best materially different run, taken to convergence, fits
    within AMBIGUOUS_PTS of the free fit's NRMSE."""
    lo, hi = _joint_bounds(stage.w1, stage.w2)
    best, nfev, runs = _multistart(t, dt, f, _JOINT_KINDS,
                                   _joint_starts(t, dt, f, stage, lo, hi), lo, hi, max_nfev,
                                   probe_nfev)
    th, coef, rss, n, ok = _polish(t, dt, f, _JOINT_KINDS, best[0], lo, hi, max_nfev)
    nfev += n
    others = sorted((r for r in runs if _different(th, r[0])), key=lambda r: r[1])
    ambiguous = False
    if others:
        (_, _, alt, _), n = _lm(t, dt, f, _JOINT_KINDS, others[0][0], lo, hi, max_nfev)
        nfev += n
        gap = 100.0 * (np.sqrt(alt / t.size) - np.sqrt(rss / t.size)) / float(np.max(f))
        ambiguous = bool(gap <= AMBIGUOUS_PTS)
    return FreeFit(i0, stage, stage_ok, stage_nfev, th, _params(th, coef, stage.E2), rss,
                   np.array([r[0] for r in others[:2]]).reshape(-1, th.size), ok, ambiguous,
                   nfev)


def _joint_prior(t, dt, f, free: FreeFit, prior: Prior, max_nfev, probe_nfev=PROBE_NFEV):
    """With a prior, a multi-start of the augmented cost from the free fit, the consensus and
    the two best materially different free runs, in the box split at the consensus
    frequencies, polished by MINPACK's LM. Returns (params, evaluations, converged)."""
    lo, hi = _joint_bounds(prior.mu[1], prior.mu[3])
    pri = (prior.mu, prior.weights(free.rss))
    starts = np.vstack([free.theta, prior.mu, *free.others])
    best, n, _ = _multistart(t, dt, f, _JOINT_KINDS, np.clip(starts, lo, hi), lo, hi,
                             max_nfev, probe_nfev, pri)
    th, coef, _, n2, ok = _polish(t, dt, f, _JOINT_KINDS, best[0], lo, hi, max_nfev, pri)
    return _params(th, coef, free.stage.E2), n + n2, ok


_TWO_KINDS = ('osc', 'osc')


def _fit_two(t, dt, f, stage, three, max_nfev, prior: Prior | None = None,
             rss_free: float = 0.0, probe_nfev=PROBE_NFEV):
    """Modes 1 and 2 without the overdamped one (G3 = a3 = 0, as thesis Tables 16-19 print),
    from the three-mode fit's and the stagewise fit's modes 1 and 2, and the prior's when
    given (with its first four components). A screen of mode 2 added starts that never won:
    the fits of the bundled trial and of three stress cases were the same without it.
    Returns (params, residual sum of squares, evaluations, converged)."""
    w1, w2 = (prior.mu[1], prior.mu[3]) if prior else (stage.w1, stage.w2)
    lo, hi = (b[:4] for b in _joint_bounds(w1, w2))
    starts = np.array([[three.a1, three.w1, three.a2, three.w2],
                       [stage.a1, stage.w1, stage.a2, stage.w2]])
    pri = None
    if prior is not None:
        starts = np.vstack([prior.mu[:4], starts])
        pri = (prior.mu[:4], prior.weights(rss_free)[:4])
    best, nfev, _ = _multistart(t, dt, f, _TWO_KINDS, np.clip(starts, lo, hi), lo, hi,
                                max_nfev, probe_nfev, pri)
    th, coef, _, n, ok = _polish(t, dt, f, _TWO_KINDS, best[0], lo, hi, max_nfev, pri)
    rss = float(np.sum(kernels.residual_jacobian(t, dt, f, th, 2, 0)[0] ** 2))
    return _params(th, coef, stage.E2), rss, nfev + n, ok


def bic(rss: float, n: int, k: int) -> float:
    """Bayesian information criterion of a least-squares fit with k parameters (Gaussian
    residuals): n ln(RSS / n) + k ln n."""
    return n * np.log(rss / n) + k * np.log(n)


def warm_up() -> float:
    """Compile (first run on a machine, ~15 s) or load from numba's cache (~0.3 s) the solver
    kernels, by fitting a synthetic stance free and then with a prior (the prior's kernels are
    other specialisations); returns the seconds it took."""
    start = time.perf_counter()
    t = np.arange(250) / 1000.0
    f = (2000.0 * np.sin(np.pi * t / t[-1])
         + 400.0 * np.exp(-40.0 * t) * np.sin(TWO_PI * 15.0 * t))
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


def fit_stance(t: NDArray[np.float64], f: NDArray[np.float64], *, method: str = 'joint',
               max_nfev: int = 500, prior: Prior | None = None,
               modes: str = 'auto', free_only: bool = False,
               free: FreeFit | None = None) -> FitResult:
    """Fit Eq. (126) to one stance.

    Parameters
    ----------
    t : times (s); the first sample is touchdown (t is shifted to start at 0).
    f : vertical GRF (N), offset removed, one value per time.
    method : 'joint' (default) or 'stagewise'.
    max_nfev : evaluation budget of each least-squares run.
    prior : a consensus of the trial's fits (the joint method's repeatable fit); None: free.
    modes : 'auto' (joint method: with or without the overdamped mode, by BIC) or '3'.
    free_only : stop after the free joint fit (no mode selection); its FreeFit is in
        free_fit, for a later fit of the same stance with a prior.
    free : that FreeFit, from a free_only fit of the same samples: not redone.

    Returns
    -------
    FitResult; never raises for bad data: the status says why a fit failed.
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

    if t.size != f.size:
        return failed(STATUS_ERROR, f't and f differ in length ({t.size} vs {f.size})')
    if t.size < MIN_SAMPLES:
        return failed(STATUS_TOO_SHORT, f'{t.size} samples, need >= {MIN_SAMPLES}')
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(f))):
        return failed(STATUS_NOT_FINITE, 'NaN or inf in the stance samples')
    if not np.all(np.diff(t) > 0):
        return failed(STATUS_ERROR, 'times are not strictly increasing')
    if not np.max(f) > 0:
        return failed(STATUS_NO_LOAD, f'peak force {np.max(f):.3g} N is not positive')
    t = t - t[0]
    stride = max(1, int(t.size / (t[-1] * FIT_RATE_HZ) + 1e-6)) if t[-1] > 0 else 1
    if stride > 1 and t.size // stride >= MIN_SAMPLES:
        ts, fs = np.ascontiguousarray(t[::stride]), np.ascontiguousarray(f[::stride])
    else:
        ts, fs = t, f
    try:
        tf, dt = _uniform(ts)
        if free is None:
            i0 = active_region_start(ts, fs)
            stage, nfev, ok = _fit_stagewise(tf, dt, fs, i0, max_nfev)
        else:
            i0, stage, nfev, ok = free.active_start, free.stage, free.stage_nfev, free.stage_ok
        ambiguous, used, margin = False, 3, float('nan')
        free_params = None
        if method == 'joint':
            if free is None:
                free = _joint_free(tf, dt, fs, i0, stage, ok, nfev, max_nfev)
            free_params, rss_free, ambiguous = free.free, free.rss, free.ambiguous
            params, ok, nfev = free.free, free.ok, nfev + free.nfev
            if prior is not None and not free_only:
                params, nfev2, ok = _joint_prior(tf, dt, fs, free, prior, max_nfev)
                nfev += nfev2
            if modes == 'auto' and not free_only:
                rss3 = rss_free if prior is None else float(
                    np.sum((fs - evaluate(params, ts)) ** 2))
                two, rss2, nfev2, ok2 = _fit_two(tf, dt, fs, stage, params, max_nfev, prior,
                                                 rss_free)
                nfev += nfev2
                margin = bic(rss2, fs.size, 9) - bic(rss3, fs.size, 11)
                if margin <= 0:
                    params, ok, used = two, ok2, 2
        else:
            params = stage
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
        return failed(STATUS_ERROR, f'{type(exc).__name__}: {exc}')
    model = evaluate(params, t)
    if not np.all(np.isfinite(model)):
        return failed(STATUS_ERROR, 'the fitted model is not finite')
    rmse = float(np.sqrt(np.mean((f - model) ** 2)))
    return FitResult(status=STATUS_OK if ok else STATUS_NOT_CONVERGED, method=method,
                     params=params, nrmse_pct=nrmse_pct(f, model), rmse_N=rmse,
                     iterations=int(nfev), wall_time_s=time.perf_counter() - start,
                     message='' if ok else 'least squares reached its evaluation budget',
                     active_start_s=float(ts[i0]), stagewise=stage,
                     se={} if free_only else standard_errors(params, t, f, modes=used),
                     ambiguous=ambiguous,
                     prior=prior is not None and method == 'joint' and not free_only,
                     free=free_params or params, modes_used=used, bic_margin=float(margin),
                     free_fit=free if free_only else None)
