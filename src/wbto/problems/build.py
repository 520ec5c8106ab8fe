"""Problem description (JSON dict) -> :class:`ShootingProblem` of robot stages."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..constraints import Constraint
from ..costs import Cost, QuadraticBarrier, WeightedQuadratic
from ..dynamics import ContactDynamicsModel, ImpulseDynamicsModel, MultibodyState
from ..residuals import (CoMPositionResidual, ControlResidual, FramePlacementResidual,
                         JointPositionResidual, JointVelocityResidual, StateResidual,
                         VelocityResidual, WrenchLinearResidual, cop_matrix, friction_matrix)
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
    if kind == "com_position":
        return CoMPositionResidual(model, spec["reference"], nu)
    if kind == "velocity":
        return VelocityResidual(model.nq, model.nv, spec["indices"], nu)
    if kind == "wrench_linear":
        fid = robot.feet[spec["foot"]].frame_id
        return WrenchLinearResidual(np.array(spec["matrix"], float), fid, ndx, nu, "wrench")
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


def constraint_set(term: dict) -> tuple:
    """(lower, upper) of a term made hard: its ``set`` (e.g. an equality ``r = 0``), else the
    bounds of its quadratic barrier."""
    if "set" in term:
        bound = lambda a, v: np.array([v if e is None else e for e in a], float)
        return bound(term["set"]["lower"], -np.inf), bound(term["set"]["upper"], np.inf)
    act = activation(term["activation"])
    if not isinstance(act, QuadraticBarrier):
        raise ValueError(f"term '{term['name']}': a hard constraint needs a 'set' or a "
                         "quadratic_barrier activation")
    return act.lower, act.upper


def constraints_of(terms, robot, state, nu, roles):
    """Terms of ``roles`` as hard constraints: residual + set (:func:`constraint_set`)."""
    out = []
    for t in terms:
        if t["role"] not in roles:
            continue
        lower, upper = constraint_set(t)
        out.append(Constraint(t["name"], residual(t["residual"], robot, state, nu),
                              lower, upper, t.get("kind", t["residual"]["type"])))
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
    terms = description["terminal"]["terms"]
    terminal = TerminalStage(state, costs_of(terms, robot, state, 0, roles),
                             constraints_of(terms, robot, state, 0, constraint_roles))
    return ShootingProblem(np.array(description["x0"], float), tuple(stages), terminal, state)


INITIAL_GUESSES = ("nominal", "rollout")


def initial_guess(description: dict, problem: ShootingProblem, kind: str = "rollout"):
    """(xs, us) to start a solve: the quasi-static torques of the description (zeros at impulses
    and in flight) and, for ``kind``

    - ``nominal`` (the thesis's): the initial state repeated at every knot (with gaps, which the
      feasibility-driven solver closes);
    - ``rollout``: the states of the nonlinear rollout of those torques from ``x0``, a
      dynamically feasible start.
    """
    if kind not in INITIAL_GUESSES:
        raise ValueError(f"initial_guess: '{kind}' is not allowed (allowed: {list(INITIAL_GUESSES)})")
    us_contact = iter(description["initial_guess"]["us"])
    us = [np.array(next(us_contact)) if s.nu else np.zeros(0) for s in problem.stages]
    if kind == "nominal":
        return [np.array(problem.x0, float) for _ in range(problem.horizon + 1)], us
    return problem.rollout(us), us
