"""Frame placement residual (swing-foot tracking)."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from .base import KnotContext, Residual


class FramePlacementResidual(Residual):
    """``r = log6(oMref^-1 oMf)`` (6,): translation and rotation error of a frame, local frame.

    ``Rx[:, :nv] = Jlog6(r) J_local(q)``; no dependence on ``v`` or ``u``.
    """

    configuration_only = True  # Rx[:, nv:] = 0 and Ru = 0 (wbto.costs.sum)

    def __init__(self, model: pin.Model, frame_id: int, placement: pin.SE3, nu: int):
        self.model, self.frame_id, self.placement = model, frame_id, placement
        self.inv_ref = placement.inverse()
        self.nr, self.ndx, self.nu = 6, 2 * model.nv, nu

    def calc(self, ctx: KnotContext):
        return pin.log6(self.inv_ref * ctx.pin_data.oMf[self.frame_id]).vector

    def calc_diff(self, ctx: KnotContext):
        rMf = self.inv_ref * ctx.pin_data.oMf[self.frame_id]
        J = pin.getFrameJacobian(self.model, ctx.pin_data, self.frame_id, pin.ReferenceFrame.LOCAL)
        Rx = np.zeros((6, self.ndx))
        Rx[:, :self.model.nv] = pin.Jlog6(rMf) @ J
        return Rx, np.zeros((6, self.nu))


class FrameTranslationResidual(Residual):
    """``r = p_f(q) - p_ref`` (3,): position of a frame in the world minus a reference (e.g. the
    height of a swing sole as a row: its third entry bounded).

    ``Rx[:, :nv] = J_lin(q)``, the linear rows of the frame Jacobian in the world-aligned frame;
    no dependence on ``v`` or ``u``.
    """

    configuration_only = True  # Rx[:, nv:] = 0 and Ru = 0 (wbto.costs.sum)

    def __init__(self, model: pin.Model, frame_id: int, reference, nu: int):
        self.model, self.frame_id = model, frame_id
        self.reference = np.asarray(reference, float)
        self.nr, self.ndx, self.nu = 3, 2 * model.nv, nu

    def calc(self, ctx: KnotContext):
        return ctx.pin_data.oMf[self.frame_id].translation - self.reference

    def calc_diff(self, ctx: KnotContext):
        J = pin.getFrameJacobian(self.model, ctx.pin_data, self.frame_id,
                                 pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        Rx = np.zeros((3, self.ndx))
        Rx[:, :self.model.nv] = J[:3]
        return Rx, np.zeros((3, self.nu))
