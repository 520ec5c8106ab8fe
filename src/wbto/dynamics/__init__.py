"""Robot dynamics on Pinocchio: state manifold, KKT contact dynamics, impulse dynamics."""
from .contact import ContactDynamicsModel, contact_dynamics, contact_dynamics_diff
from .impulse import ImpulseDynamicsModel, impulse_dynamics, impulse_dynamics_diff
from .state import MultibodyState

__all__ = ["ContactDynamicsModel", "ImpulseDynamicsModel", "MultibodyState", "contact_dynamics",
           "contact_dynamics_diff", "impulse_dynamics", "impulse_dynamics_diff"]
