"""Linear-quadratic stages: the reference problems of the solver tests and benchmarks.

Stage ``x' = A x + B u + c`` with cost ``0.5 x'Qx + 0.5 u'Ru + x'Su + q'x + r'u``.
"""
from __future__ import annotations

import numpy as np

from .problem import StageModel, TerminalModel


class LQStage(StageModel):
    def __init__(self, A, B, c, Q, R, S, q, r, u_lower=None, u_upper=None):
        self.A, self.B, self.c = map(np.asarray, (A, B, c))
        self.Q, self.R, self.S, self.q, self.r = map(np.asarray, (Q, R, S, q, r))
        self.nx = self.ndx = self.A.shape[0]
        self.nu = self.B.shape[1]
        self.set_control_bounds(u_lower, u_upper)

    def calc(self, data, x, u):
        data.xnext = self.A @ x + self.B @ u + self.c
        data.cost = (0.5 * x @ self.Q @ x + 0.5 * u @ self.R @ u + x @ self.S @ u
                     + self.q @ x + self.r @ u)

    def calc_diff(self, data, x, u):
        data.Fx, data.Fu = self.A, self.B
        data.Lx = self.Q @ x + self.S @ u + self.q
        data.Lu = self.R @ u + self.S.T @ x + self.r
        data.Lxx, data.Luu, data.Lxu = self.Q, self.R, self.S


class LQTerminal(TerminalModel):
    def __init__(self, Q, q):
        self.Q, self.q = np.asarray(Q), np.asarray(q)
        self.nx = self.ndx = self.Q.shape[0]

    def calc(self, data, x):
        data.cost = 0.5 * x @ self.Q @ x + self.q @ x

    def calc_diff(self, data, x):
        data.Lx = self.Q @ x + self.q
        data.Lxx = self.Q


class ConstrainedLQStage(LQStage):
    """LQ stage with inequality rows ``g_lower <= D x + E u <= g_upper`` (nc rows)."""

    def __init__(self, *args, D=None, E=None, g_lower=None, g_upper=None, **kw):
        super().__init__(*args, **kw)
        self.D, self.E = np.asarray(D, float), np.asarray(E, float)
        self.g_lower, self.g_upper = np.asarray(g_lower, float), np.asarray(g_upper, float)
        self.nc = self.D.shape[0]
        self.g_kinds = ("bound",) * self.nc

    def calc(self, data, x, u):
        super().calc(data, x, u)
        data.g = self.D @ x + self.E @ u

    def calc_diff(self, data, x, u):
        super().calc_diff(data, x, u)
        data.Gx, data.Gu = self.D, self.E
