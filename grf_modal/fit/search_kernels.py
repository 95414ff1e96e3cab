"""The modal fit's search, compiled with numba.

It is grf_modal.fit.fitting's method without its ~1 ms a stance of Python around the kernels:
screens of the projected cost choose the starts, the compiled multi-start LM of
grf_modal.fit.varpro runs from them, a fresh run from the best has the last word.

* stagewise -- the thesis' method: mode 1 on the active region (from the dip at i0 to the end),
  then modes 2 and 3 jointly on the residual of the whole stance.
* free_fit -- the joint fit of all three modes (nonlinear theta = a1, w1, a2, w2, a3) from the
  stagewise fit, the best three of a fine screen of mode 2 and the best three of a coarse
  screen of all modes, in a box split between modes 1 and 2; with the ambiguity test (the best
  materially different run, taken to convergence, within AMBIGUOUS_PTS of NRMSE).
* refit -- the same stance with a prior toward a consensus, and without the overdamped mode.

Parameters come back as arrays in grf_modal.model.modal_model.PARAM_NAMES order (G1 a1 w1 p1 E1
G2 a2 w2 p2 E2 G3 a3); E1 and E2 enter the model only as their sum, which the joint fits estimate,
keeping E2 at the stagewise split.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from grf_modal.fit import varpro
from grf_modal.fit.search_space import A1
from grf_modal.fit.search_space import A2
from grf_modal.fit.search_space import A3
from grf_modal.fit.search_space import E2
from grf_modal.fit.search_space import TH_A1
from grf_modal.fit.search_space import TH_A2
from grf_modal.fit.search_space import TH_A3
from grf_modal.fit.search_space import TH_W1
from grf_modal.fit.search_space import TH_W2
from grf_modal.fit.search_space import W1
from grf_modal.fit.search_space import W2
from grf_modal.fit.search_space import A3_MAX
from grf_modal.fit.search_space import A3_MIN
from grf_modal.fit.search_space import A_MIN
from grf_modal.fit.search_space import AMBIGUOUS_PTS
from grf_modal.fit.search_space import COARSE1_A
from grf_modal.fit.search_space import COARSE2_A
from grf_modal.fit.search_space import COARSE2_W
from grf_modal.fit.search_space import COARSE3_A
from grf_modal.fit.search_space import JOINT_HI
from grf_modal.fit.search_space import JOINT_LO
from grf_modal.fit.search_space import LOCAL2_A
from grf_modal.fit.search_space import LOCAL2_F_MAX
from grf_modal.fit.search_space import LOCAL3_A
from grf_modal.fit.search_space import MARGIN
from grf_modal.fit.search_space import POLISH_MARGIN
from grf_modal.fit.search_space import STAGE1_A
from grf_modal.fit.search_space import STAGE2_A
from grf_modal.fit.search_space import STAGE2_W
from grf_modal.fit.search_space import STAGE3_A
from grf_modal.fit.search_space import TOL
from grf_modal.fit.search_space import TWO_PI
from grf_modal.fit.search_space import W1_MAX
from grf_modal.fit.search_space import W1_MIN
from grf_modal.fit.search_space import W2_MAX
from grf_modal.fit.search_space import W2_MIN
from grf_modal.fit.terms import CONST
from grf_modal.fit.terms import EXP
from grf_modal.fit.terms import OSC

_jit = numba.njit(cache=True, nogil=True, error_model='numpy')


@_jit
def _pairs_into(cand, term, a, w):
    """cand[term] = every (a, w) of the two axes (a slowest); their number."""
    k = 0
    for i in range(a.size):
        for j in range(w.size):
            cand[term, k, 0], cand[term, k, 1] = a[i], w[j]
            k += 1
    return k


@_jit
def _values_into(cand, term, a):
    """cand[term] = the decay rates a (one-parameter terms); their number."""
    for i in range(a.size):
        cand[term, i, 0] = a[i]
    return a.size


@_jit
def _best(t, dt, y, kinds, cand, counts, lo, hi, n_best):
    """Return the n_best rows of the product of the terms' candidates.

    The n_best rows (lowest projected cost first, ties in product order) of the product of the
    terms' candidates, each clipped to its bounds in lo/hi; a last term must be CONST.
    """
    j = 0
    for a in range(kinds.size - 1):
        width = 2 if kinds[a] == OSC else 1
        for c in range(counts[a]):
            for q in range(width):
                cand[a, c, q] = min(max(cand[a, c, q], lo[j + q]), hi[j + q])
        j += width
    cost = varpro.screen(t, dt, y, kinds, cand, counts)
    for i in range(cost.size):
        if not np.isfinite(cost[i]):
            cost[i] = np.inf
    order = np.argsort(cost, kind='mergesort')[:n_best]
    rows = np.empty((order.size, j))
    for r in range(order.size):
        rest, col = order[r], j
        for a in range(kinds.size - 1, -1, -1):        # unravel, last term fastest
            digit = rest % counts[a]
            rest //= counts[a]
            if kinds[a] == CONST:
                continue
            width = 2 if kinds[a] == OSC else 1
            col -= width
            for q in range(width):
                rows[r, col + q] = cand[a, digit, q]
    return rows


@_jit
def _osc(a, w, cs, cc):
    """(G, p) of e^{at}(cs sin wt + cc cos wt) = G e^{at} sin(wt + p), G >= 0."""
    return math.hypot(cs, cc), math.atan2(cc, cs)


@_jit
def _params(th, coef, e2):
    """Return the 12 parameters of a joint solution (theta, coef).

    The 12 parameters of a joint solution (theta, coef) with three modes, or two (theta of 4:
    G3 = a3 = 0); E2 kept at e2 (E1 = E - e2).
    """
    g1, p1 = _osc(th[TH_A1], th[TH_W1], coef[0], coef[1])
    g2, p2 = _osc(th[TH_A2], th[TH_W2], coef[2], coef[3])
    g3, a3 = (coef[4], th[TH_A3]) if th.size == 5 else (0.0, 0.0)
    return np.array([g1, th[TH_A1], th[TH_W1], p1, coef[coef.size - 1] - e2,
                     g2, th[TH_A2], th[TH_W2], p2, e2, g3, a3])


@_jit
def _lm(t, dt, y, n_osc, n_exp, theta0, lo, hi, max_nfev, margin, mu, w):
    """One LM run from theta0 moved margin (a share of the box) inside it."""
    return varpro.levenberg_marquardt(t, dt, y, n_osc, n_exp,
                                      varpro.inside(theta0, lo, hi, margin), lo, hi, max_nfev,
                                      TOL, TOL, TOL, mu, w)


@_jit
def stagewise(t, dt, f, i0, max_nfev):
    """Fit a stance stagewise, as the thesis does.

    The thesis' stagewise fit on uniform or not (dt = 0) times t from touchdown: (params,
    evaluations, converged).
    """
    contact = t[t.size - 1]
    ta, fa = t[i0:], f[i0:]
    w_lo = max(W1_MIN, TWO_PI * 0.25 / contact)
    lo1, hi1 = np.array([A_MIN, w_lo]), np.array([0.0, W1_MAX])
    none1 = np.zeros(2)
    cand = np.zeros((2, 64, 2))
    counts = np.array([_pairs_into(cand, 0, STAGE1_A, TWO_PI * np.linspace(
        w_lo / TWO_PI, 1.5 / contact, 16)), 1])
    starts = _best(ta, dt, fa, np.array([OSC, CONST]), cand, counts, lo1, hi1, 1)
    th1, coef1, _, ok1, n1, _, _ = varpro.multistart(
        ta, dt, fa, 1, 0, starts, lo1, hi1, MARGIN, max_nfev, max_nfev, False, TOL, none1,
        none1)
    g1, p1 = _osc(th1[0], th1[1], coef1[0], coef1[1])
    e1 = coef1[2]
    resid = np.empty(t.size)
    for i in range(t.size):
        resid[i] = f[i] - (g1 * math.exp(th1[0] * t[i]) * math.sin(th1[1] * t[i] + p1) + e1)
    lo2 = np.array([A_MIN, W2_MIN, A3_MIN])
    hi2 = np.array([0.0, W2_MAX, A3_MAX])
    none2 = np.zeros(3)
    cand = np.zeros((3, 40, 2))
    counts = np.array([_pairs_into(cand, 0, STAGE2_A, STAGE2_W),
                       _values_into(cand, 1, STAGE3_A), 1])
    starts = _best(t, dt, resid, np.array([OSC, EXP, CONST]), cand, counts, lo2, hi2, 2)
    th2, coef2, _, ok2, n2, _, _ = varpro.multistart(
        t, dt, resid, 1, 1, starts, lo2, hi2, MARGIN, max_nfev, max_nfev, False, TOL, none2,
        none2)
    g2, p2 = _osc(th2[0], th2[1], coef2[0], coef2[1])
    params = np.array([g1, th1[0], th1[1], p1, e1, g2, th2[0], th2[1], p2, coef2[3],
                       coef2[2], th2[2]])
    return params, n1 + n2, ok1 and ok2


@_jit
def joint_bounds(w1, w2):
    """Return the box of the joint fit: the physical bounds, modes 1 and 2 kept apart.

    Box of the joint fit: the physical bounds, with modes 1 and 2 kept apart in frequency at
    the geometric mean of w1 and w2 (the stagewise fit's, or a prior's consensus). Two modes
    closer than a stance's spectral resolution (~1/T) are not separable: on the bundled data
    they cancelled each other with amplitudes of ~19 peak forces, for 0.1 points of NRMSE.
    """
    split = math.sqrt(w1 * w2) if w2 > w1 else 1.3 * w1
    lo, hi = JOINT_LO.copy(), JOINT_HI.copy()
    hi[TH_W1] = min(hi[TH_W1], split)
    lo[TH_W2] = max(lo[TH_W2], split)
    return lo, hi


@_jit
def _joint_starts(t, dt, f, stage, lo, hi):
    """Return the starts of the joint fit.

    The stagewise solution; the best three of a screen that keeps its modes 1 and 3 and scans
    mode 2 over decay rate and a frequency grid finer than the stance's spectral resolution (a
    weakly damped mode over a stance of length T has local minima every ~1/T Hz); the best
    three of a coarse screen of all five nonlinear parameters (for stances where the stagewise
    mode 1 is far off: three instead of one lowered the NRMSE of 7 of the 94 bundled stances,
    by up to 0.38 points).
    """
    contact = t[t.size - 1]
    base = np.array([stage[A1], stage[W1], stage[A2], stage[W2], stage[A3]])
    kinds = np.array([OSC, OSC, EXP, CONST])
    w2 = TWO_PI * np.arange(W2_MIN / TWO_PI, LOCAL2_F_MAX, 0.4 / contact)
    cand = np.zeros((4, max(LOCAL2_A.size * w2.size, 21), 2))
    cand[0, 0, 0], cand[0, 0, 1] = base[0], base[1]
    counts = np.array([1, _pairs_into(cand, 1, LOCAL2_A, w2), 3, 1])
    cand[2, 0, 0] = base[4]                            # the stagewise a3, then LOCAL3_A
    cand[2, 1, 0], cand[2, 2, 0] = LOCAL3_A[0], LOCAL3_A[1]
    local = _best(t, dt, f, kinds, cand, counts, lo, hi, 3)
    cand = np.zeros((4, 21, 2))
    w1 = TWO_PI * np.linspace(0.4 / contact, 1.4 / contact, 6)
    counts = np.array([_pairs_into(cand, 0, COARSE1_A, w1),
                       _pairs_into(cand, 1, COARSE2_A, COARSE2_W),
                       _values_into(cand, 2, COARSE3_A), 1])
    coarse = _best(t, dt, f, kinds, cand, counts, lo, hi, 3)
    starts = np.empty((1 + local.shape[0] + coarse.shape[0], 5))
    starts[0] = np.minimum(np.maximum(base, lo), hi)
    starts[1:1 + local.shape[0]] = local
    starts[1 + local.shape[0]:] = coarse
    return starts


@_jit
def _different(theta, other):
    """Tell whether two decompositions are materially different.

    A materially different decomposition: mode 1's natural frequency 10 % or mode 2's 30 % away
    (theta = a1, w1, a2, w2, a3).
    """
    f1, f2 = math.hypot(theta[TH_A1], theta[TH_W1]), math.hypot(theta[TH_A2], theta[TH_W2])
    o1, o2 = math.hypot(other[TH_A1], other[TH_W1]), math.hypot(other[TH_A2], other[TH_W2])
    return abs(o1 / f1 - 1) > 0.1 or abs(o2 / f2 - 1) > 0.3


@_jit
def free_fit(t, dt, f, i0, max_nfev, probe_nfev):
    """Fit one stance stagewise, then jointly without a prior.

    Returns (stage params, stagewise converged, its evaluations, theta, params, residual sum of
    squares (N^2), up to two materially different runs (rows of theta, best first), converged,
    ambiguous, the joint fit's evaluations).
    """
    stage, stage_nfev, stage_ok = stagewise(t, dt, f, i0, max_nfev)
    lo, hi = joint_bounds(stage[W1], stage[W2])
    none = np.zeros(5)
    best, _, _, _, nfev, thetas, costs = varpro.multistart(
        t, dt, f, 2, 1, _joint_starts(t, dt, f, stage, lo, hi), lo, hi, MARGIN, probe_nfev,
        max_nfev, True, TOL, none, none)
    th, coef, rss, n, ok = _lm(t, dt, f, 2, 1, best, lo, hi, max_nfev, POLISH_MARGIN, none,
                               none)
    nfev += n
    order = np.argsort(costs, kind='mergesort')
    keep = np.array([k for k in order if _different(th, thetas[k])], dtype=np.int64)
    ambiguous = False
    if keep.size:
        _, _, alt, n, _ = _lm(t, dt, f, 2, 1, thetas[keep[0]], lo, hi, max_nfev, MARGIN, none,
                              none)
        nfev += n
        gap = 100.0 * (math.sqrt(alt / t.size) - math.sqrt(rss / t.size)) / np.max(f)
        ambiguous = gap <= AMBIGUOUS_PTS
    others = thetas[keep[:2]].copy()
    return (stage, stage_ok, stage_nfev, th, _params(th, coef, stage[E2]), rss, others, ok,
            ambiguous, nfev)


@_jit
def refit(t, dt, f, stage, free_theta, free_params, others, mu, w, with_prior, two_modes,
          max_nfev, probe_nfev):
    """Fit the stance again, with a prior or with two modes.

    The stance again: with_prior, a multi-start of the cost augmented by the prior residuals w
    (theta - mu) from the free fit, the consensus mu and the materially different free runs, in
    the box split at the consensus frequencies (else the free fit is kept); two_modes, modes 1
    and 2 alone (G3 = a3 = 0, as thesis Tables 16-19 print) from the three-mode fit's and the
    stagewise fit's modes 1 and 2 (and mu's, with the prior). Returns (three-mode params,
    converged, two-mode params, their residual sum of squares, converged, evaluations).
    """
    nfev, ok3 = 0, True
    three = free_params
    zeros = np.zeros(5)
    pri_mu, pri_w = (mu, w) if with_prior else (zeros, zeros)
    if with_prior:
        lo, hi = joint_bounds(mu[TH_W1], mu[TH_W2])
        starts = np.empty((2 + others.shape[0], 5))
        starts[0], starts[1], starts[2:] = free_theta, mu, others
        starts = np.minimum(np.maximum(starts, lo), hi)
        best, _, _, _, nfev, _, _ = varpro.multistart(
            t, dt, f, 2, 1, starts, lo, hi, MARGIN, probe_nfev, max_nfev, True, TOL, mu, w)
        th, coef, _, n, ok3 = _lm(t, dt, f, 2, 1, best, lo, hi, max_nfev, POLISH_MARGIN, mu, w)
        nfev += n
        three = _params(th, coef, stage[E2])
    two, rss2, ok2 = np.full(12, np.nan), np.nan, True
    if two_modes:
        w1, w2 = (mu[TH_W1], mu[TH_W2]) if with_prior else (stage[W1], stage[W2])
        lo, hi = joint_bounds(w1, w2)
        lo, hi = lo[:4].copy(), hi[:4].copy()
        first = 1 if with_prior else 0
        starts = np.empty((2 + first, 4))
        if with_prior:
            starts[0] = mu[:4]
        starts[first] = np.array([three[A1], three[W1], three[A2], three[W2]])
        starts[first + 1] = np.array([stage[A1], stage[W1], stage[A2], stage[W2]])
        starts = np.minimum(np.maximum(starts, lo), hi)
        m4, w4 = pri_mu[:4].copy(), pri_w[:4].copy()
        best, _, _, _, n, _, _ = varpro.multistart(
            t, dt, f, 2, 0, starts, lo, hi, MARGIN, probe_nfev, max_nfev, True, TOL, m4, w4)
        th, coef, _, n2, ok2 = _lm(t, dt, f, 2, 0, best, lo, hi, max_nfev, POLISH_MARGIN, m4,
                                   w4)
        nfev += n + n2
        r = varpro.residual(t, dt, f, th, 2, 0)
        rss2 = np.sum(r * r)
        two = _params(th, coef, stage[E2])
    return three, ok3, two, rss2, ok2, nfev
