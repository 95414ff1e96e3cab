"""Shared poles over many records: the numerical machinery of the runner model.

A foot's stances as one padded batch; variable projection of the shared poles beside each
stance's fixed columns (Kaufman's Jacobian); candidate poles by least-squares complex
exponential (LSCE) over all records and by a scan; a Levenberg-Marquardt polish of the shared
poles and one of each stance's own pole 1 and overdamped rate, all stances at once; the
cluster-robust covariance. grf_modal.model.runner puts them together.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

TWO_PI = 2.0 * np.pi
RUNNER_RATE_HZ = 500.0        # samples above this rate are thinned for the estimate
LSCE_RATE_HZ = 400.0          # rate of the linear prediction (poles up to FN_MAX_HZ)
FN_MIN_HZ, FN_MAX_HZ = 6.0, 150.0     # where shared poles are looked for
ZETA_MAX = 0.6                # a shared pole more damped than this is not a mode
STABLE_REL = 0.03             # a candidate recurs at another order within this of its f_n
POLISH_ITERATIONS = 8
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
    mask: NDArray[np.float64]     # (N, n) 1 inside the window
    n: int                        # samples in all
    grid: NDArray[np.float64] | None = None   # (n,) the stamps of every row, if they share them


def thin(t, f, rate_hz):
    """Keep every k-th sample, k the whole ratio of the window's rate to rate_hz."""
    rate = (t.size - 1) / (t[-1] - t[0]) if t[-1] > t[0] else rate_hz
    k = max(1, int(rate / rate_hz + 1e-6))
    return t[::k], f[::k]


def batch(windows, rate_hz=RUNNER_RATE_HZ) -> Batch:
    thinned = [thin(t, f, rate_hz) for t, f in windows]
    n = max(t.size for t, _ in thinned)
    tt, ff, mm = (np.zeros((len(thinned), n)) for _ in range(3))
    for i, (t, f) in enumerate(thinned):
        tt[i, :t.size], ff[i, :t.size], mm[i, :t.size] = t, f, 1.0
    longest = tt[int(np.argmax(mm.sum(axis=1)))]
    dt = longest[1] - longest[0] if n > 1 else 0.0
    common = dt > 0 and np.all(np.abs(tt - longest) * mm <= 1e-9 * dt)
    return Batch(tt, ff, mm, int(mm.sum()), longest.copy() if common else None)


def _exp_columns(t, poles):
    """(N, n, 2 P) columns e^{a t} sin w t, e^{a t} cos w t of poles (N, P) complex a + i w."""
    e = np.exp(poles[:, None, :] * t[..., None])
    out = np.empty(t.shape + (2 * poles.shape[1],))
    out[..., 0::2], out[..., 1::2] = e.imag, e.real
    return out


def _shared_columns(b: Batch, shared):
    """Give the (N, n, 2 S) masked columns of the shared poles (rows a, w).

    Computed once on the windows' common grid where they share one.
    """
    s = shared[:, 0] + 1j * shared[:, 1]
    if b.grid is not None:
        return _exp_columns(b.grid[None], s[None])[0][None] * b.mask[..., None]
    return _exp_columns(b.t, np.broadcast_to(s, (b.t.shape[0], s.size))) * b.mask[..., None]


@dataclass(frozen=True)
class Fixed:
    """The columns that the polish does not move, orthonormalised.

    Each stance's own pole 1 (or none), its overdamped term (or none), its offset; f0 the
    force they leave.
    """

    q: NDArray[np.float64]        # (N, n, m0)
    f0: NDArray[np.float64]       # (N, n)


def fixed(b: Batch, own, a_od) -> Fixed:
    cols = [] if own is None else [_exp_columns(b.t, (own[:, 0] + 1j * own[:, 1])[:, None])]
    if a_od is not None:
        cols.append(np.exp(a_od[:, None] * b.t)[..., None])
    cols.append(np.ones(b.t.shape + (1,)))
    q, _ = np.linalg.qr(np.concatenate(cols, axis=-1) * b.mask[..., None])
    return Fixed(q, b.f - _along(q, b.f))


def _along(q, v):
    """Project v (N, n) or (N, n, k) onto the columns q (N, n, m), stance by stance."""
    m = v[..., None] if v.ndim == 2 else v
    out = q @ (q.transpose(0, 2, 1) @ m)
    return out[..., 0] if v.ndim == 2 else out


def project(b: Batch, fx: Fixed, shared, jacobian: bool = False):
    """Give the residual (N, n) of the shared poles (rows a, w) beside the fixed columns.

    The amplitudes by least squares; with jacobian, also Kaufman's Jacobian (N, n, 2 S) of the
    residual in the poles (else None).
    """
    shared = np.asarray(shared, dtype=float).reshape(-1, 2)
    if not shared.size:
        return fx.f0, (np.empty(fx.f0.shape + (0,)) if jacobian else None)
    raw = _shared_columns(b, shared)
    xs = raw - _along(fx.q, raw)
    q1, r1 = np.linalg.qr(xs)
    qf = q1.transpose(0, 2, 1) @ fx.f0[..., None]
    r = fx.f0 - (q1 @ qf)[..., 0]
    if not jacobian:
        return r, None
    coef = np.linalg.solve(r1, qf)[..., 0]                     # (N, 2 S) amplitudes
    s_, c_ = raw[..., 0::2], raw[..., 1::2]
    cs, cc = coef[:, None, 0::2], coef[:, None, 1::2]
    tt = b.t[..., None]
    d = np.empty(xs.shape)
    d[..., 0::2] = tt * (s_ * cs + c_ * cc)                    # d/da of the model
    d[..., 1::2] = tt * (c_ * cs - s_ * cc)                    # d/dw
    d = d - _along(fx.q, d)
    d = d - _along(q1, d)
    return r, -d


def n_params(n_stances: int, n_shared: int, own_varies: bool, overdamped: bool) -> int:
    """Count every parameter of the trial's model.

    The shared poles' (a, w), each stance's pole 1 (when it varies) and overdamped rate, and
    each stance's amplitudes.
    """
    per_stance = 2 * (n_shared + 1) + 1 + (2 if overdamped else 0) + (2 if own_varies else 0)
    return 2 * n_shared + (0 if own_varies else 2) + n_stances * per_stance


# --- candidate poles: LSCE over all stances ---------------------------------------------------

def lsce_poles(records, rate_hz: float, order: int) -> NDArray[np.complex128]:
    """Poles (1/s, complex) of one linear prediction of `order` shared by all records.

    The least-squares complex exponential method: every record r(n) = -sum_j c_j r(n - j),
    the same c for all, solved as one stacked least squares; its roots z give the poles
    rate_hz ln z.
    """
    rows, rhs = [], []
    for r in records:
        if r.size <= 2 * order:
            continue
        h = np.lib.stride_tricks.sliding_window_view(r, order + 1)
        rows.append(h[:, :-1][:, ::-1])
        rhs.append(h[:, -1])
    if not rows:
        return np.array([], dtype=complex)
    c, *_ = np.linalg.lstsq(np.vstack(rows), -np.concatenate(rhs), rcond=None)
    z = np.roots(np.r_[1.0, c])
    z = z[np.abs(z) > 0]
    return np.log(z.astype(complex)) * rate_hz


def candidates(b: Batch, fx: Fixed, max_order: int):
    """Find the stable physical poles of the body residuals by LSCE.

    (a, w) of the poles that recur across the orders 2..2 max_order + 6, and every candidate
    as (order, f_n, zeta) for the stabilization diagram.
    """
    rate = 1.0 / (b.t[0, 1] - b.t[0, 0])
    k = max(1, int(rate / LSCE_RATE_HZ + 1e-6))
    records = [fx.f0[i, :int(b.mask[i].sum()):k] for i in range(b.t.shape[0])]
    rate /= k
    diagram = []
    for p in range(2, 2 * max_order + 8, 2):
        for s in lsce_poles(records, rate, p):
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


def scan(b: Batch, fx: Fixed, shared, candidates) -> int:
    """Find the candidate pole (rows a, w) that, added to the shared poles, helps most.

    Its index: for each candidate, the residual's projection on its two columns orthogonalised
    against the current basis, all candidates at once on the windows' common sample grid.
    """
    r, _ = project(b, fx, shared)
    N, n = b.t.shape
    basis = fx.q
    if len(shared):
        xs = _shared_columns(b, np.asarray(shared).reshape(-1, 2))
        q1, _ = np.linalg.qr(xs - _along(fx.q, xs))
        basis = np.concatenate([fx.q, q1], axis=-1)
    m = basis.shape[-1]
    c = np.asarray(candidates)
    stamps = np.arange(n) * float(np.median(b.t[:, 1] - b.t[:, 0]))
    e = np.exp(np.outer(stamps, c[:, 0] + 1j * c[:, 1]))                # (n, C)
    x = np.stack([e.imag, e.real], axis=-1).reshape(n, -1)             # (n, 2 C)
    p = (basis.transpose(0, 2, 1).reshape(N * m, n) @ x).reshape(N, m, -1, 2)
    g = (r @ x).reshape(N, -1, 2)                                       # x'r (r is orthogonal
    outer = np.einsum('nca,ncb->ncab', x.reshape(n, -1, 2), x.reshape(n, -1, 2))  # to basis)
    cum = np.cumsum(outer, axis=0)
    ends = b.mask.sum(axis=1).astype(int) - 1
    gram = cum[ends] - np.einsum('imca,imcb->icab', p, p)               # (N, C, 2, 2)
    gram += 1e-12 * np.trace(gram, axis1=-2, axis2=-1)[..., None, None] * np.eye(2)
    sol = np.linalg.solve(gram, g[..., None])[..., 0]
    return int(np.argmax(np.sum(g * sol, axis=(0, 2))))


# --- the polish --------------------------------------------------------------------------------

def _bounds(shared):
    lo = np.tile([-TWO_PI * FN_MAX_HZ, TWO_PI * FN_MIN_HZ * 0.5], len(shared))
    hi = np.tile([0.0, TWO_PI * FN_MAX_HZ * 1.2], len(shared))
    return lo, hi


def polish(b: Batch, fx: Fixed, shared, iterations=POLISH_ITERATIONS):
    """Polish the shared poles (rows a, w) by Levenberg-Marquardt.

    Amplitudes by variable projection; (shared, residual (N, n), Jacobian (N, n, 2 S)).
    """
    x = np.asarray(shared, dtype=float).ravel().copy()
    lo, hi = _bounds(x.reshape(-1, 2))
    x = np.clip(x, lo, hi)
    r, J = project(b, fx, x, jacobian=True)
    cost = float(np.sum(r * r))
    lam = 1e-3
    for _ in range(iterations):
        Jf = J.reshape(-1, x.size)
        A = Jf.T @ Jf
        g = Jf.T @ r.ravel()
        d = np.diag(A).copy()
        d[d <= 0] = 1.0
        for _ in range(8):
            trial = np.clip(x + np.linalg.solve(A + lam * np.diag(d), -g), lo, hi)
            rt, _ = project(b, fx, trial)
            ct = float(np.sum(rt * rt))
            if ct < cost:
                break
            lam *= 8.0
        else:
            break
        x, lam, done = trial, lam / 5.0, cost - ct <= 1e-10 * cost
        cost = ct
        r, J = project(b, fx, x, jacobian=True)
        if done:
            break
    return x.reshape(-1, 2), r, J


def robust_cov(r, J):
    """Cluster-robust (over stances) covariance of the shared poles' (a, w)."""
    bread = np.linalg.pinv(np.einsum('inj,ink->jk', J, J))
    g = np.einsum('inj,in->ij', J, r)               # each stance's score
    n_st = r.shape[0]
    meat = g.T @ g * (n_st / max(n_st - 1, 1))
    return bread @ meat @ bread


def pole_se(a, w, cov2):
    """Give the standard errors of (f_n, zeta) of a pole (a, w) of covariance cov2."""
    mag = np.hypot(a, w)
    dfn = np.array([a, w]) / (mag * TWO_PI)
    dz = np.array([-1.0 / mag + a * a / mag ** 3, a * w / mag ** 3])
    return (float(np.sqrt(max(dfn @ cov2 @ dfn, 0.0))),
            float(np.sqrt(max(dz @ cov2 @ dz, 0.0))))


# --- each stance's own pole 1 and overdamped rate ---------------------------------------------

def refine_own(b: Batch, own, a_od, shared, iterations: int = 6):
    """Fit each stance's pole 1 (a1, w1) and overdamped rate, the shared poles fixed.

    Levenberg-Marquardt, all stances at once (each its own 2x2 or 3x3 system); (own, a_od).
    """
    own = own.copy()
    a_od = None if a_od is None else a_od.copy()
    shared = np.asarray(shared, dtype=float).reshape(-1, 2)
    N = own.shape[0]
    lo = np.array([-TWO_PI * 15.0, TWO_PI * 0.5, -3000.0])
    hi = np.array([0.0, TWO_PI * 15.0, -1.0])
    k = 3 if a_od is not None else 2

    def state(o, od):
        poles = np.concatenate([(o[:, 0] + 1j * o[:, 1])[:, None],
                                np.broadcast_to(shared[:, 0] + 1j * shared[:, 1],
                                                (N, shared.shape[0]))], axis=1)
        cols = [_exp_columns(b.t, poles)]
        if od is not None:
            cols.append(np.exp(od[:, None] * b.t)[..., None])
        cols.append(np.ones(b.t.shape + (1,)))
        X = np.concatenate(cols, axis=-1) * b.mask[..., None]
        q, rr = np.linalg.qr(X)
        qf = q.transpose(0, 2, 1) @ b.f[..., None]
        r = b.f - (q @ qf)[..., 0]
        return X, q, rr, qf, r

    def cost(r):
        return np.sum(r * r, axis=1)

    lam = np.full(N, 1e-3)
    X, q, rr, qf, r = state(own, a_od)
    c0 = cost(r)
    for _ in range(iterations):
        coef = np.linalg.solve(rr, qf)[..., 0]
        s_, c_ = X[..., 0], X[..., 1]
        d = np.empty(b.t.shape + (k,))
        d[..., 0] = b.t * (s_ * coef[:, None, 0] + c_ * coef[:, None, 1])
        d[..., 1] = b.t * (c_ * coef[:, None, 0] - s_ * coef[:, None, 1])
        if k == 3:
            d[..., 2] = b.t * X[..., -2] * coef[:, None, -2]
        J = -(d - _along(q, d))
        A = J.transpose(0, 2, 1) @ J
        g = (J.transpose(0, 2, 1) @ r[..., None])[..., 0]
        diag = np.maximum(np.einsum('ijj->ij', A), 1e-30)
        x = np.concatenate([own, a_od[:, None]], axis=1) if k == 3 else own
        step = np.linalg.solve(A + lam[:, None, None] * (np.eye(k) * diag[:, None, :]),
                               -g[..., None])[..., 0]
        trial = np.clip(x + step, lo[:k], hi[:k])
        o_t = trial[:, :2]
        od_t = trial[:, 2] if k == 3 else None
        moved = state(o_t, od_t)
        ct = cost(moved[-1])
        better = ct < c0
        lam = np.where(better, lam / 5.0, lam * 8.0)
        if not better.any():
            continue
        own = np.where(better[:, None], o_t, own)
        if k == 3:
            a_od = np.where(better, od_t, a_od)
        # each stance's state is its own: the accepted ones keep their trial's
        X, q, rr, qf, r = (np.where(better.reshape((N,) + (1,) * (old.ndim - 1)), new, old)
                           for new, old in zip(moved, (X, q, rr, qf, r)))
        c0 = np.where(better, ct, c0)
    return own, a_od


def bic(r, k: int, n: int) -> float:
    """BIC of residuals r over n samples with k parameters: n ln(RSS / n) + k ln n."""
    return n * np.log(max(float(np.sum(r * r)), 1e-300) / n) + k * np.log(n)


def fit_shared(b, own, a_od, shared, rounds: int = 2):
    """Polish the shared poles and each stance's pole 1 in turn; (own, a_od, shared, r, J)."""
    fx = fixed(b, own, a_od)
    shared, r, J = polish(b, fx, shared)
    for _ in range(rounds):
        own, a_od = refine_own(b, own, a_od, shared)
        fx = fixed(b, own, a_od)
        shared, r, J = polish(b, fx, shared)
    return own, a_od, shared, r, J
