"""Contact-wrench residuals: friction pyramid and centre of pressure (thesis chapter 3).

For a wrench ``w = (f, tau)`` (6,) in a sole frame with normal ``n = e_z`` and a sole of
half-lengths ``X`` (x, forward) and ``Y`` (y, lateral) the CoP is ``p = (n x tau) / (f . n)``,
i.e. ``p_x = -tau_y / f_z`` and ``p_y = tau_x / f_z``. With ``f_z > 0``, ``|p_x| <= X`` and
``|p_y| <= Y`` are the four linear inequalities ``A_cop w <= 0``. Friction (four-sided pyramid)
and unilaterality are ``A_fric w <= b``. All rows are linear in the wrench, so the residual is
``r = A w`` with Jacobians ``A dw/dx`` and ``A dw/du`` from the contact dynamics.
"""
from __future__ import annotations

import numpy as np

from .base import KnotContext, Residual


def friction_matrix(mu: float) -> np.ndarray:
    """(5, 6): rows ``f_x - mu f_z``, ``-f_x - mu f_z``, ``f_y - mu f_z``, ``-f_y - mu f_z``
    (each <= 0) and ``-f_z`` (<= -f_min)."""
    A = np.zeros((5, 6))
    A[0, [0, 2]] = [1.0, -mu]
    A[1, [0, 2]] = [-1.0, -mu]
    A[2, [1, 2]] = [1.0, -mu]
    A[3, [1, 2]] = [-1.0, -mu]
    A[4, 2] = -1.0
    return A


def cop_matrix(half_length: float, half_width: float) -> np.ndarray:
    """(4, 6): rows ``-tau_y - X f_z``, ``tau_y - X f_z``, ``tau_x - Y f_z``, ``-tau_x - Y f_z``
    (each <= 0, i.e. ``-X <= p_x <= X`` and ``-Y <= p_y <= Y`` when ``f_z > 0``)."""
    A = np.zeros((4, 6))
    A[0, [4, 2]] = [-1.0, -half_length]
    A[1, [4, 2]] = [1.0, -half_length]
    A[2, [3, 2]] = [1.0, -half_width]
    A[3, [3, 2]] = [-1.0, -half_width]
    return A


def yaw_matrix(mu: float, half_length: float, half_width: float) -> np.ndarray:
    """(8, 6): rows (each <= 0) of ``tau_min <= tau_z <= tau_max``, the yaw moment of a
    rectangular sole with the friction pyramid at its corners (Caron, Pham, Nakamura, ICRA 2015):
    for every sign pair ``(s, t)``, ``-mu (X + Y) f_z + s (Y f_x - mu tau_x) + t (X f_y - mu
    tau_y) - tau_z`` and ``-mu (X + Y) f_z + s (Y f_x + mu tau_x) + t (X f_y + mu tau_y) +
    tau_z``. With the friction and CoP rows it is the exact wrench cone of the sole."""
    X, Y = half_length, half_width
    rows = []
    for sign_z in (-1.0, 1.0):
        for s in (-1.0, 1.0):
            for t in (-1.0, 1.0):
                rows.append([s * Y, t * X, -mu * (X + Y), sign_z * s * mu, sign_z * t * mu,
                             sign_z])
    return np.array(rows)


def center_of_pressure(wrench: np.ndarray) -> np.ndarray:
    """(2,) CoP ``(p_x, p_y)`` in the sole frame of a wrench (6,) with ``f_z > 0``."""
    return np.array([-wrench[4], wrench[3]]) / wrench[2]


class WrenchLinearResidual(Residual):
    """``r = A w_c`` (nr,) for the wrench ``w_c`` of the contact at ``frame_id``."""

    def __init__(self, A: np.ndarray, frame_id: int, ndx: int, nu: int, kind: str):
        self.A, self.frame_id, self.kind = np.asarray(A, float), frame_id, kind
        self.nr, self.ndx, self.nu = self.A.shape[0], ndx, nu

    def calc(self, ctx: KnotContext):
        return self.A @ ctx.forces[ctx.contact_slice(self.frame_id)]

    def calc_diff(self, ctx: KnotContext):
        s = ctx.contact_slice(self.frame_id)
        Ru = self.A @ ctx.df_du[s] if ctx.df_du.shape[1] else np.zeros((self.nr, self.nu))
        return self.A @ ctx.df_dx[s], Ru
