"""The runner model's inner loops, compiled with numba: a foot's stances, one at a time.

grf_modal.fit.shared_poles' padded batch (stamps t and forces f of N stances, rows of length
n, the first lens[i] samples of row i inside its window) goes through these without the ~50
numpy calls an evaluation of the batch costs in Python. Each stance's columns are
orthonormalised by modified Gram-Schmidt, twice (as accurate as Householder for these few
columns); a column that is numerically in the span of the ones before it is dropped.

* fixed_basis -- each stance's own columns (pole 1, the overdamped term, the offset): their
  basis and the force they leave;
* project_shared -- the shared poles beside them: the residual and Kaufman's Jacobian in the poles;
* polish_shared -- the shared poles by Levenberg-Marquardt on project_shared;
* own_fit -- each stance's pole 1 and overdamped rate (or the rate alone) by
  Levenberg-Marquardt, the shared poles fixed.
"""
from __future__ import annotations

import math

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True, error_model='numpy')
DROP = 1e-10             # a column whose norm falls below this share of its own is dropped


@_jit
def _dot(a, b, L):
    acc = 0.0
    for k in range(L):
        acc += a[k] * b[k]
    return acc


@_jit
def _axpy(c, x, y, L):
    """y[:L] -= c x[:L]."""
    for k in range(L):
        y[k] -= c * x[k]


@_jit
def _orthonormalise(X, L, Q, start, m):
    """Orthonormalise columns start..m of X (rows of X: columns) against Q[:start] and each other.

    Into Q (the same layout); Gram-Schmidt, again where a pass cancelled most of the column
    (twice is enough). Returns R (m, m): its rows from start on (a dropped column has a zero
    Q row and R diagonal).
    """
    R = np.zeros((m, m))
    v = np.empty(L)
    for j in range(start, m):
        v[:] = X[j, :L]
        norm = math.sqrt(_dot(v, v, L))
        norm0 = norm
        for _ in range(2):
            before = norm
            for k in range(j):
                c = _dot(Q[k], v, L)
                R[k, j] += c
                _axpy(c, Q[k], v, L)
            norm = math.sqrt(_dot(v, v, L))
            if norm > 0.5 * before:
                break
        if norm <= DROP * max(norm0, 1e-300):
            Q[j, :L] = 0.0
            continue
        R[j, j] = norm
        for k in range(L):
            Q[j, k] = v[k] / norm
    return R


@_jit
def _pole_columns(t, L, a, w, X, col):
    """X[col] = e^{a t} sin w t, X[col + 1] = e^{a t} cos w t at t[:L].

    On a uniform grid from 0 by the recurrence of e^{(a + i w) t} (one complex product a
    sample), else directly.
    """
    dt = t[1] - t[0] if L > 1 else 0.0
    uniform = L > 2 and t[0] == 0.0 and abs((t[L - 1] - t[0]) - (L - 1) * dt) <= 1e-9 * dt * L
    if not uniform:
        for k in range(L):
            e = math.exp(a * t[k])
            X[col, k] = e * math.sin(w * t[k])
            X[col + 1, k] = e * math.cos(w * t[k])
        return
    e = math.exp(a * dt)
    sr, si = e * math.cos(w * dt), e * math.sin(w * dt)
    zr, zi = 1.0, 0.0
    for k in range(L):
        X[col, k] = zi
        X[col + 1, k] = zr
        zr, zi = zr * sr - zi * si, zr * si + zi * sr


@_jit
def _back(R, qf, lo, m):
    """Solve R[lo:, lo:] c = qf[lo:] (a dropped column: 0); c (m,), zeros below lo."""
    coef = np.zeros(m)
    for j in range(m - 1, lo - 1, -1):
        if R[j, j] > 0.0:
            acc = qf[j]
            for k in range(j + 1, m):
                acc -= R[j, k] * coef[k]
            coef[j] = acc / R[j, j]
    return coef


@_jit
def _residual(Q, f, L, lo, m, res, qf):
    """Set res to f minus its projection on Q[lo:m] (Q[:lo] already out of f); fill qf."""
    res[:L] = f[:L]
    for j in range(lo, m):
        qf[j] = _dot(Q[j], res, L)
        _axpy(qf[j], Q[j], res, L)


@_jit
def _spd_solve(M, b, k):
    """Solve M x = b for a small symmetric positive definite M (Cholesky, in place of M).

    No LAPACK: the build stays free of scipy. A non-positive pivot gives a zero step.
    """
    x = b.copy()
    for j in range(k):
        d = M[j, j]
        for q in range(j):
            d -= M[j, q] * M[j, q]
        if d <= 0.0:
            return np.zeros(k)
        M[j, j] = math.sqrt(d)
        for i in range(j + 1, k):
            acc = M[i, j]
            for q in range(j):
                acc -= M[i, q] * M[j, q]
            M[i, j] = acc / M[j, j]
    for i in range(k):                      # L y = b
        for q in range(i):
            x[i] -= M[i, q] * x[q]
        x[i] /= M[i, i]
    for i in range(k - 1, -1, -1):          # L' x = y
        for q in range(i + 1, k):
            x[i] -= M[q, i] * x[q]
        x[i] /= M[i, i]
    return x


@_jit
def fixed_basis(t, f, lens, own, has_own, a_od, has_od):
    """Each stance's own columns orthonormalised; (basis (N, m0, n), the force they leave).

    The columns: pole 1 (own[i] = a, w; if has_own), e^{a_od[i] t} (if has_od), 1. The basis
    is stored column by column (row j of basis[i]: column j).
    """
    N, n = t.shape
    m0 = (2 if has_own else 0) + (1 if has_od else 0) + 1
    Q = np.zeros((N, m0, n))
    f0 = np.zeros((N, n))
    X = np.zeros((m0, n))
    qf = np.zeros(m0)
    res = np.zeros(n)
    for i in range(N):
        L = lens[i]
        col = 0
        if has_own:
            _pole_columns(t[i], L, own[i, 0], own[i, 1], X, 0)
            col = 2
        if has_od:
            for k in range(L):
                X[col, k] = math.exp(a_od[i] * t[i, k])
            col += 1
        X[col, :L] = 1.0
        _orthonormalise(X, L, Q[i], 0, m0)
        _residual(Q[i], f[i], L, 0, m0, res, qf)
        f0[i, :L] = res[:L]
    return Q, f0


@_jit
def project_shared(t, lens, Q0, f0, shared, jacobian, basis):
    """Give the residual (N, n) of the shared poles (rows a, w) beside each stance's basis.

    Amplitudes by least squares; with jacobian, Kaufman's Jacobian (N, 2 S, n) of the
    residual in the poles' (a, w), column by column; with basis, each stance's orthonormal
    basis of its fixed and shared columns (N, m0 + 2 S, n), column by column (each empty
    without).
    """
    N, n = t.shape
    m0 = Q0.shape[1]
    S = shared.shape[0]
    m = m0 + 2 * S
    r = np.zeros((N, n))
    J = np.zeros((N if jacobian else 0, 2 * S, n))
    B = np.zeros((N if basis else 0, m, n))
    X = np.zeros((m, n))
    Q = np.zeros((m, n))
    qf = np.zeros(m)
    res = np.zeros(n)
    d = np.zeros(n)
    for i in range(N):
        L = lens[i]
        Q[:m0, :] = Q0[i]
        for s in range(S):
            _pole_columns(t[i], L, shared[s, 0], shared[s, 1], X, m0 + 2 * s)
        R = _orthonormalise(X, L, Q, m0, m)
        _residual(Q, f0[i], L, m0, m, res, qf)
        r[i, :L] = res[:L]
        if basis:
            B[i, :, :L] = Q[:, :L]
        if not jacobian:
            continue
        coef = _back(R, qf, m0, m)
        for s in range(S):
            sn, cn = X[m0 + 2 * s], X[m0 + 2 * s + 1]
            cs, cc = coef[m0 + 2 * s], coef[m0 + 2 * s + 1]
            for which in range(2):
                for k in range(L):
                    if which == 0:
                        d[k] = t[i, k] * (sn[k] * cs + cn[k] * cc)     # d/da of the model
                    else:
                        d[k] = t[i, k] * (cn[k] * cs - sn[k] * cc)     # d/dw
                for j in range(m):
                    _axpy(_dot(Q[j], d, L), Q[j], d, L)
                for k in range(L):
                    J[i, 2 * s + which, k] = -d[k]
    return r, J, B


@_jit
def _own_state(t, f0, L, x, has_own, has_od, log_rate, X, Q, mf, m, res, qf):
    """Fill rows mf..m of X and Q, res and qf at own parameters x (a1, w1, rate); R.

    The moving columns (pole 1 with has_own, the overdamped term with has_od; the rate is
    a_od, or ln(-a_od) with log_rate) orthonormalised against the fixed ones in Q[:mf], whose
    projection f0 has left.
    """
    col = mf
    if has_own:
        _pole_columns(t, L, x[0], x[1], X, col)
        col += 2
    if has_od:
        a_od = -math.exp(x[2]) if log_rate else x[2]
        for j in range(L):
            X[col, j] = math.exp(a_od * t[j])
    R = _orthonormalise(X, L, Q, mf, m)
    _residual(Q, f0, L, mf, m, res, qf)
    return R


@_jit
def _own_fixed(t, f, L, x, has_own, shared, X, Q, mf, f0, qf):
    """Orthonormalise a stance's fixed columns into Q[:mf]; f0: the force they leave.

    The shared poles, pole 1 at x (a1, w1) without has_own, the offset.
    """
    S = shared.shape[0]
    for s in range(S):
        _pole_columns(t, L, shared[s, 0], shared[s, 1], X, 2 * s)
    if not has_own:
        _pole_columns(t, L, x[0], x[1], X, 2 * S)
    X[mf - 1, :L] = 1.0
    _orthonormalise(X, L, Q, 0, mf)
    _residual(Q, f, L, 0, mf, f0, qf)


@_jit
def own_fit(t, f, lens, own, has_own, a_od, has_od, log_rate, shared, iterations, tol, lo, hi):
    """Fit each stance's pole 1 (a1, w1) and overdamped rate, the shared poles fixed.

    Levenberg-Marquardt, each stance its own system of up to 3x3 and damping (from 1e-3, / 5
    on a step that lowers its residual, x 8 on one that does not), at most iterations steps,
    done once a step lowers the residual by at most tol times its variance a sample; bounds
    lo, hi (a1, w1, a_od) by clipping. With log_rate the overdamped rate moves as ln(-a_od),
    where its Gauss-Newton model holds over decades of rate. Without has_own, pole 1 stays
    where own has it (a shared pole 1) and only the rate moves. The columns that do not move
    (the shared poles, the offset) are orthonormalised once a stance. Returns (own (N, 2),
    a_od (N,)).
    """
    N, n = t.shape
    S = shared.shape[0]
    free = np.zeros(3, dtype=np.int64)          # the parameters that move
    p = 0
    if has_own:
        free[0], free[1], p = 0, 1, 2
    if has_od:
        free[p] = 2
        p += 1
    mf = 2 * S + 1 + (0 if has_own else 2)      # the fixed columns, then the moving ones
    m = mf + p
    own_out = own.copy()
    od_out = a_od.copy()
    X, Q, Xt, Qt = np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, n))
    f0, res, rest, qf, qft = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(m), np.zeros(m)
    D = np.zeros((3, n))
    x, trial = np.zeros(3), np.zeros(3)
    A, g = np.zeros((p, p)), np.zeros(p)
    lo_x, hi_x = lo.copy(), hi.copy()
    if log_rate:
        lo_x[2], hi_x[2] = math.log(-hi[2]), math.log(-lo[2])
    for i in range(N if p else 0):
        L = lens[i]
        x[0], x[1] = own[i, 0], own[i, 1]
        if has_od:
            x[2] = min(max(a_od[i], lo[2]), hi[2])
            if log_rate:
                x[2] = math.log(-x[2])
        _own_fixed(t[i], f[i], L, x, has_own, shared, X, Q, mf, f0, qf)
        Qt[:mf] = Q[:mf]
        R = _own_state(t[i], f0, L, x, has_own, has_od, log_rate, X, Q, mf, m, res, qf)
        cost = _dot(res, res, L)
        lam = 1e-3
        for _ in range(iterations):
            coef = _back(R, qf, mf, m)
            for j in range(L):
                if has_own:
                    D[0, j] = t[i, j] * (X[mf, j] * coef[mf] + X[mf + 1, j] * coef[mf + 1])
                    D[1, j] = t[i, j] * (X[mf + 1, j] * coef[mf] - X[mf, j] * coef[mf + 1])
                if has_od:         # d/d ln(-a_od) = a_od d/d a_od
                    D[p - 1, j] = t[i, j] * X[m - 1, j] * coef[m - 1] * \
                        (-math.exp(x[2]) if log_rate else 1.0)
            for c in range(p):
                for j in range(m):
                    _axpy(_dot(Q[j], D[c], L), Q[j], D[c], L)
            for a in range(p):              # J = -D: A = J'J, g = J'r
                g[a] = -_dot(D[a], res, L)
                for b in range(p):
                    A[a, b] = _dot(D[a], D[b], L)
            M = A.copy()
            for c in range(p):
                M[c, c] += lam * max(A[c, c], 1e-30)
            step = _spd_solve(M, -g, p)
            trial[:] = x
            for c in range(p):
                j = free[c]
                trial[j] = min(max(x[j] + step[c], lo_x[j]), hi_x[j])
            Rt = _own_state(t[i], f0, L, trial, has_own, has_od, log_rate, Xt, Qt, mf, m,
                            rest, qft)
            ct = _dot(rest, rest, L)
            if ct < cost:
                done = cost - ct <= tol * ct / L
                x[:] = trial
                R, cost = Rt, ct
                X, Xt = Xt, X
                Q, Qt = Qt, Q
                res, rest = rest, res
                qf, qft = qft, qf
                lam /= 5.0
                if done:
                    break
            else:
                lam *= 8.0
        own_out[i, 0], own_out[i, 1] = x[0], x[1]
        if has_od:
            od_out[i] = -math.exp(x[2]) if log_rate else x[2]
    return own_out, od_out


@_jit
def polish_shared(t, lens, Q0, f0, shared, iterations, tol, lo, hi):
    """Polish the shared poles (rows a, w) beside each stance's basis by Levenberg-Marquardt.

    Amplitudes by variable projection (project_shared); damping from 1e-3 on the normal
    equations' diagonal, / 5 on a step that lowers the residual, x 8 (up to 8 times) on one
    that does not; at most iterations steps, done once a step lowers the residual by at most
    tol times its variance a sample; bounds lo, hi (2 S,) by clipping. Returns (shared (S, 2),
    residual (N, n)).
    """
    N, n = t.shape
    P = 2 * shared.shape[0]
    samples = 0
    for i in range(N):
        samples += lens[i]
    x = np.empty(P)
    for p in range(P):
        x[p] = min(max(shared.ravel()[p], lo[p]), hi[p])
    r, J, _ = project_shared(t, lens, Q0, f0, x.reshape(-1, 2), True, False)
    cost = _sum_sq(r, lens)
    lam = 1e-3
    A, g, M, trial = np.zeros((P, P)), np.zeros(P), np.zeros((P, P)), np.zeros(P)
    for _ in range(iterations):
        A[:] = 0.0
        g[:] = 0.0
        for i in range(N):
            L = lens[i]
            for p in range(P):
                g[p] += _dot(J[i, p], r[i], L)
                for q in range(p + 1):
                    A[p, q] += _dot(J[i, p], J[i, q], L)
        for p in range(P):
            for q in range(p):
                A[q, p] = A[p, q]
        moved = False
        for _ in range(8):
            M[:] = A
            for p in range(P):
                M[p, p] += lam * (A[p, p] if A[p, p] > 0.0 else 1.0)
            step = _spd_solve(M, -g, P)
            for p in range(P):
                trial[p] = min(max(x[p] + step[p], lo[p]), hi[p])
            rt, _, _ = project_shared(t, lens, Q0, f0, trial.reshape(-1, 2), False, False)
            ct = _sum_sq(rt, lens)
            if ct < cost:
                moved = True
                break
            lam *= 8.0
        if not moved:
            break
        done = cost - ct <= tol * ct / samples
        x[:] = trial
        lam /= 5.0
        cost, r = ct, rt
        if done:
            break
        _, J, _ = project_shared(t, lens, Q0, f0, x.reshape(-1, 2), True, False)
    return x.reshape(-1, 2).copy(), r


@_jit
def _sum_sq(r, lens):
    acc = 0.0
    for i in range(r.shape[0]):
        acc += _dot(r[i], r[i], lens[i])
    return acc
