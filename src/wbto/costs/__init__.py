"""Costs: a residual with an activation and a weight.

- ``WeightedQuadratic``: ``0.5 sum_i w_i r_i^2`` (tracking, regularisation);
- ``QuadraticBarrier``: ``0.5 sum_i w_i (max(r_i - ub_i, 0)^2 + min(r_i - lb_i, 0)^2)``, zero
  inside the bounds: the thesis's penalty formulation of inequality constraints.

Derivatives are Gauss-Newton: ``Lx = Rx' a'(r)``, ``Lxx = Rx' a''(r) Rx``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..residuals.base import KnotContext, Residual


class WeightedQuadratic:
    def __init__(self, weights):
        self.weights = np.asarray(weights, float)

    def value(self, r):
        return 0.5 * float(self.weights @ (r * r))

    def gradient_hessian(self, r):
        return self.weights * r, self.weights

    def describe(self):
        return {"type": "weighted_quadratic", "weights": self.weights.tolist()}


class QuadraticBarrier:
    def __init__(self, lower, upper, weights=None):
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.weights = np.ones_like(self.lower) if weights is None else np.asarray(weights, float)

    def excess(self, r):
        return np.maximum(r - self.upper, 0.0) + np.minimum(r - self.lower, 0.0)

    def value(self, r):
        e = self.excess(r)
        return 0.5 * float(self.weights @ (e * e))

    def gradient_hessian(self, r):
        e = self.excess(r)
        return self.weights * e, self.weights * (e != 0.0)

    def describe(self):
        finite = lambda a: [None if not np.isfinite(v) else float(v) for v in a]
        return {"type": "quadratic_barrier", "lower": finite(self.lower),
                "upper": finite(self.upper), "weights": self.weights.tolist()}


@dataclass(frozen=True)
class Cost:
    """``weight * activation(residual)``; ``role`` is ``cost`` or ``penalty`` (of ``kind``)."""

    name: str
    residual: Residual
    activation: object
    weight: float
    role: str = "cost"
    kind: str | None = None  # for penalties: torque, joint_position, joint_velocity, friction, cop

    def value(self, ctx: KnotContext) -> float:
        return self.weight * self.activation.value(self.residual.calc(ctx))

    def derivatives(self, ctx: KnotContext):
        """(Lx (ndx,), Lu (nu,), Lxx, Lxu, Luu) of the weighted cost (Gauss-Newton)."""
        r = self.residual.calc(ctx)
        Rx, Ru = self.residual.calc_diff(ctx)
        g, h = self.activation.gradient_hessian(r)
        g, h = self.weight * g, self.weight * h
        hRx, hRu = h[:, None] * Rx, h[:, None] * Ru
        return Rx.T @ g, Ru.T @ g, Rx.T @ hRx, Rx.T @ hRu, Ru.T @ hRu
