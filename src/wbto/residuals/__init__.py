"""Residuals (what is measured): state, control, joints, frame placement, contact wrench."""
from .base import KnotContext, Residual
from .contact_wrench import WrenchLinearResidual, center_of_pressure, cop_matrix, friction_matrix
from .frame import FramePlacementResidual
from .state import ControlResidual, JointPositionResidual, JointVelocityResidual, StateResidual

__all__ = ["ControlResidual", "FramePlacementResidual", "JointPositionResidual",
           "JointVelocityResidual", "KnotContext", "Residual", "StateResidual",
           "WrenchLinearResidual", "center_of_pressure", "cop_matrix", "friction_matrix"]
