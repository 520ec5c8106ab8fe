"""State and control residuals (posture and torque regularisation, terminal pose)."""
from __future__ import annotations

import numpy as np

from .base import KnotContext, Residual


class StateResidual(Residual):
    """``r = x ⊖ x_ref`` (ndx,), ``Rx`` = Jacobian of the difference."""

    def __init__(self, state, x_ref, nu: int):
        self.state, self.x_ref = state, np.asarray(x_ref, float)
        self.nr = self.ndx = state.ndx
        self.nu = nu

    def calc(self, ctx: KnotContext):
        return self.state.difference(self.x_ref, ctx.x)

    def calc_diff(self, ctx: KnotContext):
        return self.state.jdifference_x1(self.x_ref, ctx.x), np.zeros((self.nr, self.nu))


class ControlResidual(Residual):
    """``r = u - u_ref`` (nu,)."""

    def __init__(self, u_ref, ndx: int):
        self.u_ref = np.asarray(u_ref, float)
        self.nr = self.nu = self.u_ref.shape[0]
        self.ndx = ndx

    def calc(self, ctx: KnotContext):
        return ctx.u - self.u_ref

    def calc_diff(self, ctx: KnotContext):
        return np.zeros((self.nr, self.ndx)), np.eye(self.nu)


class JointPositionResidual(Residual):
    """``r = q_joints`` (nu,): the actuated joint angles (for joint position bounds)."""

    def __init__(self, nq: int, nv: int):
        self.nq, self.nv = nq, nv
        self.nr = self.nu = nv - 6
        self.ndx = 2 * nv
        self.tangent_rows = np.arange(6, nv)  # Rx = the rows of I at these (wbto.costs.sum)

    def calc(self, ctx):
        return ctx.x[7:self.nq]

    def calc_diff(self, ctx):
        Rx = np.zeros((self.nr, self.ndx))
        Rx[:, 6:self.nv] = np.eye(self.nr)
        return Rx, np.zeros((self.nr, self.nu))


class JointVelocityResidual(Residual):
    """``r = v_joints`` (nu,): the actuated joint velocities (for joint velocity bounds)."""

    def __init__(self, nq: int, nv: int):
        self.nq, self.nv = nq, nv
        self.nr = self.nu = nv - 6
        self.ndx = 2 * nv
        self.tangent_rows = np.arange(nv + 6, 2 * nv)  # Rx = the rows of I at these

    def calc(self, ctx):
        return ctx.x[self.nq + 6:]

    def calc_diff(self, ctx):
        Rx = np.zeros((self.nr, self.ndx))
        Rx[:, self.nv + 6:] = np.eye(self.nr)
        return Rx, np.zeros((self.nr, self.nu))


class VelocityResidual(Residual):
    """``r = v[indices]`` (nr,): selected components of the generalized velocity (nv,)
    (base rows 0..5 in the local base frame, joints 6..); used to bring a motion to rest."""

    def __init__(self, nq: int, nv: int, indices, nu: int):
        self.nq, self.nv = nq, nv
        self.indices = np.asarray(indices, int)
        self.nr, self.ndx, self.nu = self.indices.shape[0], 2 * nv, nu
        self.tangent_rows = nv + self.indices  # Rx = the rows of I at these

    def calc(self, ctx):
        return ctx.x[self.nq + self.indices]

    def calc_diff(self, ctx):
        Rx = np.zeros((self.nr, self.ndx))
        Rx[np.arange(self.nr), self.nv + self.indices] = 1.0
        return Rx, np.zeros((self.nr, self.nu))
