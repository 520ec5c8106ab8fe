"""Residuals (what is measured): state, control, joints, CoM, frame placement and translation,
contact wrench."""
from .base import KnotContext, Residual
from .com import CoMPositionResidual
from .contact_wrench import (WrenchLinearResidual, center_of_pressure, cop_matrix,
                             friction_matrix, yaw_matrix)
from .frame import FramePlacementResidual, FrameTranslationResidual
from .state import (ControlResidual, JointPositionResidual, JointVelocityResidual, StateResidual,
                    VelocityResidual)

__all__ = ["CoMPositionResidual", "ControlResidual", "FramePlacementResidual", "FrameTranslationResidual",
           "JointPositionResidual",
           "JointVelocityResidual", "KnotContext", "Residual", "StateResidual",
           "VelocityResidual", "WrenchLinearResidual", "center_of_pressure", "cop_matrix", "friction_matrix",
           "yaw_matrix"]
