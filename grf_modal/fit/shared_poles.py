"""Shared poles over many records: the numerical machinery of the runner model.

A foot's stances as one padded batch; variable projection of the shared poles beside each
stance's fixed columns (Kaufman's Jacobian); candidate poles by least-squares complex
exponential (LSCE) over all records and by a scan; a Levenberg-Marquardt polish of the shared
poles and one of each stance's own pole 1 and overdamped rate, all stances at once; the joint
polish of both (a Schur complement) and the cluster-robust covariance at its optimum. The
evaluations of the batch are compiled (grf_modal.fit.shared_kernels, loaded by
grf_modal.fit.search); grf_modal.fit.runner puts them together.
"""
from __future__ import annotations

from dataclasses import dataclass
import functools

import numpy as np
from numpy.typing import NDArray

from grf_modal.fit.search import runner_kernels as kernels

TWO_PI = 2.0 * np.pi
RUNNER_RATE_HZ = 500.0        # samples above this rate are averaged in bins for the estimate
LSCE_RATE_HZ = 400.0          # rate of the linear prediction (poles up to FN_MAX_HZ)
FN_MIN_HZ, FN_MAX_HZ = 6.0, 150.0     # where shared poles are looked for
ZETA_MAX = 0.6                # a shared pole more damped than this is not a mode
STABLE_REL = 0.03             # a candidate recurs at another order within this of its f_n
POLISH_ITERATIONS = 8
# a step that lowers the residual by at most this many times its variance a sample ends a fit
# (in the trial's BIC, n ln RSS, one sample's variance is one unit): the search's fits, and
# the joint polish of the chosen model, which the standard errors are taken at
SEARCH_STOP = 1.0
JOINT_STOP = 0.01
OWN_STOP = 0.1        # each stance's own fit (at 1 they stopped short: the search took longer)
PROFILE_ITERATIONS = 10   # each stance's own fit at a trial of the joint polish
OD_STARTS = (-10.0, -100.0, -1000.0)   # overdamped rates (1/s) the joint polish starts from too
GRID_ZETAS = (0.02, 0.08, 0.2)   # damping ratios of the scan's poles


def natural(a, w):
    """Give (f_n Hz, zeta) of a pole a + i w (1/s, rad/s)."""
    mag = np.hypot(a, w)
    return mag / TWO_PI, 0.0 - np.asarray(a) / mag


def pole(fn_hz, zeta):
    """Give (a 1/s, w rad/s) of a pole of natural frequency fn_hz and damping ratio zeta."""
    wn = TWO_PI * fn_hz
    return -zeta * wn, wn * np.sqrt(max(1.0 - zeta * zeta, 0.0))


# --- the stances of a foot as one padded batch ------------------------------------------------

@dataclass(frozen=True)
class Batch:
    t: NDArray[np.float64]        # (N, n) stamps from each window's start, 0 past its end
    f: NDArray[np.float64]        # (N, n) forces, 0 past the end
    lens: NDArray[np.int64]       # (N,) samples of each window

    @property
    def n(self) -> int:
        """Give the samples in all."""
        return int(self.lens.sum())


def bin_means(t, f, rate_hz):
    """Average the window over bins of k samples, k the whole ratio of its rate to rate_hz.

    (bin centres s from the first's, bin means; a last partial bin is dropped). A damped
    exponential e^{s t} averaged over a bin is e^{s t} times a constant at the bin's centre,
    so the poles of a sum of modes stay where they are, while the noise variance a sample
    falls k times: the estimate keeps all the samples' evidence, at the cost of 1/k of them.
    """
    rate = (t.size - 1) / (t[-1] - t[0]) if t[-1] > t[0] else rate_hz
    k = max(1, int(rate / rate_hz + 1e-6))
    m = t.size // k
    tb = t[:m * k].reshape(m, k).mean(axis=1)
    return tb - tb[0], f[:m * k].reshape(m, k).mean(axis=1)


def batch(windows, rate_hz=RUNNER_RATE_HZ) -> Batch:
    binned = [bin_means(t, f, rate_hz) for t, f in windows]
    n = max(t.size for t, _ in binned)
    tt, ff = np.zeros((len(binned), n)), np.zeros((len(binned), n))
    for i, (t, f) in enumerate(binned):
        tt[i, :t.size], ff[i, :t.size] = t, f
    return Batch(tt, ff, np.array([t.size for t, _ in binned], dtype=np.int64))


@dataclass(frozen=True)
class Fixed:
    """The columns that the polish does not move, orthonormalised.

    Each stance's own pole 1 (or none), its overdamped term (or none), its offset, stored
    column by column; f0 the force they leave.
    """

    q: NDArray[np.float64]        # (N, m0, n)
    f0: NDArray[np.float64]       # (N, n)


def fixed(b: Batch, own, a_od) -> Fixed:
    N = b.t.shape[0]
    q, f0 = kernels.fixed_basis(b.t, b.f, b.lens, _c(own, (N, 2)), own is not None,
                                _c(a_od, (N,)), a_od is not None)
    return Fixed(q, f0)


def _c(x, shape):
    """Give x as a C-contiguous float64 array (zeros of shape for None)."""
    return np.zeros(shape) if x is None else np.ascontiguousarray(x, dtype=float)


def project(b: Batch, fx: Fixed, shared, jacobian: bool = False, basis: bool = False):
    """Give the residual (N, n) of the shared poles (rows a, w) beside the fixed columns.

    The amplitudes by least squares; with jacobian, also Kaufman's Jacobian (N, 2 S, n) of the
    residual in the poles, with basis each stance's orthonormal basis of all its columns
    (N, m, n) (each None without): (residual, Jacobian, basis).
    """
    shared = _c(shared, (0, 2)).reshape(-1, 2)
    if not shared.size:
        return fx.f0, (np.zeros(fx.f0.shape[:1] + (0,) + fx.f0.shape[1:]) if jacobian
                       else None), (fx.q if basis else None)
    r, J, q = kernels.project_shared(b.t, b.lens, fx.q, fx.f0, shared, jacobian, basis)
    return r, (J if jacobian else None), (q if basis else None)


def n_params(n_stances: int, n_shared: int, own_varies: bool, overdamped: bool) -> int:
    """Count every parameter of the trial's model.

    The shared poles' (a, w), each stance's pole 1 (when it varies) and overdamped rate, and
    each stance's amplitudes.
    """
    per_stance = 2 * (n_shared + 1) + 1 + (2 if overdamped else 0) + (2 if own_varies else 0)
    return 2 * n_shared + (0 if own_varies else 2) + n_stances * per_stance


# --- candidate poles: LSCE over all stances ---------------------------------------------------

def lsce_poles(records, rate_hz: float, orders) -> list[NDArray[np.complex128]]:
    """Poles (1/s, complex) of one linear prediction shared by all records, at each order.

    The least-squares complex exponential method: every record r(n) = -sum_j c_j r(n - j),
    the same c for all, solved as one stacked least squares; its roots z give the poles
    rate_hz ln z. The orders' predictions are nested, so one QR of the stacked rows (each
    record's samples from the highest order on, a record too short for it left out) solves
    them all.
    """
    P = max(orders)
    rows = [np.lib.stride_tricks.sliding_window_view(r, P + 1)[:, ::-1] for r in records
            if r.size > 2 * P]                       # rows r(n), r(n - 1), ..., r(n - P)
    if not rows:
        return [np.array([], dtype=complex) for _ in orders]
    A = np.vstack(rows)
    R = np.linalg.qr(np.hstack([A[:, 1:], A[:, :1]]), mode='r')   # lags first, then r(n)
    out = []
    for p in orders:
        c = -np.linalg.solve(R[:p, :p], R[:p, P])
        z = np.roots(np.r_[1.0, c])
        z = z[np.abs(z) > 0]
        out.append(np.log(z.astype(complex)) * rate_hz)
    return out


def candidates(b: Batch, fx: Fixed, max_order: int):
    """Find the stable physical poles of the body residuals by LSCE.

    (a, w) of the poles that recur across the orders 2..2 max_order + 6, and every candidate
    as (order, f_n, zeta) for the stabilization diagram.
    """
    rate = 1.0 / (b.t[0, 1] - b.t[0, 0])
    k = max(1, int(rate / LSCE_RATE_HZ + 1e-6))
    records = [fx.f0[i, :b.lens[i]:k] for i in range(b.t.shape[0])]
    rate /= k
    diagram = []
    orders = range(2, 2 * max_order + 8, 2)
    for p, poles in zip(orders, lsce_poles(records, rate, orders)):
        for s in poles:
            fn, z = natural(s.real, abs(s.imag))
            if s.imag > 0 and FN_MIN_HZ <= fn <= min(FN_MAX_HZ, rate / 2.5) and 0 < z < ZETA_MAX:
                diagram.append((p, float(fn), float(z)))
    stable = []
    for p, fn, z in diagram:
        others = {q for q, g, _ in diagram if q != p and abs(g / fn - 1) <= STABLE_REL}
        if len(others) >= 2 and not any(abs(fn / g - 1) <= STABLE_REL for g, _ in stable):
            stable.append((fn, z))
    return [pole(fn, z) for fn, z in stable], tuple(diagram)


def grid():
    """Give the scan's poles (a, w).

    f_n log-spaced FN_MIN_HZ..FN_MAX_HZ (3 % apart), zeta in GRID_ZETAS.
    """
    fns = np.exp(np.arange(np.log(FN_MIN_HZ), np.log(FN_MAX_HZ), np.log(1.03)))
    return np.array([pole(fn, z) for fn in fns for z in GRID_ZETAS])


@dataclass(frozen=True)
class Candidates:
    """The scan's candidate poles on a batch's common sample grid, made once an estimate.

    x: each candidate's two columns e^{a t} sin w t, e^{a t} cos w t (n, 2 C); cum: the
    running sums of their 2x2 Gram matrices over the grid (n, C, 2, 2).
    """

    poles: NDArray[np.float64]     # (C, 2) rows a, w
    x: NDArray[np.float64]
    cum: NDArray[np.float64]


def candidate_columns(b: Batch, poles) -> Candidates:
    """Give the scan's candidates: the grid's (cached per sample interval) and poles."""
    n = b.t.shape[1]
    dt = float(f'{np.median(b.t[:, 1] - b.t[:, 0]):.9g}')
    g = _grid_columns(dt, -(-n // 256) * 256)
    c = _columns(np.asarray(poles, dtype=float).reshape(-1, 2), dt, n)
    return Candidates(np.vstack([g.poles, c.poles]), np.hstack([g.x[:n], c.x]),
                      np.concatenate([g.cum[:n], c.cum], axis=1))


@functools.lru_cache(maxsize=4)
def _grid_columns(dt: float, n: int) -> Candidates:
    return _columns(grid(), dt, n)


def _columns(c, dt: float, n: int) -> Candidates:
    e = np.exp(np.outer(np.arange(n) * dt, c[:, 0] + 1j * c[:, 1]))       # (n, C)
    x = np.stack([e.imag, e.real], axis=-1)                              # (n, C, 2)
    return Candidates(c, x.reshape(n, -1), np.cumsum(x[..., :, None] * x[..., None, :], axis=0))


def scan(b: Batch, fx: Fixed, shared, cand: Candidates) -> int:
    """Find the candidate pole that, added to the shared poles (rows a, w), helps most.

    Its index: for each candidate, the residual's projection on its two columns orthogonalised
    against the current basis, all candidates at once on the windows' common sample grid.
    """
    r, _, basis = project(b, fx, shared, basis=True)
    N, m, n = basis.shape
    p = (basis.reshape(N * m, n) @ cand.x).reshape(N, m, -1, 2)
    g = (r @ cand.x).reshape(N, -1, 2)                 # x'r (r is orthogonal to the basis)
    cum = cand.cum[b.lens - 1]                         # (N, C, 2, 2): each window's x'x
    s, c = p[..., 0], p[..., 1]
    a = cum[..., 0, 0] - np.einsum('imc,imc->ic', s, s)       # the 2x2 Gram matrix of the
    o = cum[..., 0, 1] - np.einsum('imc,imc->ic', s, c)       # columns orthogonalised
    d = cum[..., 1, 1] - np.einsum('imc,imc->ic', c, c)
    a, d = a + 1e-12 * (a + d), d + 1e-12 * (a + d)
    g0, g1 = g[..., 0], g[..., 1]
    gain = (d * g0 * g0 - 2.0 * o * g0 * g1 + a * g1 * g1) / (a * d - o * o)
    return int(np.argmax(gain.sum(axis=0)))


# --- the polish --------------------------------------------------------------------------------

def _bounds(shared):
    lo = np.tile([-TWO_PI * FN_MAX_HZ, TWO_PI * FN_MIN_HZ * 0.5], len(shared))
    hi = np.tile([0.0, TWO_PI * FN_MAX_HZ * 1.2], len(shared))
    return lo, hi


def polish(b: Batch, fx: Fixed, shared, iterations=POLISH_ITERATIONS):
    """Polish the shared poles (rows a, w) by Levenberg-Marquardt.

    Amplitudes by variable projection, done at SEARCH_STOP (compiled:
    grf_modal.fit.shared_kernels.polish_shared); (shared, residual (N, n)).
    """
    shared = _c(shared, (0, 2)).reshape(-1, 2)
    if not shared.size:
        return shared, fx.f0
    lo, hi = _bounds(shared)
    return kernels.polish_shared(b.t, b.lens, fx.q, fx.f0, shared, iterations, SEARCH_STOP,
                                 lo, hi)


def pole_se(a, w, cov2):
    """Give the standard errors of (f_n, zeta) of a pole (a, w) of covariance cov2."""
    mag = np.hypot(a, w)
    dfn = np.array([a, w]) / (mag * TWO_PI)
    dz = np.array([-1.0 / mag + a * a / mag ** 3, a * w / mag ** 3])
    return (float(np.sqrt(max(dfn @ cov2 @ dfn, 0.0))),
            float(np.sqrt(max(dz @ cov2 @ dz, 0.0))))


# --- each stance's own pole 1 and overdamped rate ---------------------------------------------

OWN_LO = np.array([-TWO_PI * 15.0, TWO_PI * 0.5, -3000.0])     # a1, w1, a_od bounds
OWN_HI = np.array([0.0, TWO_PI * 15.0, -1.0])


def refine_own(b: Batch, own, a_od, shared, iterations: int = 6, stop: float = OWN_STOP,
               log_rate: bool = False):
    """Fit each stance's pole 1 (a1, w1) and overdamped rate, the shared poles fixed.

    Levenberg-Marquardt, each stance its own system of up to 3x3 (compiled:
    grf_modal.fit.shared_kernels.own_fit), until a step lowers its residual by at most stop
    times its variance a sample; with log_rate the rate moves as ln(-a_od). own None: pole 1
    is shared (the first row of shared) and only the rates move. (own, a_od), each None where
    it was.
    """
    N = b.t.shape[0]
    shared = _c(shared, (0, 2)).reshape(-1, 2)
    has_own = own is not None
    o = own if has_own else np.tile(shared[0], (N, 1))
    o, od = kernels.own_fit(b.t, b.f, b.lens, _c(o, (N, 2)), has_own, _c(a_od, (N,)),
                            a_od is not None, log_rate, shared if has_own else shared[1:],
                            iterations, stop, OWN_LO, OWN_HI)
    return (o if has_own else None), (od if a_od is not None else None)


# --- the joint polish: shared poles and every stance's own parameters at once ----------------

@dataclass(frozen=True)
class Joint:
    """A jointly polished runner model.

    own (N, 2) and a_od (N,) (None where the model has none), the shared poles (S, 2), the
    residual (N, n) and the cluster-robust covariance (2 S, 2 S) of the shared poles' (a, w),
    every stance's own parameters profiled out.
    """

    own: NDArray[np.float64] | None
    a_od: NDArray[np.float64] | None
    shared: NDArray[np.float64]
    r: NDArray[np.float64]
    cov: NDArray[np.float64]


def _own_jacobian(b: Batch, own, a_od, shared, r, q):
    """Kaufman's Jacobian (N, k, n) of the residual in each stance's own pole 1 and rate.

    The amplitudes of the whole model from its orthonormal basis q (N, m, n): the columns X
    lie in q's span, so q X' c = q (f - r) gives them.
    """
    N, n = b.t.shape
    mask = np.arange(n)[None, :] < b.lens[:, None]
    cols, d_own = [], []
    if own is not None:
        e = np.exp(own[:, :1] * b.t) * mask
        s, c = e * np.sin(own[:, 1:] * b.t), e * np.cos(own[:, 1:] * b.t)
        cols += [s, c]
    if a_od is not None:
        cols.append(np.exp(a_od[:, None] * b.t) * mask)
    cols.append(mask.astype(float))
    for a, w in shared:
        e = np.exp(a * b.t) * mask
        cols += [e * np.sin(w * b.t), e * np.cos(w * b.t)]
    X = np.stack(cols, axis=1)                                      # (N, m, n)
    coef = np.linalg.solve(q @ X.transpose(0, 2, 1), q @ (b.f - r)[..., None])[..., 0]
    if own is not None:
        A, B = coef[:, :1], coef[:, 1:2]
        d_own += [b.t * (A * s + B * c), b.t * (A * c - B * s)]
    if a_od is not None:
        j = 2 if own is not None else 0
        d_own.append(b.t * coef[:, j:j + 1] * X[:, j])
    d = np.stack(d_own, axis=1) if d_own else np.zeros((N, 0, n))
    return -(d - (d @ q.transpose(0, 2, 1)) @ q)


@dataclass(frozen=True)
class _Normal:
    """The normal equations' blocks of one Jacobian: own (o) and shared (s) parameters.

    Per stance A_oo (N, k, k), A_os (N, k, 2 S), g_o (N, k), g_s (N, 2 S); A_ss (2 S, 2 S)
    summed over stances. Made once a Jacobian: every damping and bound tried reuses them.
    """

    A_oo: NDArray[np.float64]
    A_os: NDArray[np.float64]
    g_o: NDArray[np.float64]
    g_s: NDArray[np.float64]
    A_ss: NDArray[np.float64]


def _normal(Jo, Js, r) -> _Normal:
    JoT, JsT = Jo.transpose(0, 2, 1), Js.transpose(0, 2, 1)
    S2 = Js.shape[1]
    flat = Js.transpose(1, 0, 2).reshape(S2, -1)
    return _Normal(Jo @ JoT, Jo @ JsT, (Jo @ r[..., None])[..., 0],
                   (Js @ r[..., None])[..., 0], flat @ flat.T)


def _schur(nq: _Normal, lam: float, free=None):
    """Give the damped normal equations with every stance's own parameters eliminated.

    free (N, k): the own parameters that may move (the others held where they are). (Schur
    complement (2 S, 2 S), its right-hand side, each stance's profile score (N, 2 S)).
    Every stance's own parameters are fitted anew at the step (joint_fit), not stepped.
    """
    k = nq.A_oo.shape[1]
    A_oo, A_os, g_o = nq.A_oo, nq.A_os, nq.g_o
    if free is not None:
        f = free.astype(float)
        A_oo, A_os, g_o = A_oo * f[:, :, None] * f[:, None, :], A_os * f[..., None], g_o * f
    d_o = np.maximum(np.einsum('ijj->ij', A_oo), 1e-30)
    held = np.eye(k) * (~free)[:, None, :] if free is not None else 0.0
    M = np.linalg.inv(A_oo + lam * np.eye(k) * d_o[:, None, :] + held) if k else A_oo
    MA = M @ A_os                                                   # (N, k, 2 S)
    S = nq.A_ss - np.einsum('iks,ikt->st', A_os, MA)
    S += lam * np.diag(np.maximum(np.diag(nq.A_ss), 1e-30))
    h = nq.g_s - np.einsum('iks,ik->is', MA, g_o)
    return S, -h.sum(axis=0), h


def joint_fit(b: Batch, own, a_od, shared, iterations: int = 30) -> Joint:
    """Polish the shared poles, every stance's own pole 1 and overdamped rate profiled out.

    Levenberg-Marquardt on the shared poles of the profile: at each trial of them, every
    stance's own parameters are fitted anew (refine_own, each its own damping, warm-started),
    the step from the normal equations of all parameters with the own ones eliminated by a
    Schur complement (as bundle adjustment does); an own parameter at its bound is held there
    in the step. Done once a step lowers the residual by at most JOINT_STOP times its
    variance a sample. The rate is fitted also from each of OD_STARTS at the start, each
    stance keeping its best. One damping for all (the joint Levenberg-Marquardt this
    replaced) spent most of its 30 steps on the stances whose overdamped rate the data hardly
    fix, and stopped up to 95 variances short. own (N, 2) and a_od (N,) may be None (pole 1
    shared, no overdamped term).
    """
    shared = np.asarray(shared, dtype=float).reshape(-1, 2)
    N, S = b.t.shape[0], shared.shape[0]
    lo_s, hi_s = _bounds(shared)
    which = ([0, 1] if own is not None else []) + ([2] if a_od is not None else [])
    lo_o, hi_o = OWN_LO[which], OWN_HI[which]

    def state(o, od, x_s):
        r, Js, q = project(b, fixed(b, o, od), x_s.reshape(-1, 2), jacobian=True, basis=True)
        return o, od, r, Js, q, float(np.sum(r * r))

    def profile(o, od, x_s):
        return state(*refine_own(b, o, od, x_s.reshape(-1, 2), PROFILE_ITERATIONS, JOINT_STOP,
                                 True), x_s)

    def normal(st, x_s):
        o, od, r, Js, q, _ = st
        return _normal(_own_jacobian(b, o, od, x_s.reshape(-1, 2), r, q), Js, r)

    def inside(st):                  # (N, k): the own parameters off their bounds
        parts = ([st[0]] if st[0] is not None else []) + \
            ([st[1][:, None]] if st[1] is not None else [])
        x = np.concatenate(parts, axis=1) if parts else np.zeros((N, 0))
        tol = 1e-9 * np.maximum(np.abs(lo_o), np.abs(hi_o))
        return (x > lo_o + tol) & (x < hi_o - tol)

    x_s = np.clip(shared.ravel(), lo_s, hi_s)
    st = profile(own, a_od, x_s)
    if a_od is not None:            # the rate's other valleys: each stance keeps its best
        o, od, cost = st[0], st[1], np.sum(st[2] ** 2, axis=1)
        for start in OD_STARTS:
            o_k, od_k = refine_own(b, own, np.full(N, start), x_s.reshape(-1, 2),
                                   PROFILE_ITERATIONS, JOINT_STOP, True)
            cost_k = np.sum(project(b, fixed(b, o_k, od_k), x_s.reshape(-1, 2))[0] ** 2, axis=1)
            better = cost_k < cost
            o = np.where(better[:, None], o_k, o) if o is not None else None
            od, cost = np.where(better, od_k, od), np.where(better, cost_k, cost)
        st = state(o, od, x_s)
    lam = 1e-3
    for _ in range(iterations if S else 0):
        nq, free = normal(st, x_s), inside(st)
        for _ in range(8):
            Sm, rhs, _ = _schur(nq, lam, free)
            t_s = np.clip(x_s + np.linalg.solve(Sm, rhs), lo_s, hi_s)
            trial = profile(st[0], st[1], t_s)
            if trial[5] < st[5]:
                break
            lam *= 8.0
        else:
            break
        done = st[5] - trial[5] <= JOINT_STOP * trial[5] / b.n
        x_s, st, lam = t_s, trial, max(lam / 5.0, 1e-9)
        if done:
            break
    cov = np.zeros((2 * S, 2 * S))
    if S:
        Sm, _, h = _schur(normal(st, x_s), 0.0)
        bread = np.linalg.pinv(Sm)
        cov = bread @ (h.T @ h * (N / max(N - 1, 1))) @ bread
    return Joint(st[0], st[1], x_s.reshape(-1, 2), st[2], cov)


def bic(r, k: int, n: int) -> float:
    """BIC of residuals r over n samples with k parameters: n ln(RSS / n) + k ln n."""
    return n * np.log(max(float(np.sum(r * r)), 1e-300) / n) + k * np.log(n)


def fit_shared(b, own, a_od, shared, rounds: int = 2):
    """Polish the shared poles and each stance's pole 1 in turn; (own, a_od, shared, r)."""
    fx = fixed(b, own, a_od)
    shared, r = polish(b, fx, shared)
    for _ in range(rounds):
        own, a_od = refine_own(b, own, a_od, shared)
        fx = fixed(b, own, a_od)
        shared, r = polish(b, fx, shared)
    return own, a_od, shared, r
