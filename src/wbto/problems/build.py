"""Problem description (JSON dict) -> :class:`ShootingProblem` of robot stages."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..constraints import Constraint
from ..costs import Cost, QuadraticBarrier, WeightedQuadratic
from ..dynamics import ContactDynamicsModel, ImpulseDynamicsModel, MultibodyState
from ..residuals import (CoMPositionResidual, ControlResidual, FramePlacementResidual,
                         FrameTranslationResidual,
                         JointPositionResidual, JointVelocityResidual, StateResidual,
                         VelocityResidual, WrenchLinearResidual, cop_matrix, friction_matrix,
                         yaw_matrix)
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
    if kind == "frame_translation":
        return FrameTranslationResidual(model, model.getFrameId(spec["frame"]),
                                        spec["reference"], nu)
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
    if kind == "yaw":
        fid = robot.feet[spec["foot"]].frame_id
        return WrenchLinearResidual(yaw_matrix(spec["mu"], spec["half_length"],
                                               spec["half_width"]), fid, ndx, nu, "yaw")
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


INITIAL_GUESSES = ("nominal", "ballistic", "rollout")


def initial_guess(description: dict, problem: ShootingProblem, kind: str = "rollout"):
    """(xs, us) to start a solve: the quasi-static torques of the description (zeros at impulses
    and in flight) and, for ``kind``

    - ``nominal`` (the thesis's): the initial state repeated at every knot (with gaps, which the
      feasibility-driven solver closes);
    - ``ballistic``: ``nominal``, except that the knots of each flight phase lie on the
      free-fall arc of the robot frozen in its nominal posture (:func:`ballistic_arc`): no gaps
      in flight, the jump's lift-off velocity at the take-off knot;
    - ``rollout``: the states of the nonlinear rollout of those torques from ``x0``, a
      dynamically feasible start.
    """
    if kind not in INITIAL_GUESSES:
        raise ValueError(f"initial_guess: '{kind}' is not allowed (allowed: {list(INITIAL_GUESSES)})")
    us_contact = iter(description["initial_guess"]["us"])
    us = [np.array(next(us_contact)) if s.nu else np.zeros(0) for s in problem.stages]
    if kind == "rollout":
        return problem.rollout(us), us
    xs = [np.array(problem.x0, float) for _ in range(problem.horizon + 1)]
    if kind == "ballistic":
        knots = description["knots"]
        for first, end in flight_phases(knots):
            arc = ballistic_arc(problem, xs[first], us, first, end,
                                landing_displacement(knots, first, end))
            xs[first:end] = arc[:-1]
    return xs, us


def flight_phases(knots) -> list:
    """``(first, end)`` knot ranges of the flight phases (running knots without contacts) that
    follow a knot with contacts and end at a knot with contacts (the touchdown)."""
    phases, t = [], 0
    while t < len(knots):
        if knots[t]["kind"] == "contact" and not knots[t]["contacts"]:
            first = t
            while t < len(knots) and knots[t]["kind"] == "contact" and not knots[t]["contacts"]:
                t += 1
            if first > 0 and knots[first - 1]["contacts"] and t < len(knots) \
                    and knots[t]["contacts"]:
                phases.append((first, t))
        t += 1
    return phases


def landing_displacement(knots, first: int, end: int) -> np.ndarray:
    """(3,) mean translation of the soles from take-off (knot ``first - 1``) to touchdown
    (knot ``end``), over the feet in contact at both (all feet of either if none is)."""
    before, after = knots[first - 1]["placements"], knots[end]["placements"]
    feet = [f for f in after if f in before]

    def mean(placements, names):
        return np.mean([placements[f]["translation"] for f in names], axis=0)
    if feet:
        return mean(after, feet) - mean(before, feet)
    return mean(after, list(after)) - mean(before, list(before))


def ballistic_arc(problem: ShootingProblem, x_takeoff, us, first: int, end: int,
                  displacement, iterations: int = 3) -> list:
    """States of knots ``first..end`` (``end - first + 1``, each (nx,)): the rollout of the
    flight stages ``first..end-1`` (controls ``us``, zero in flight) from ``x_takeoff`` with
    the base's linear velocity (local frame, the first three entries of ``v``) chosen so that the
    base moves by ``displacement`` (3,) by knot ``end``. With the joints at rest, the free fall
    keeps the posture and the arc is affine in that velocity: Newton with a finite-difference
    Jacobian converges in one step (``iterations`` bounds it)."""
    nq = problem.state.nq
    stages = problem.stages[first:end]
    datas = [stage.create_data() for stage in stages]
    target = np.asarray(x_takeoff[:3], float) + np.asarray(displacement, float)

    def arc(v_lin):
        x = np.array(x_takeoff, float)
        x[nq:nq + 3] = v_lin
        out = [x]
        for stage, data, u in zip(stages, datas, us[first:end]):
            stage.calc(data, out[-1], u)
            out.append(np.array(data.xnext))
        return out

    duration = sum(stage.dt for stage in stages)
    v = np.asarray(displacement, float) / duration
    # a first guess: the continuous free fall (world frame; Newton corrects for the base frame)
    v -= 0.5 * duration * problem.state.model.gravity.linear
    for _ in range(iterations):
        states = arc(v)
        err = states[-1][:3] - target
        if np.max(np.abs(err)) < 1e-12:
            break
        J = np.empty((3, 3))
        for i in range(3):
            dv = np.zeros(3)
            dv[i] = 1e-3
            J[:, i] = (arc(v + dv)[-1][:3] - states[-1][:3]) / 1e-3
        v = v - np.linalg.solve(J, err)
    return arc(v)
