"""Centre-of-mass position residual (CoM tracking in recovery and standing phases)."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from .base import KnotContext, Residual


class CoMPositionResidual(Residual):
    """``r = c(q) - c_ref`` (3,): CoM position error in the world frame.

    ``Rx[:, :nv] = J_com(q)`` (3, nv); no dependence on ``v`` or ``u``.
    """

    configuration_only = True  # Rx[:, nv:] = 0 and Ru = 0 (wbto.costs.sum)

    def __init__(self, model: pin.Model, reference, nu: int):
        self.model, self.reference = model, np.asarray(reference, float)
        self.nr, self.ndx, self.nu = 3, 2 * model.nv, nu

    def calc(self, ctx: KnotContext):
        return pin.centerOfMass(self.model, ctx.pin_data, ctx.q, False) - self.reference

    def calc_diff(self, ctx: KnotContext):
        Rx = np.zeros((3, self.ndx))
        Rx[:, :self.model.nv] = pin.jacobianCenterOfMass(self.model, ctx.pin_data, ctx.q, False)
        return Rx, np.zeros((3, self.nu))
