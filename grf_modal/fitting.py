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
coefficients are the least-squares solution, and ``scipy.optimize.least_squares`` (trf, bounds)
moves the nonlinear ones with Kaufman's analytic Jacobian of the projected residual.

Degeneracy: E1 and E2 enter the total only as their sum, so the joint model has 11 identifiable
parameters. The joint fit estimates the sum E = E1 + E2 as one linear coefficient and keeps E2 at
the value the stagewise residual fit gave it (E1 = E - E2), so the split stays the thesis' one.
Every decay rate is bounded to a <= 0 (a passive system's modes decay); the overdamped mode's is
bounded away from zero (a3 <= A3_MAX) so that it cannot degenerate into a second offset.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import time

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.signal import find_peaks

from grf_modal.modal_model import evaluate
from grf_modal.modal_model import ModalParams
from grf_modal.modal_model import nrmse_pct

METHODS = ('joint', 'stagewise')
TWO_PI = 2.0 * np.pi

# Physical bounds of the nonlinear parameters (1/s for a, rad/s for w).
A_MIN = -400.0          # fastest decay of an underdamped mode
A3_MIN, A3_MAX = -2000.0, -1.0
W1_MIN, W1_MAX = TWO_PI * 0.3, TWO_PI * 12.0
W2_MIN, W2_MAX = TWO_PI * 3.0, TWO_PI * 120.0
MIN_SAMPLES = 20
PROBE_NFEV = 15       # evaluations each joint start gets before the best is refined

STATUS_OK = 'ok'
STATUS_NOT_CONVERGED = 'not_converged'
STATUS_TOO_SHORT = 'too_short'
STATUS_NOT_FINITE = 'not_finite'
STATUS_NO_LOAD = 'no_load'
STATUS_ERROR = 'error'
STATUSES = (STATUS_OK, STATUS_NOT_CONVERGED, STATUS_TOO_SHORT, STATUS_NOT_FINITE,
            STATUS_NO_LOAD, STATUS_ERROR)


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

    @property
    def ok(self) -> bool:
        """True when parameters are available (converged or not)."""
        return self.params is not None


# --- variable projection -------------------------------------------------------------------
# A basis is a tuple of kinds: 'osc' (nonlinear a, w; columns e^{at} sin wt, e^{at} cos wt),
# 'exp' (nonlinear a; column e^{at}); a constant column is always appended.

def _n_nonlinear(kinds):
    return sum(2 if k == 'osc' else 1 for k in kinds)


def _design(t, kinds, theta):
    """Design matrix (n, m) of the basis at theta, and per term the columns needed for the
    derivatives: ('osc', s, c) or ('exp', e), with the term's first column index."""
    cols, terms = [], []
    j = 0
    for kind in kinds:
        if kind == 'osc':
            env = np.exp(theta[j] * t)
            arg = theta[j + 1] * t
            s, c = env * np.sin(arg), env * np.cos(arg)
            terms.append(('osc', len(cols), s, c))
            cols += [s, c]
            j += 2
        else:
            e = np.exp(theta[j] * t)
            terms.append(('exp', len(cols), e, None))
            cols.append(e)
            j += 1
    cols.append(np.ones_like(t))
    return np.column_stack(cols), terms


class _Projection:
    """Residual and Kaufman Jacobian of the projected problem for one basis and data set.

    The linear coefficients solve the column-equilibrated normal equations (a 6 x 6 system,
    far cheaper than a QR of the n x 6 design at every evaluation); a singular system falls
    back to an SVD least-squares solve.
    """

    def __init__(self, t, y, kinds):
        self.t, self.y, self.kinds = t, y, kinds
        self._key = None

    def _solve(self, theta):
        key = theta.tobytes()
        if key != self._key:
            phi, terms = _design(self.t, self.kinds, theta)
            gram = phi.T @ phi
            d = 1.0 / np.sqrt(np.maximum(np.diag(gram), 1e-300))
            scaled = gram * np.outer(d, d)
            try:
                coef = d * np.linalg.solve(scaled, d * (phi.T @ self.y))
            except np.linalg.LinAlgError:
                scaled = None
                coef = np.linalg.lstsq(phi, self.y, rcond=None)[0]
            self._cache = (phi, scaled, d, coef, terms, self.y - phi @ coef)
            self._key = key
        return self._cache

    def residual(self, theta):
        return self._solve(theta)[5]

    def jacobian(self, theta):
        phi, scaled, d, coef, terms, _ = self._solve(theta)
        t = self.t
        v = []
        for kind, ci, a, b in terms:
            if kind == 'osc':
                v.append(t * (coef[ci] * a + coef[ci + 1] * b))        # d/da
                v.append(t * (coef[ci] * b - coef[ci + 1] * a))        # d/dw
            else:
                v.append(t * coef[ci] * a)
        v = np.column_stack(v)
        if scaled is None:
            proj = phi @ np.linalg.lstsq(phi, v, rcond=None)[0]
        else:
            proj = phi @ (d[:, None] * np.linalg.solve(scaled, d[:, None] * (phi.T @ v)))
        return proj - v

    def coefficients(self, theta):
        return self._solve(theta)[3]


def _screen(t, y, kinds, grid):
    """Projected residual sum of squares for each row of grid (K, p).

    Grid rows share terms (a grid over 5 parameters has few distinct (a, w) pairs per mode),
    so the columns of the distinct terms are built once, their Gram matrix and right-hand side
    computed once, and each row's 6 x 6 normal equations gathered from them by index.
    """
    grid = np.atleast_2d(grid)
    cols, index = [], []
    j = 0
    for kind in kinds:
        width = 2 if kind == 'osc' else 1
        uniq, inverse = np.unique(grid[:, j:j + width], axis=0, return_inverse=True)
        base = len(cols)
        for row in uniq:
            env = np.exp(row[0] * t)
            if kind == 'osc':
                cols += [env * np.sin(row[1] * t), env * np.cos(row[1] * t)]
            else:
                cols.append(env)
        inverse = inverse.ravel()
        if kind == 'osc':
            index += [base + 2 * inverse, base + 2 * inverse + 1]
        else:
            index.append(base + inverse)
        j += width
    cols.append(np.ones_like(t))
    index.append(np.full(grid.shape[0], len(cols) - 1))
    u = np.column_stack(cols)
    gram_u, rhs_u = u.T @ u, u.T @ y
    idx = np.column_stack(index)                                  # (K, m)
    gram = gram_u[idx[:, :, None], idx[:, None, :]]
    rhs = rhs_u[idx]
    d = 1.0 / np.sqrt(np.maximum(np.einsum('kii->ki', gram), 1e-300))
    scaled = gram * d[:, :, None] * d[:, None, :]
    scaled += np.eye(idx.shape[1]) * 1e-12
    coef = np.linalg.solve(scaled, (d * rhs)[..., None])[..., 0]
    return float(y @ y) - np.einsum('km,km->k', coef, d * rhs)


class _Bounded:
    """Box bounds by the MINUIT/lmfit sine transform, so MINPACK's unbounded LM can be used:
    x = lo + (hi - lo) (sin u + 1) / 2."""

    def __init__(self, lower, upper):
        self.lo, self.half = lower, (upper - lower) / 2.0

    def to_internal(self, x):
        return np.arcsin(np.clip((x - self.lo) / self.half - 1.0, -1.0, 1.0))

    def to_external(self, u):
        return self.lo + self.half * (np.sin(u) + 1.0)

    def scale(self, u):
        return self.half * np.cos(u)


def _optimize(t, y, kinds, theta0, lower, upper, max_nfev):
    """Bounded VarPro least squares from theta0; returns (theta, coef, cost, nfev, ok)."""
    prob = _Projection(t, y, kinds)
    box = _Bounded(lower, upper)
    # Start inside the box: on a bound the transform's slope is zero and LM cannot move.
    margin = 0.005 * (upper - lower)
    sol = least_squares(lambda u: prob.residual(box.to_external(u)),
                        box.to_internal(np.clip(theta0, lower + margin, upper - margin)),
                        jac=lambda u: prob.jacobian(box.to_external(u)) * box.scale(u),
                        method='lm', x_scale='jac', max_nfev=max_nfev,
                        ftol=1e-7, xtol=1e-7, gtol=1e-7)
    theta = box.to_external(sol.x)
    return theta, prob.coefficients(theta), 2.0 * sol.cost, sol.nfev, sol.status > 0


def _multistart(t, y, kinds, starts, lower, upper, max_nfev):
    """Optimise from each start: (theta, coef, cost, converged) of the lowest cost, and the
    evaluations of all runs."""
    best, nfev_total = None, 0
    for start in starts:
        th, coef, cost, nfev, ok = _optimize(t, y, kinds, start, lower, upper, max_nfev)
        nfev_total += nfev
        if best is None or cost < best[2]:
            best = (th, coef, cost, ok)
    return best, nfev_total


def _best_starts(t, y, kinds, grid, n_best):
    cost = _screen(t, y, kinds, grid)
    cost[~np.isfinite(cost)] = np.inf
    return grid[np.argsort(cost)[:n_best]]


def _grid(*axes):
    mesh = np.meshgrid(*axes, indexing='ij')
    return np.column_stack([m.ravel() for m in mesh])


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


def active_region_start(t: NDArray[np.float64], f: NDArray[np.float64]) -> int:
    """Index of the dip between impact and active peak (0 when the stance has no impact peak).

    Found on a 10 ms moving average: the maxima of at least 30 % of the peak force and 2 % of it
    in prominence are the candidate peaks; with two or more, the dip is the lowest point between
    the first (impact) and the second (active). The impact peak may be the larger one.
    """
    dt = float(np.median(np.diff(t)))
    fs = _smooth(f, max(1, int(round(0.010 / dt))))
    peak = float(np.max(fs))
    maxima, _ = find_peaks(fs, height=0.3 * peak, prominence=0.02 * peak)
    if maxima.size < 2:
        return 0
    return int(maxima[0] + np.argmin(fs[maxima[0]:maxima[1] + 1]))


# --- the two methods ------------------------------------------------------------------------

def _fit_stagewise(t, f, i0, max_nfev):
    """Thesis stagewise fit; returns (params, nfev, converged)."""
    contact = t[-1]
    ta, fa = t[i0:], f[i0:]
    w_lo = max(W1_MIN, TWO_PI * 0.25 / contact)
    grid1 = _grid(np.array([0.0, -2.0, -8.0, -25.0]),
                  TWO_PI * np.linspace(w_lo / TWO_PI, 1.5 / contact, 16))
    lo1, hi1 = np.array([A_MIN, w_lo]), np.array([0.0, W1_MAX])
    (th1, coef1, _, ok1), nfev1 = _multistart(
        ta, fa, ('osc',), _best_starts(ta, fa, ('osc',), grid1, 1), lo1, hi1, max_nfev)
    g1, a1, w1, p1 = _osc_params(th1[0], th1[1], coef1[0], coef1[1])
    e1 = float(coef1[2])
    mode1 = g1 * np.exp(a1 * t) * np.sin(w1 * t + p1) + e1
    resid = f - mode1

    kinds = ('osc', 'exp')
    grid2 = _grid(np.array([-5.0, -25.0, -70.0, -150.0]),
                  TWO_PI * np.geomspace(4.0, 60.0, 10), np.array([-8.0, -40.0, -150.0]))
    lo2 = np.array([A_MIN, W2_MIN, A3_MIN])
    hi2 = np.array([0.0, W2_MAX, A3_MAX])
    (th2, coef2, _, ok2), nfev2 = _multistart(
        t, resid, kinds, _best_starts(t, resid, kinds, grid2, 2), lo2, hi2, max_nfev)
    g2, a2, w2, p2 = _osc_params(th2[0], th2[1], coef2[0], coef2[1])
    params = ModalParams(g1, a1, w1, p1, e1, g2, a2, w2, p2, float(coef2[3]),
                         float(coef2[2]), float(th2[2]))
    return params, nfev1 + nfev2, ok1 and ok2


_JOINT_KINDS = ('osc', 'osc', 'exp')
_JOINT_LO = np.array([A_MIN, W1_MIN, A_MIN, W2_MIN, A3_MIN])
_JOINT_HI = np.array([0.0, W1_MAX, 0.0, W2_MAX, A3_MAX])


def _joint_starts(t, f, stage, n_best=3):
    """Starting points of the joint fit: the stagewise solution; the best few of a screen that
    keeps its modes 1 and 3 and scans mode 2 over decay rate and a frequency grid finer than the
    stance's spectral resolution (a weakly damped mode over a stance of length T has local
    minima every ~1/T Hz); and the best of a coarse screen over all five nonlinear parameters
    (for stances where the stagewise mode 1 is far off)."""
    contact = t[-1]
    base = np.array([stage.a1, stage.w1, stage.a2, stage.w2, stage.a3])
    f2 = np.arange(W2_MIN / TWO_PI, 70.0, 0.4 / contact)
    mesh = _grid(np.array([-1.0, -6.0, -20.0, -60.0]), TWO_PI * f2,
                 np.array([stage.a3, -30.0, -150.0]))
    local = np.repeat(base[None, :], mesh.shape[0], axis=0)
    local[:, 2:] = mesh
    coarse = _grid(np.array([0.0, -5.0, -20.0]),
                   TWO_PI * np.linspace(0.4 / contact, 1.4 / contact, 6),
                   np.array([-10.0, -40.0, -120.0]), TWO_PI * np.geomspace(5.0, 50.0, 7),
                   np.array([-10.0, -60.0]))
    starts = [base]
    starts += list(_best_starts(t, f, _JOINT_KINDS, np.clip(local, _JOINT_LO, _JOINT_HI),
                                n_best))
    starts += list(_best_starts(t, f, _JOINT_KINDS, np.clip(coarse, _JOINT_LO, _JOINT_HI), 1))
    return starts


def _fit_joint(t, f, stage, max_nfev, probe_nfev=PROBE_NFEV):
    """Two-phase multi-start: every start gets probe_nfev evaluations, the best then runs to
    convergence (most starts lead to the same basin, so full runs from all would be wasted)."""
    best, nfev_probe = _multistart(t, f, _JOINT_KINDS, _joint_starts(t, f, stage), _JOINT_LO,
                                   _JOINT_HI, probe_nfev)
    th, coef, _, nfev, ok = _optimize(t, f, _JOINT_KINDS, best[0], _JOINT_LO, _JOINT_HI,
                                      max_nfev)
    g1, a1, w1, p1 = _osc_params(th[0], th[1], coef[0], coef[1])
    g2, a2, w2, p2 = _osc_params(th[2], th[3], coef[2], coef[3])
    e_sum = float(coef[5])
    params = ModalParams(g1, a1, w1, p1, e_sum - stage.E2, g2, a2, w2, p2, stage.E2,
                         float(coef[4]), float(th[4]))
    return params, nfev_probe + nfev, ok


def fit_stance(t: NDArray[np.float64], f: NDArray[np.float64], *, method: str = 'joint',
               max_nfev: int = 500) -> FitResult:
    """Fit Eq. (126) to one stance.

    Parameters
    ----------
    t : times (s); the first sample is touchdown (t is shifted to start at 0).
    f : vertical GRF (N), offset removed, one value per time.
    method : 'joint' (default) or 'stagewise'.
    max_nfev : evaluation budget of each least-squares run.

    Returns
    -------
    FitResult; never raises for bad data: the status says why a fit failed.
    """
    start = time.perf_counter()
    if method not in METHODS:
        raise ValueError(f'method must be one of {METHODS}, got {method!r}')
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
    try:
        i0 = active_region_start(t, f)
        stage, nfev, ok = _fit_stagewise(t, f, i0, max_nfev)
        if method == 'joint':
            params, nfev2, ok = _fit_joint(t, f, stage, max_nfev)
            nfev += nfev2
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
                     active_start_s=float(t[i0]), stagewise=stage)
