"""The box QP of Box-FDDP (wbto.solvers.box_qp) and its thin LAPACK Cholesky wrappers.

``cholesky`` / ``chol_solve`` call LAPACK's ``dpotrf`` / ``dpotrs`` directly, without scipy's
per-call wrapper: their results must be bit-identical to ``scipy.linalg.cho_factor`` /
``cho_solve`` (the solver's results did not change with them), and they must fail as those do.
The box QP itself is checked by its KKT conditions and against a reference QP solution (SLSQP)
with active bounds.
"""
import numpy as np
import pytest
from numpy.linalg import LinAlgError
from scipy.linalg import cho_factor, cho_solve
from scipy.optimize import minimize

from wbto.solvers.box_qp import chol_solve, cholesky, solve_box_qp


def _spd(rng, n):
    A = rng.standard_normal((n, n))
    return A @ A.T + n * np.eye(n)


@pytest.mark.parametrize("n", [1, 3, 12, 46])
def test_cholesky_and_solve_are_bit_identical_to_scipy(n):
    rng = np.random.default_rng(n)
    H = _spd(rng, n)
    c, lower = cholesky(H)
    c_ref, lower_ref = cho_factor(H, lower=True)
    assert lower and lower_ref
    np.testing.assert_array_equal(np.tril(c), np.tril(c_ref))
    for b in (rng.standard_normal(n), rng.standard_normal((n, 5))):
        x = chol_solve((c, lower), b)
        np.testing.assert_array_equal(x, cho_solve((c_ref, lower_ref), b))
        np.testing.assert_allclose(H @ x, b, rtol=1e-10, atol=1e-10)
    # a non-contiguous view (the free block of a box QP is a fancy-indexed copy, Qux rows too)
    free = np.arange(n) % 2 == 0
    Hf = H[np.ix_(free, free)]
    np.testing.assert_array_equal(np.tril(cholesky(Hf)[0]), np.tril(cho_factor(Hf, lower=True)[0]))


def test_cholesky_fails_like_scipy():
    H = np.diag([1.0, -1.0, 2.0])
    with pytest.raises(LinAlgError, match="2-th leading minor"):
        cholesky(H)
    with pytest.raises(LinAlgError):
        cho_factor(H, lower=True)
    bad = np.eye(3)
    bad[1, 1] = np.nan
    with pytest.raises(ValueError, match="infs or NaNs"):
        cholesky(bad)
    with pytest.raises(ValueError, match="infs or NaNs"):
        chol_solve(cholesky(np.eye(3)), np.array([1.0, np.inf, 0.0]))


@pytest.mark.parametrize("seed", range(4))
def test_box_qp_matches_a_reference_qp_solution(seed):
    rng = np.random.default_rng(seed)
    n = 8
    H = _spd(rng, n)
    g = 20.0 * rng.standard_normal(n)
    lb, ub = -np.ones(n), np.ones(n)
    res = solve_box_qp(H, g, lb, ub)
    ref = minimize(lambda d: 0.5 * d @ H @ d + g @ d, np.zeros(n), jac=lambda d: H @ d + g,
                   bounds=list(zip(lb, ub)), method="SLSQP", options={"ftol": 1e-14})
    np.testing.assert_allclose(res.du, ref.x, atol=1e-5)
    value = 0.5 * res.du @ H @ res.du + g @ res.du
    assert value <= ref.fun + 1e-9 * abs(ref.fun)
    assert np.all(res.du >= lb) and np.all(res.du <= ub)
    # KKT of the box QP: zero gradient on the free entries, pushing outwards on the clamped ones
    grad = H @ res.du + g
    np.testing.assert_allclose(grad[res.free], 0.0, atol=1e-9)
    assert np.all(grad[res.du <= lb] >= -1e-9) and np.all(grad[res.du >= ub] <= 1e-9)
    clamped = ~res.free
    assert clamped.any()  # the bounds are active for these gradients
    # the factor of the free block gives the free part of the Newton step
    if res.free.any():
        Hff = H[np.ix_(res.free, res.free)]
        rhs = g[res.free] + H[np.ix_(res.free, clamped)] @ res.du[clamped]
        np.testing.assert_allclose(-chol_solve(res.chol, rhs), res.du[res.free], atol=1e-9)
        np.testing.assert_allclose(np.tril(res.chol[0]), np.linalg.cholesky(Hff), atol=1e-12)
