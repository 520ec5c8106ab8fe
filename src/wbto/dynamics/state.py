"""State manifold of a floating-base multibody: x = (q, v), q on SE(3) x R^n."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..solvers.problem import StateSpace


class MultibodyState(StateSpace):
    """``nx = nq + nv``, ``ndx = 2 nv``; ``x1 ⊖ x0 = (difference(q0, q1), v1 - v0)``."""

    def __init__(self, model: pin.Model):
        self.model = model
        self.nq, self.nv = model.nq, model.nv
        self.nx, self.ndx = model.nq + model.nv, 2 * model.nv
        #: True when q is a free-flyer base followed by one-dof joints: then ``x1 ⊖ x0`` is
        #: ``q1 - q0`` on every row but the base's first 6 (Jacobian identity there)
        self.euclidean_joints = (model.njoints >= 2
                                 and model.joints[1].shortname() == "JointModelFreeFlyer"
                                 and all(j.nq == 1 and j.nv == 1
                                         for j in list(model.joints)[2:]))

    def integrate(self, x, dx):
        nq, nv = self.nq, self.nv
        return np.concatenate([pin.integrate(self.model, x[:nq], dx[:nv]), x[nq:] + dx[nv:]])

    def difference(self, x0, x1):
        nq = self.nq
        return np.concatenate([pin.difference(self.model, x0[:nq], x1[:nq]), x1[nq:] - x0[nq:]])

    def jdifference_x1(self, x0, x1):
        """(ndx, ndx) Jacobian of ``x1 ⊖ x0`` with respect to ``x1`` (tangent)."""
        nq, nv = self.nq, self.nv
        J = np.eye(self.ndx)
        J[:nv, :nv] = pin.dDifference(self.model, x0[:nq], x1[:nq], pin.ArgumentPosition.ARG1)
        return J

    def jdifference_base(self, x0, x1):
        """(6, 6) block of :meth:`jdifference_x1` on the base rows and columns; with
        ``euclidean_joints`` the rest of that Jacobian is the identity."""
        nq = self.nq
        return pin.dDifference(self.model, x0[:nq], x1[:nq], pin.ArgumentPosition.ARG1)[:6, :6]
