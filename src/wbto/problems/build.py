"""Problem description (JSON dict) -> :class:`ShootingProblem` of robot stages."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..constraints import Constraint
from ..costs import Cost, QuadraticBarrier, WeightedQuadratic
from ..dynamics import ContactDynamicsModel, ImpulseDynamicsModel, MultibodyState
from ..residuals import (ControlResidual, FramePlacementResidual, JointPositionResidual,
                         JointVelocityResidual, StateResidual, WrenchLinearResidual, cop_matrix,
                         friction_matrix)
from ..robots import Robot
from ..solvers.problem import ShootingProblem
from .stages import ContactStage, ImpulseStage, TerminalStage


def se3(d: dict) -> pin.SE3:
    return pin.SE3(np.array(d["rotation"], float), np.array(d["translation"], float))


def activation(spec: dict):
    if spec["type"] == "weighted_quadratic":
        return WeightedQuadratic(spec["weights"])
    if spec["type"] == "quadratic_barrier":
        nan_to = lambda a, v: np.array([v if e is None else e for e in a], float)
        return QuadraticBarrier(nan_to(spec["lower"], -np.inf), nan_to(spec["upper"], np.inf),
                                spec.get("weights"))
    raise ValueError(f"activation.type: unknown '{spec['type']}'")


def residual(spec: dict, robot: Robot, state: MultibodyState, nu: int):
    kind, model, ndx = spec["type"], robot.model, state.ndx
    if kind == "state":
        return StateResidual(state, spec["reference"], nu)
    if kind == "control":
        return ControlResidual(spec["reference"], ndx)
    if kind == "frame_placement":
        return FramePlacementResidual(model, model.getFrameId(spec["frame"]), se3(spec), nu)
    if kind == "joint_position":
        return JointPositionResidual(model.nq, model.nv)
    if kind == "joint_velocity":
        return JointVelocityResidual(model.nq, model.nv)
    if kind == "friction":
        fid = robot.feet[spec["foot"]].frame_id
        return WrenchLinearResidual(friction_matrix(spec["mu"]), fid, ndx, nu, "friction")
    if kind == "cop":
        fid = robot.feet[spec["foot"]].frame_id
        return WrenchLinearResidual(cop_matrix(spec["half_length"], spec["half_width"]), fid,
                                    ndx, nu, "cop")
    raise ValueError(f"residual.type: unknown '{kind}'")


def costs_of(terms, robot, state, nu, roles=("cost", "penalty")):
    return [Cost(t["name"], residual(t["residual"], robot, state, nu), activation(t["activation"]),
                 float(t["weight"]), t["role"], t.get("kind"))
            for t in terms if t["role"] in roles]


def constraints_of(terms, robot, state, nu, roles):
    """Terms of ``roles`` as hard constraints: residual + the box of their barrier bounds."""
    out = []
    for t in terms:
        if t["role"] not in roles:
            continue
        act = activation(t["activation"])
        out.append(Constraint(t["name"], residual(t["residual"], robot, state, nu),
                              act.lower, act.upper, t.get("kind", t["residual"]["type"])))
    return out


def build_problem(description: dict, robot: Robot, roles=("cost", "penalty"),
                  constraint_roles=()) -> ShootingProblem:
    """Stages of the description. ``roles`` selects which terms become costs and
    ``constraint_roles`` which become hard constraints: mode ``penalty`` turns costs and
    penalties into costs; mode ``constrained`` keeps the costs and makes the penalised terms
    (friction, CoP, joint bounds) hard constraints."""
    state = MultibodyState(robot.model)
    nu = robot.nu
    lo = np.array(description["torque_bounds"]["lower"], float)
    hi = np.array(description["torque_bounds"]["upper"], float)
    alpha, beta = description["baumgarte"]["alpha"], description["baumgarte"]["beta"]
    stages = []
    for knot in description["knots"]:
        fids = tuple(robot.feet[f].frame_id for f in knot["contacts"])
        placements = tuple(se3(knot["placements"][f]) for f in knot["contacts"])
        if knot["kind"] == "impulse":
            dyn = ImpulseDynamicsModel(robot.model, fids, placements,
                                       float(description.get("restitution", 0.0)))
            stages.append(ImpulseStage(state, dyn, costs_of(knot["terms"], robot, state, 0,
                                                            roles),
                                       constraints_of(knot["terms"], robot, state, 0,
                                                      constraint_roles)))
        else:
            dyn = ContactDynamicsModel(robot.model, fids, placements, alpha, beta)
            stages.append(ContactStage(state, dyn, costs_of(knot["terms"], robot, state, nu,
                                                            roles),
                                       float(knot["dt"]), lo, hi,
                                       constraints_of(knot["terms"], robot, state, nu,
                                                      constraint_roles)))
    terminal = TerminalStage(state, costs_of(description["terminal"]["terms"], robot, state, 0,
                                             roles))
    return ShootingProblem(np.array(description["x0"], float), tuple(stages), terminal, state)


def initial_guess(description: dict, problem: ShootingProblem):
    """(xs, us): the quasi-static torques of the description (zeros at impulses and in flight)
    and the states of their nonlinear rollout from ``x0``, a dynamically feasible start.

    (Starting instead from ``x0`` repeated, with gaps, made the forward jump on Talos accept a
    gap-closing step whose cost grew by orders of magnitude; the feasible start converged on
    every jump.)"""
    us_contact = iter(description["initial_guess"]["us"])
    us = [np.array(next(us_contact)) if s.nu else np.zeros(0) for s in problem.stages]
    return problem.rollout(us), us
