"""Compiled variable projection for sums of damped oscillations, exponentials and a constant.

The exponentials decay; these are the building blocks of Eq. (126).

Model, for n_osc oscillating and n_exp exponential terms (oscillating terms first):

    y(t) ~ sum_k e^{a_k t} (A_k sin w_k t + B_k cos w_k t) + sum_j C_j e^{b_j t} + E

The nonlinear parameters are theta = (a_1, w_1, ..., a_n, w_n, b_1, ..., b_m) (1/s, rad/s); the
linear coefficients (A_1, B_1, ..., C_1, ..., E) are eliminated by least squares at every theta
(Golub & Pereyra), through the column-equilibrated normal equations and a Cholesky factor, and
the Jacobian of the projected residual is Kaufman's. Box bounds enter through the MINUIT/lmfit
sine transform, theta = lo + (hi - lo)(sin u + 1)/2.

The Levenberg-Marquardt loop follows MINPACK's lmder in its scaling (the largest column norms
seen so far) and convergence tests (ftol on the actual and predicted relative reduction, xtol on
the scaled step, gtol on the cosine between residual and Jacobian columns), with Nielsen's
damping update. It is compiled with numba (cached on disk after the first call): one evaluation
on a 200-sample stance costs a few microseconds, where the same steps through numpy and scipy
cost ~100 us of call overhead.

Arrays of basis columns are stored transposed, (columns, samples), so that every product is a
set of contiguous dot products, summed in vector lanes. No BLAS is called: numba's products call
scipy's, whose import cost every fitting process ~0.15 s, for matrices of six rows. On uniformly
sampled times (``dt > 0``) the columns come from the recurrence
e^{(a+iw)(t+dt)} = e^{(a+iw)t} e^{(a+iw)dt}, re-anchored every ANCHOR samples (the relative error
stays below ~1e-13); otherwise every sample is evaluated directly.
"""
from __future__ import annotations

import numba
import numpy as np

from grf_modal.fit.terms import CONST
from grf_modal.fit.terms import OSC

RIDGE = 1e-12       # added to the unit diagonal of an equilibrated Gram matrix that is singular
ANCHOR = 64         # samples between direct evaluations of the column recurrence

_jit = numba.njit(cache=True, nogil=True, error_model='numpy')
# Sums over samples in vector lanes (their order is not a sequential sum's: results differ from
# one at rounding level, and are the same on every run of one build).
_lanes = numba.njit(cache=True, nogil=True, error_model='numpy', fastmath={'reassoc'})


@_lanes
def _dot(x, y):
    """sum_i x_i y_i."""
    s = 0.0
    for i in range(x.size):
        s += x[i] * y[i]
    return s


@_jit
def _gram(a, out):
    """Compute out = a a^T (a: rows of samples)."""
    for p in range(a.shape[0]):
        for q in range(p + 1):
            out[p, q] = out[q, p] = _dot(a[p], a[q])
    return out


@_jit
def _cross(a, b, out):
    """Compute out = a b^T."""
    for p in range(a.shape[0]):
        for q in range(b.shape[0]):
            out[p, q] = _dot(a[p], b[q])
    return out


@_jit
def _times(a, x, out):
    """Compute out = a x."""
    for p in range(a.shape[0]):
        out[p] = _dot(a[p], x)
    return out


@_jit
def _columns(t, dt, theta, n_osc, n_exp, phi):
    """Fill phi (2 n_osc + n_exp + 1, n) with the basis at theta; dt > 0: t is uniform."""
    for k in range(n_osc + n_exp):
        if k < n_osc:
            _term(t, dt, complex(theta[2 * k], theta[2 * k + 1]), True, phi, 2 * k)
        else:
            _term(t, dt, complex(theta[n_osc + k], 0.0), False, phi, n_osc + k)
    phi[phi.shape[0] - 1, :] = 1.0


@_jit
def _term(t, dt, lam, osc, rows, row):
    """Write e^{lam t} into the basis rows of one term.

    e^{lam t} into rows[row] (its imaginary part, and the real part into rows[row + 1], when
    osc) or rows[row] (the real part). On a uniform t (dt > 0), from the recurrence z(t + 4 dt)
    = z(t) e^{4 lam dt} in four interleaved chains (independent products overlap in the
    processor), re-anchored every ANCHOR samples.
    """
    n = t.size
    if dt <= 0.0:
        for i in range(n):
            _put(rows, row, osc, i, np.exp(lam * t[i]))
        return
    s1 = np.exp(lam * dt)
    s2 = s1 * s1
    s3, s4 = s2 * s1, s2 * s2
    for start in range(0, n, ANCHOR):
        z0 = np.exp(lam * t[start])
        z1, z2, z3 = z0 * s1, z0 * s2, z0 * s3
        stop = min(n, start + ANCHOR)
        i = start
        while i + 3 < stop:
            _put(rows, row, osc, i, z0)
            _put(rows, row, osc, i + 1, z1)
            _put(rows, row, osc, i + 2, z2)
            _put(rows, row, osc, i + 3, z3)
            z0, z1, z2, z3 = z0 * s4, z1 * s4, z2 * s4, z3 * s4
            i += 4
        while i < stop:
            _put(rows, row, osc, i, z0)
            z0 *= s1
            i += 1


@_jit
def _put(rows, row, osc, i, z):
    if osc:
        rows[row, i] = z.imag
        rows[row + 1, i] = z.real
    else:
        rows[row, i] = z.real


@_jit
def _factor_scaled(gram, d, low):
    """Cholesky-factor the equilibrated Gram matrix D gram D into low.

    Cholesky factor, into low, of D gram D with D = diag(d); with a ridge where that matrix is
    singular. Returns False if it is not positive even so.
    """
    m = gram.shape[0]
    for ridge in (0.0, RIDGE):
        ok = True
        for j in range(m):
            s = gram[j, j] * d[j] * d[j] + ridge
            for k in range(j):
                s -= low[j, k] * low[j, k]
            if not s > 0.0:
                ok = False
                break
            low[j, j] = np.sqrt(s)
            for i in range(j + 1, m):
                s = gram[i, j] * d[i] * d[j]
                for k in range(j):
                    s -= low[i, k] * low[j, k]
                low[i, j] = s / low[j, j]
        if ok:
            return True
    return False


@_jit
def _factor(gram, low, d):
    """_factor_scaled with D = diag(gram)^(-1/2) (into d): the equilibrated factor."""
    for i in range(gram.shape[0]):
        d[i] = 1.0 / np.sqrt(max(gram[i, i], 1e-300))
    return _factor_scaled(gram, d, low)


@_jit
def _forward(low, d, b, z):
    """Solve z = L^(-1) D b."""
    for i in range(b.size):
        s = d[i] * b[i]
        for k in range(i):
            s -= low[i, k] * z[k]
        z[i] = s / low[i, i]


@_jit
def _solve(low, d, b, x):
    """Solve x = gram^(-1) b from _factor's low and d: D (L L^T)^(-1) D b."""
    m = b.size
    _forward(low, d, b, x)
    for i in range(m - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, m):
            s -= low[k, i] * x[k]
        x[i] = s / low[i, i]
    for i in range(m):
        x[i] *= d[i]


@_jit
def _evaluate(t, dt, y, theta, n_osc, n_exp, phi):
    """Evaluate the basis at theta and solve for its linear coefficients.

    Basis at theta into phi; returns (residual y - phi^T coef, its sum of squares, coef,
    Cholesky factor and scaling of the equilibrated Gram matrix, ok).
    """
    _columns(t, dt, theta, n_osc, n_exp, phi)
    m = phi.shape[0]
    low, d, coef = np.empty((m, m)), np.empty(m), np.empty(m)
    ok = _factor(_gram(phi, np.empty((m, m))), low, d)
    _solve(low, d, _times(phi, y, np.empty(m)), coef)
    r = y.copy()
    for k in range(m):
        c, row = coef[k], phi[k]
        for i in range(r.size):
            r[i] -= c * row[i]
    cost = _dot(r, r)
    return r, cost, coef, low, d, ok and np.isfinite(cost)


@_jit
def _derivatives(t, phi, coef, n_osc, n_exp):
    """Differentiate the model at fixed coefficients: V, shape (p, n).

    V (p, n): V[l] = (d phi / d theta_l)^T coef, the derivative of the model phi^T coef at
    fixed coefficients.
    """
    p = 2 * n_osc + n_exp
    v = np.empty((p, t.size))
    for k in range(n_osc):
        ca, cb = coef[2 * k], coef[2 * k + 1]
        for i in range(t.size):
            s, c = phi[2 * k, i], phi[2 * k + 1, i]
            v[2 * k, i] = t[i] * (ca * s + cb * c)
            v[2 * k + 1, i] = t[i] * (ca * c - cb * s)
    for j in range(n_exp):
        cc = coef[2 * n_osc + j]
        for i in range(t.size):
            v[2 * n_osc + j, i] = t[i] * cc * phi[2 * n_osc + j, i]
    return v


@_jit
def _projected(phi, v, low, d):
    """(phi V^T (m, p), G^(-1) phi V^T (m, p)), G = phi phi^T from _factor's low and d."""
    m, p = phi.shape[0], v.shape[0]
    ptv = _cross(phi, v, np.empty((m, p)))
    sol = np.empty((m, p))
    b, x = np.empty(m), np.empty(m)
    for col in range(p):
        for k in range(m):
            b[k] = ptv[k, col]
        _solve(low, d, b, x)
        for k in range(m):
            sol[k, col] = x[k]
    return ptv, sol


@_jit
def _kaufman(t, phi, coef, low, d, n_osc, n_exp):
    """Kaufman's Jacobian of the projected residual, shape (p, n).

    The residual is r = y - phi^T coef, differentiated w.r.t. theta: -(I - P) V^T, transposed,
    with P the projection on the columns of phi^T.
    """
    v = _derivatives(t, phi, coef, n_osc, n_exp)
    _, sol = _projected(phi, v, low, d)
    jac = np.empty_like(v)
    for col in range(v.shape[0]):
        row, vcol = jac[col], v[col]
        for i in range(t.size):
            row[i] = -vcol[i]
        for k in range(phi.shape[0]):
            s, phik = sol[k, col], phi[k]
            for i in range(t.size):
                row[i] += s * phik[i]
    return jac


@_jit
def _normal_equations(t, phi, coef, low, d, n_osc, n_exp, r, scale):
    """Form the normal equations of the Kaufman Jacobian without forming the Jacobian.

    (J^T J, J^T r) of the Kaufman Jacobian J = -(I - P) V^T with row l of J^T scaled by
    scale[l] (the chain rule of the bound transform), without forming J: P is a projection, so
    J^T J = V V^T - (phi V^T)^T G^(-1) phi V^T, and the projected residual r is orthogonal to
    the columns, so J^T r = -V r.
    """
    v = _derivatives(t, phi, coef, n_osc, n_exp)
    ptv, sol = _projected(phi, v, low, d)
    p = v.shape[0]
    jtj = _gram(v, np.empty((p, p)))
    grad = _times(v, r, np.empty(p))
    for a in range(p):
        grad[a] *= -scale[a]
        for b in range(a + 1):
            inner = 0.0
            for k in range(phi.shape[0]):
                inner += ptv[k, a] * sol[k, b]
            jtj[a, b] = jtj[b, a] = (jtj[a, b] - inner) * scale[a] * scale[b]
    return jtj, grad


@_jit
def residual(t, dt, y, theta, n_osc, n_exp):
    """Return the projected residual y - phi^T coef (n,) at theta."""
    phi = np.empty((2 * n_osc + n_exp + 1, t.size))
    return _evaluate(t, dt, y, theta, n_osc, n_exp, phi)[0]


@_jit
def residual_jacobian(t, dt, y, theta, n_osc, n_exp):
    """Residual, explicit Kaufman Jacobian and coefficients at theta.

    (residual y - phi^T coef (n,), Kaufman Jacobian (p, n), coef (m,)) at theta: the explicit
    Jacobian, the reference that the normal equations (formed without it) are tested against.
    """
    phi = np.empty((2 * n_osc + n_exp + 1, t.size))
    r, _, coef, low, d, _ = _evaluate(t, dt, y, theta, n_osc, n_exp, phi)
    return r, _kaufman(t, phi, coef, low, d, n_osc, n_exp), coef


@_jit
def _with_prior(jtj, grad, cost, theta, slope, mu, w):
    """Add the prior residuals w (theta - mu) to (J^T J, J^T r, |r|^2); slope = d theta / d u."""
    jp = w * slope
    rp = w * (theta - mu)
    for i in range(theta.size):
        jtj[i, i] += jp[i] * jp[i]
    return jtj, grad + jp * rp, cost + np.sum(rp * rp)


@_jit
def levenberg_marquardt(t, dt, y, n_osc, n_exp, theta0, lo, hi, max_nfev, ftol, xtol, gtol,
                        mu_prior, w_prior):
    """Bounded VarPro least squares from theta0, with optional prior residuals.

    theta0 lies strictly inside [lo, hi]; the prior residuals w_prior (theta - mu_prior) are
    appended (w_prior = 0: none).

    Returns (theta, coef, cost, nfev, converged); cost is the augmented sum of squares (N^2).
    """
    p, m = theta0.size, 2 * n_osc + n_exp + 1
    half = 0.5 * (hi - lo)
    u = np.arcsin(np.minimum(np.maximum((theta0 - lo) / half - 1.0, -1.0), 1.0))
    theta = lo + half * (np.sin(u) + 1.0)
    phi = np.empty((m, t.size))
    r, cost, coef, low, d, ok = _evaluate(t, dt, y, theta, n_osc, n_exp, phi)
    nfev = 1
    if not ok:
        return theta, coef, np.inf, nfev, False
    jtj, grad = _normal_equations(t, phi, coef, low, d, n_osc, n_exp, r, half * np.cos(u))
    jtj, grad, cost = _with_prior(jtj, grad, cost, theta, half * np.cos(u), mu_prior, w_prior)
    diag = np.sqrt(np.maximum(np.diag(jtj), 1e-300))
    mu = 1e-3                   # Marquardt damping, relative to the scaling diag**2
    nu = 2.0
    low_p, d_p, step = np.empty((p, p)), np.empty(p), np.empty(p)
    converged = False
    while nfev < max_nfev:
        cosines = np.abs(grad) / (np.sqrt(np.diag(jtj)) + 1e-300)
        if np.max(cosines) <= gtol * np.sqrt(cost):
            converged = True
            break
        damped = jtj.copy()
        for i in range(p):
            damped[i, i] += mu * diag[i] * diag[i]
        if not _factor(damped, low_p, d_p):
            mu *= nu
            nu *= 2.0
            continue
        _solve(low_p, d_p, -grad, step)
        u_new = u + step
        theta_new = lo + half * (np.sin(u_new) + 1.0)
        r_new, cost_new, coef_new, low_new, d_new, ok_new = _evaluate(
            t, dt, y, theta_new, n_osc, n_exp, phi)
        cost_new += np.sum((w_prior * (theta_new - mu_prior)) ** 2)
        nfev += 1
        # Reductions of |r|^2, relative to it: actual, and predicted by the linear model.
        pred = -np.sum(step * grad) + mu * np.sum((diag * step) ** 2)
        rel_pred = pred / cost if cost > 0.0 else 0.0
        rel_act = (cost - cost_new) / cost if (ok_new and cost > 0.0) else -1.0
        ratio = rel_act / rel_pred if rel_pred > 0.0 else 0.0
        small_step = np.sqrt(np.sum((diag * step) ** 2)) <= xtol * (
            np.sqrt(np.sum((diag * u) ** 2)) + xtol)
        if ok_new and cost_new < cost:
            u, theta, r, cost, coef = u_new, theta_new, r_new, cost_new, coef_new
            jtj, grad = _normal_equations(t, phi, coef, low_new, d_new, n_osc, n_exp, r,
                                          half * np.cos(u))
            jtj, grad, _ = _with_prior(jtj, grad, 0.0, theta, half * np.cos(u), mu_prior,
                                       w_prior)
            diag = np.maximum(diag, np.sqrt(np.maximum(np.diag(jtj), 1e-300)))
            mu *= max(1.0 / 3.0, 1.0 - (2.0 * ratio - 1.0) ** 3)
            nu = 2.0
        else:
            mu *= nu
            nu *= 2.0
        if (abs(rel_act) <= ftol and rel_pred <= ftol and ratio <= 2.0) or small_step:
            converged = True
            break
    return theta, coef, cost, nfev, converged


@_jit
def inside(theta, lo, hi, margin):
    """Move theta at least margin (a share of the box) inside [lo, hi].

    theta moved at least margin (a share of the box) inside [lo, hi]: on a bound the sine
    transform's slope is zero and LM cannot move.
    """
    gap = margin * (hi - lo)
    return np.minimum(np.maximum(theta, lo + gap), hi - gap)


@_jit
def multistart(t, dt, y, n_osc, n_exp, starts, lo, hi, margin, probe_nfev, max_nfev, refine,
               tol, mu_prior, w_prior):
    """Run levenberg_marquardt from every row of starts, then refine the best.

    levenberg_marquardt from every row of starts, each moved margin (a share of the box) inside
    [lo, hi], with probe_nfev evaluations; refine: the lowest-cost run, unless it has
    converged, runs on from there (moved inside again) with max_nfev. One call, not one per
    start: the per-call overhead of a compiled function is ~5 us.

    Returns (theta, coef, cost, converged) of the best, the evaluations of all runs, and every
    run's theta (k, p) and cost (k,).
    """
    k, p = starts.shape
    thetas, costs = np.empty((k, p)), np.empty(k)
    nfev, best = 0, 0
    coef, ok = np.empty(0), False
    for i in range(k):
        th, c, cost, n, conv = levenberg_marquardt(t, dt, y, n_osc, n_exp,
                                                   inside(starts[i], lo, hi, margin), lo, hi,
                                                   probe_nfev, tol, tol, tol, mu_prior,
                                                   w_prior)
        thetas[i], costs[i] = th, cost
        nfev += n
        if i == 0 or cost < costs[best]:
            best, coef, ok = i, c, conv
    theta, cost = thetas[best].copy(), costs[best]
    if refine and not ok:
        theta, coef, cost, n, ok = levenberg_marquardt(t, dt, y, n_osc, n_exp,
                                                       inside(theta, lo, hi, margin), lo, hi,
                                                       max_nfev, tol, tol, tol, mu_prior,
                                                       w_prior)
        nfev += n
    return theta, coef, cost, ok, nfev, thetas, costs


@_jit
def screen(t, dt, y, kinds, cand, counts):
    """Projected residual sum of squares of every basis in a product of per-term candidates.

    kinds (T,): OSC, EXP or CONST per term; cand (T, C, 2): each term's candidate (a, w), or
    (a, -) for EXP; counts (T,): candidates per term. Returns the costs in C order of the
    product (last term fastest, as numpy.unravel_index counts); inf where a basis is singular.

    Each candidate's columns are built once, and of their Gram matrix only the blocks a basis
    can use: between different terms, and within a term each candidate's own columns.
    """
    n_terms, n = kinds.size, t.size
    width = np.where(kinds == OSC, 2, 1)
    offset = np.zeros(n_terms + 1, dtype=np.int64)
    for a in range(n_terms):
        offset[a + 1] = offset[a] + counts[a] * width[a]
    cols = np.empty((offset[n_terms], n))
    for a in range(n_terms):
        for c in range(counts[a]):
            g = offset[a] + c * width[a]
            if kinds[a] == CONST:
                cols[g] = 1.0
            else:
                _term(t, dt, complex(cand[a, c, 0], cand[a, c, 1] if kinds[a] == OSC else 0.0),
                      kinds[a] == OSC, cols, g)
    rhs = _times(cols, y, np.empty(offset[n_terms]))
    gram = np.empty((offset[n_terms], offset[n_terms]))    # only the blocks a basis uses are set
    for a in range(n_terms):
        for c in range(counts[a]):
            g = offset[a] + c * width[a]
            for i in range(g, g + width[a]):
                for k in range(i, g + width[a]):
                    gram[i, k] = gram[k, i] = _dot(cols[i], cols[k])
        for b in range(a + 1, n_terms):
            for i in range(offset[a], offset[a + 1]):
                for k in range(offset[b], offset[b + 1]):
                    gram[i, k] = gram[k, i] = _dot(cols[i], cols[k])
    n_rows = 1
    for a in range(n_terms):
        n_rows *= counts[a]
    m = np.sum(width)
    idx = np.empty((n_rows, m), dtype=np.int64)
    digit = np.zeros(n_terms, dtype=np.int64)
    for row in range(n_rows):
        j = 0
        for a in range(n_terms):
            for w in range(width[a]):
                idx[row, j] = offset[a] + digit[a] * width[a] + w
                j += 1
        for a in range(n_terms - 1, -1, -1):
            digit[a] += 1
            if digit[a] < counts[a]:
                break
            digit[a] = 0
    return screen_costs(gram, rhs, np.sum(y * y), idx)


@_jit
def screen_costs(gram_u, rhs_u, yy, idx):
    """Projected residual sum of squares of every candidate basis.

    gram_u, rhs_u: Gram matrix and right-hand side of all distinct columns (u^T u, u^T y);
    yy = y^T y; idx (K, m): the columns of each candidate basis (inf where it is singular).
    The columns are equilibrated once; a basis then costs one factor and one forward
    substitution: cost = y^T y - |L^(-1) D rhs|^2. Both go row by row, so a basis keeps the
    rows of the previous one while its leading columns are the same (in a product's order
    only the last terms change from one basis to the next).
    """
    k_rows, m = idx.shape
    d_u = np.empty(gram_u.shape[0])
    for i in range(d_u.size):
        d_u[i] = 1.0 / np.sqrt(max(gram_u[i, i], 1e-300))
    out = np.empty(k_rows)
    low, z, d = np.empty((m, m)), np.empty(m), np.empty(m)
    valid = 0              # leading rows of low and z that are the previous basis's, unridged
    for k in range(k_rows):
        same = 0
        while same < valid and idx[k, same] == idx[k - 1, same]:
            same += 1
        valid = _factor_rows(gram_u, rhs_u, d_u, idx[k], d, low, z, same, 0.0)
        if valid < m:
            if _factor_rows(gram_u, rhs_u, d_u, idx[k], d, low, z, 0, RIDGE) < m:
                out[k] = np.inf
                continue
            valid = 0
        cost = 0.0
        for i in range(m):
            cost += z[i] * z[i]
        out[k] = yy - cost
    return out


@_jit
def _factor_rows(gram_u, rhs_u, d_u, cols, d, low, z, start, ridge):
    """Factor rows start onwards of the Cholesky factor of D G D.

    Rows start.. of the Cholesky factor of D G D (G the Gram matrix of the columns cols, D
    their equilibration, ridge added to its diagonal) and of z = L^(-1) D rhs, the rows before
    start being in place; _factor_scaled and _forward by rows. Returns the number of rows done:
    all of them, or the row whose pivot was not positive.
    """
    for i in range(start, cols.size):
        ci = cols[i]
        d[i] = d_u[ci]
        for j in range(i):
            s = gram_u[ci, cols[j]] * d[i] * d[j]
            for k in range(j):
                s -= low[i, k] * low[j, k]
            low[i, j] = s / low[j, j]
        s = gram_u[ci, ci] * d[i] * d[i] + ridge
        for k in range(i):
            s -= low[i, k] * low[i, k]
        if not s > 0.0:
            return i
        low[i, i] = np.sqrt(s)
        s = d[i] * rhs_u[ci]
        for k in range(i):
            s -= low[i, k] * z[k]
        z[i] = s / low[i, i]
    return cols.size
