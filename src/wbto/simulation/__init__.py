"""MuJoCo validation of a saved plan: model from the URDF, state mapping, interpolation,
controllers and the simulation loop (the simulator consumes a saved plan, never the solver)."""
from .mjcf import MujocoRobot, build_model, sole_contact_forces
from .mapping import StateMap

__all__ = ["MujocoRobot", "StateMap", "build_model", "sole_contact_forces"]
