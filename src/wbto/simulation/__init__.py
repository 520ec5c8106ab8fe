"""MuJoCo validation of a saved plan: model from the URDF, state mapping, interpolation,
controllers and the simulation loop (the simulator consumes a saved plan, never the solver)."""
from .controllers import FeedbackController, PDController, joint_gains, make_controller
from .interpolation import Reference, interpolate_plan
from .mapping import StateMap
from .mjcf import MujocoRobot, build_model, sole_contact_forces
from .run import simulate_plan

__all__ = ["FeedbackController", "MujocoRobot", "PDController", "Reference", "StateMap",
           "build_model", "interpolate_plan", "joint_gains", "make_controller",
           "simulate_plan", "sole_contact_forces"]
