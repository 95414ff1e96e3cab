"""The compiled variable-projection kernels against direct numpy computations."""
import numpy as np
import pytest

from grf_modal.fit import varpro
from grf_modal.fit.terms import CONST
from grf_modal.fit.terms import EXP
from grf_modal.fit.terms import OSC

RATE = 1000.0
THETA = np.array([-2.0, 2 * np.pi * 3.5, -40.0, 2 * np.pi * 17.0, -60.0])   # a1 w1 a2 w2 a3
COEF = np.array([900.0, -300.0, 250.0, 120.0, 400.0, 800.0])              # A1 B1 A2 B2 C3 E
NONE = np.zeros(5)                                                          # no prior


def basis(t, theta):
    """Direct numpy columns (n, 6) of two oscillating terms, one exponential, a constant."""
    a1, w1, a2, w2, a3 = theta
    return np.column_stack([np.exp(a1 * t) * np.sin(w1 * t), np.exp(a1 * t) * np.cos(w1 * t),
                            np.exp(a2 * t) * np.sin(w2 * t), np.exp(a2 * t) * np.cos(w2 * t),
                            np.exp(a3 * t), np.ones_like(t)])


def stance(n=260):
    t = np.arange(n) / RATE
    return t, basis(t, THETA) @ COEF


def test_column_recurrence_equals_direct_evaluation_over_a_long_window():
    """2000 uniform samples: the recurrence (dt > 0) and direct evaluation (dt = 0) agree to
    1e-12 of the largest column value."""
    t = np.arange(2000) / RATE
    rec, direct = np.empty((6, t.size)), np.empty((6, t.size))
    varpro._columns(t, 1.0 / RATE, THETA, 2, 1, rec)
    varpro._columns(t, 0.0, THETA, 2, 1, direct)
    np.testing.assert_allclose(direct, basis(t, THETA).T, rtol=0, atol=1e-13)
    assert np.max(np.abs(rec - direct)) <= 1e-12


def test_projection_recovers_the_linear_coefficients_exactly():
    t, y = stance()
    r, jac, coef = varpro.residual_jacobian(t, 1.0 / RATE, y, THETA, 2, 1)
    np.testing.assert_allclose(coef, COEF, rtol=1e-8)
    assert np.max(np.abs(r)) < 1e-8 * np.max(np.abs(y))


def test_kaufman_jacobian_equals_finite_differences_where_the_residual_vanishes():
    """At the true theta of noise-free data Kaufman's Jacobian is the exact one; central
    differences of the projected residual agree to 1e-5 of the column norm."""
    t, y = stance()
    _, jac, _ = varpro.residual_jacobian(t, 1.0 / RATE, y, THETA, 2, 1)
    for k in range(THETA.size):
        h = 1e-6 * max(1.0, abs(THETA[k]))
        up, down = THETA.copy(), THETA.copy()
        up[k] += h
        down[k] -= h
        fd = (varpro.residual_jacobian(t, 1.0 / RATE, y, up, 2, 1)[0]
              - varpro.residual_jacobian(t, 1.0 / RATE, y, down, 2, 1)[0]) / (2 * h)
        assert np.linalg.norm(jac[k] - fd) <= 1e-5 * np.linalg.norm(fd)


def test_normal_equations_equal_those_of_the_explicit_jacobian_on_noisy_data():
    """J^T J and J^T r are formed without J (V V^T less the projected part, -V r): on noisy
    data away from the optimum they equal the products of the explicit Kaufman Jacobian, with
    the bound transform's row scaling, to 1e-7 of sqrt(diag x diag) and 1e-9 of |J_l| |r|."""
    rng = np.random.default_rng(5)
    t, y = stance()
    y = y + rng.normal(0, 20.0, y.size)
    theta = THETA * np.array([1.3, 0.8, 0.5, 1.2, 2.0])
    scale = rng.uniform(0.1, 2.0, THETA.size)
    phi = np.empty((6, t.size))
    r, _, coef, low, d, ok = varpro._evaluate(t, 1.0 / RATE, y, theta, 2, 1, phi)
    jtj, grad = varpro._normal_equations(t, phi, coef, low, d, 2, 1, r, scale)
    jac = varpro._kaufman(t, phi, coef, low, d, 2, 1) * scale[:, None]
    exact = jac @ jac.T
    size = np.sqrt(np.outer(np.diag(exact), np.diag(exact)))
    assert ok and np.max(np.abs(jtj - exact) / size) <= 1e-7
    assert np.all(np.abs(grad - jac @ r) <= 1e-9 * np.linalg.norm(jac, axis=1)
                  * np.linalg.norm(r))


def test_screen_costs_equal_direct_least_squares_for_every_product_row():
    rng = np.random.default_rng(3)
    t, y = stance()
    y = y + rng.normal(0, 5.0, y.size)
    cand = np.zeros((4, 3, 2))
    cand[0] = [(-1.0, 20.0), (-3.0, 25.0), (0.0, 18.0)]
    cand[1, :2] = [(-30.0, 100.0), (-50.0, 110.0)]
    cand[2, :3, 0] = [-20.0, -60.0, -150.0]
    counts = np.array([3, 2, 3, 1])
    kinds = np.array([OSC, OSC, EXP, CONST])
    costs = varpro.screen(t, 1.0 / RATE, y, kinds, cand, counts)
    assert costs.shape == (18,)
    for row, (i, j, k) in enumerate(np.ndindex(3, 2, 3)):
        theta = np.array([*cand[0, i], *cand[1, j], cand[2, k, 0]])
        phi = basis(t, theta)
        resid = y - phi @ np.linalg.lstsq(phi, y, rcond=None)[0]
        assert costs[row] == pytest.approx(resid @ resid, rel=1e-7)


def test_a_singular_basis_is_ridged_and_the_next_basis_factored_afresh():
    """Mode 2 screened with mode 1's own (a, w) among its candidates: that basis repeats two
    columns (singular: its factor takes the ridge, its cost is the projection on the other
    columns); the bases before and after it, which share its leading columns, are exact."""
    rng = np.random.default_rng(4)
    t, y = stance()
    y = y + rng.normal(0, 5.0, y.size)
    cand = np.zeros((3, 3, 2))
    cand[0, 0] = (-2.0, 2 * np.pi * 3.5)
    cand[1] = [(-40.0, 2 * np.pi * 17.0), (-2.0, 2 * np.pi * 3.5), (-30.0, 2 * np.pi * 25.0)]
    kinds, counts = np.array([OSC, OSC, CONST]), np.array([1, 3, 1])
    costs = varpro.screen(t, 1.0 / RATE, y, kinds, cand, counts)
    for row in range(3):
        a1, w1 = cand[0, 0]
        a2, w2 = cand[1, row]
        phi = np.column_stack([np.exp(a1 * t) * np.sin(w1 * t), np.exp(a1 * t) * np.cos(w1 * t),
                               np.exp(a2 * t) * np.sin(w2 * t), np.exp(a2 * t) * np.cos(w2 * t),
                               np.ones_like(t)])
        resid = y - phi @ np.linalg.lstsq(phi, y, rcond=None)[0]
        assert costs[row] == pytest.approx(resid @ resid, rel=1e-7 if row != 1 else 1e-5)


def test_levenberg_marquardt_recovers_theta_from_a_perturbed_start():
    t, y = stance()
    lo = np.array([-400.0, 2.0, -400.0, 20.0, -2000.0])
    hi = np.array([0.0, 75.0, 0.0, 750.0, -1.0])
    start = THETA * np.array([1.5, 0.9, 0.8, 1.06, 1.3])
    theta, coef, cost, nfev, ok = varpro.levenberg_marquardt(
        t, 1.0 / RATE, y, 2, 1, start, lo, hi, 500, 1e-10, 1e-10, 1e-10, NONE, NONE)
    assert ok
    np.testing.assert_allclose(theta, THETA, rtol=1e-6)
    np.testing.assert_allclose(coef, COEF, rtol=1e-5)


def test_prior_residuals_pull_theta_to_the_consensus_in_proportion_to_their_weight():
    """Clean data at THETA, prior centred 10 % away: no weight gives THETA back, a dominant
    weight gives the prior's centre, and the returned cost includes the prior's residuals."""
    t, y = stance()
    lo = np.array([-400.0, 2.0, -400.0, 20.0, -2000.0])
    hi = np.array([0.0, 75.0, 0.0, 750.0, -1.0])
    mu = THETA * 1.1

    def fit(w):
        return varpro.levenberg_marquardt(t, 1.0 / RATE, y, 2, 1, THETA.copy(), lo, hi, 500,
                                          1e-12, 1e-12, 1e-12, mu, np.full(5, w))
    free, strong = fit(0.0), fit(1e7)
    np.testing.assert_allclose(free[0], THETA, rtol=1e-6)
    np.testing.assert_allclose(strong[0], mu, rtol=1e-4)
    r, _, _ = varpro.residual_jacobian(t, 1.0 / RATE, y, strong[0], 2, 1)
    assert strong[2] == pytest.approx(r @ r + np.sum((1e7 * (strong[0] - mu)) ** 2), rel=1e-9)


def test_levenberg_marquardt_stays_inside_its_bounds():
    """Data from a growing oscillation (a = +3/s) with a <= 0 allowed: the fit ends on the
    bound, not beyond it."""
    t = np.arange(300) / RATE
    y = 1000.0 * np.exp(3.0 * t) * np.sin(15.0 * t + 0.3) + 500.0
    lo, hi = np.array([-400.0, 2.0]), np.array([0.0, 75.0])
    theta, _, _, _, _ = varpro.levenberg_marquardt(
        t, 1.0 / RATE, y, 1, 0, np.array([-5.0, 12.0]), lo, hi, 500, 1e-8, 1e-8, 1e-8,
        np.zeros(2), np.zeros(2))
    assert lo[0] <= theta[0] <= hi[0]
    assert theta[0] > -0.05
