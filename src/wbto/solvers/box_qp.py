"""Box-constrained QP by projected Newton (Bertsekas 1982; Tassa, Mansard, Todorov, ICRA 2014).

Solves ``min_du 0.5 du' H du + g' du  s.t.  lb <= du <= ub`` for the control step of
control-limited DDP and returns the free set, whose factor gives the feedback gains.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.linalg import LinAlgError
from scipy.linalg.lapack import dpotrf, dpotrs


def cholesky(H, check_finite=True) -> tuple:
    """``(c, True)``: the lower Cholesky factor of ``H`` (n, n) in ``c`` (the upper triangle
    keeps ``H``'s entries), as ``scipy.linalg.cho_factor(H, lower=True)`` returns it: the same
    LAPACK ``dpotrf`` call, without scipy's per-call wrapper (about 10 us, several times per
    knot and iteration). Raises ``LinAlgError`` when ``H`` is not positive definite and
    ``ValueError`` on non-finite input when ``check_finite``."""
    if check_finite and not np.all(np.isfinite(H)):
        raise ValueError("array must not contain infs or NaNs")
    c, info = dpotrf(H, lower=1, clean=0)
    if info > 0:
        raise LinAlgError(f"{info}-th leading minor not positive definite")
    if info < 0:
        raise ValueError(f"illegal value in argument {-info} of dpotrf")
    return c, True


def chol_solve(chol: tuple, b, check_finite=True) -> np.ndarray:
    """``H^-1 b`` for ``b`` (n,) or (n, k) from ``chol = cholesky(H)``: LAPACK ``dpotrs``, as
    ``scipy.linalg.cho_solve``."""
    if check_finite and not np.all(np.isfinite(b)):
        raise ValueError("array must not contain infs or NaNs")
    x, info = dpotrs(chol[0], b, lower=1)
    if info != 0:
        raise ValueError(f"illegal value in argument {-info} of dpotrs")
    return x


@dataclass
class BoxQPResult:
    du: np.ndarray  # (n,) minimiser
    free: np.ndarray  # (n,) bool, True where du is strictly inside its bounds
    chol: tuple | None  # Cholesky factor of H[free][:, free] (:func:`cholesky`)
    iterations: int


def solve_box_qp(H, g, lb, ub, du0=None, max_iterations=100, tol=1e-12,
                 check_finite=True) -> BoxQPResult:
    """Projected-Newton box QP. ``H`` (n, n) must be positive definite.

    Raises ``numpy.linalg.LinAlgError`` when the free Hessian is not positive definite.
    ``check_finite=False`` skips the input checks (the caller has checked ``H``, ``g``).
    """
    cf = check_finite
    n = g.shape[0]
    if n == 0:
        return BoxQPResult(np.zeros(0), np.zeros(0, bool), None, 0)
    lb = np.minimum(lb, 0.0)  # the current control is feasible up to round-off
    ub = np.maximum(ub, 0.0)
    # Unconstrained Newton step first: most stages never reach their bounds.
    chol = cholesky(H, cf)
    du = -chol_solve(chol, g, cf)
    if np.all(du >= lb) and np.all(du <= ub):
        return BoxQPResult(du, np.ones(n, bool), chol, 0)
    du = np.clip(du if du0 is None else du0, lb, ub)
    free = np.ones(n, bool)
    value = 0.5 * du @ H @ du + g @ du
    for it in range(1, max_iterations + 1):
        grad = g + H @ du
        clamped = ((du <= lb) & (grad > 0)) | ((du >= ub) & (grad < 0))
        free = ~clamped
        if not free.any():
            return BoxQPResult(du, free, None, it)
        Hff = H[np.ix_(free, free)]
        chol = cholesky(Hff, cf)
        if np.linalg.norm(grad[free]) < tol:
            break
        step = np.zeros(n)
        step[free] = -chol_solve(chol, grad[free], cf)
        # projected Armijo line search
        alpha, accepted = 1.0, False
        while alpha > 1e-10:
            cand = np.clip(du + alpha * step, lb, ub)
            cand_value = 0.5 * cand @ H @ cand + g @ cand
            if cand_value - value <= 0.1 * grad @ (cand - du):
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            break
        improvement = value - cand_value
        du, value = cand, cand_value
        if improvement < tol * (1.0 + abs(value)):
            break
    grad = g + H @ du
    free = ~(((du <= lb) & (grad > 0)) | ((du >= ub) & (grad < 0)) | (du <= lb) | (du >= ub))
    chol = (cholesky(H[np.ix_(free, free)], cf) if free.any()
            else None)
    return BoxQPResult(du, free, chol, it)


__all__ = ["BoxQPResult", "cholesky", "chol_solve", "solve_box_qp", "LinAlgError"]
