"""The robot stages of a :class:`ShootingProblem` (wbto.problems.stages) as the compiled knot
models of ``wbto._native`` (src/native/robot_knots.cpp): the same dynamics, costs and
constraints, read from the stage objects, so both backends solve the same problem."""
from __future__ import annotations

import numpy as np

from ..costs import QuadraticBarrier, WeightedQuadratic
from ..native import load
from ..residuals import (CoMPositionResidual, ControlResidual, FramePlacementResidual,
                         FrameTranslationResidual,
                         JointPositionResidual, JointVelocityResidual, StateResidual,
                         VelocityResidual, WrenchLinearResidual)
from ..solvers.problem import ShootingProblem
from .stages import ContactStage, ImpulseStage, TerminalStage


def residual_spec(res, contact_frames) -> dict:
    """The keys of one residual for ``_native.robot_knot`` (ResidualSpec)."""
    if type(res) is StateResidual:
        return {"type": "state", "nr": res.nr, "reference": np.asarray(res.x_ref, float)}
    if isinstance(res, ControlResidual):
        return {"type": "control", "nr": res.nr, "reference": np.asarray(res.u_ref, float)}
    if isinstance(res, JointPositionResidual):
        return {"type": "joint_position", "nr": res.nr}
    if isinstance(res, JointVelocityResidual):
        return {"type": "joint_velocity", "nr": res.nr}
    if isinstance(res, VelocityResidual):
        return {"type": "velocity", "nr": res.nr, "indices": [int(i) for i in res.indices]}
    if isinstance(res, CoMPositionResidual):
        return {"type": "com_position", "nr": 3, "reference": np.asarray(res.reference, float)}
    if isinstance(res, FramePlacementResidual):
        return {"type": "frame_placement", "nr": 6, "frame_id": int(res.frame_id),
                "inv_ref_rotation": np.array(res.inv_ref.rotation),
                "inv_ref_translation": np.array(res.inv_ref.translation)}
    if isinstance(res, FrameTranslationResidual):
        return {"type": "frame_translation", "nr": 3, "frame_id": int(res.frame_id),
                "reference": np.asarray(res.reference, float)}
    if isinstance(res, WrenchLinearResidual):
        return {"type": "wrench_linear", "nr": res.nr,
                "contact": list(contact_frames).index(res.frame_id), "A": np.asarray(res.A)}
    raise TypeError(f"residual {type(res).__name__} has no compiled twin (backend: python)")


def cost_spec(cost, contact_frames) -> dict:
    spec = residual_spec(cost.residual, contact_frames)
    act = cost.activation
    if isinstance(act, QuadraticBarrier):
        spec.update(barrier=True, lower=np.asarray(act.lower, float),
                    upper=np.asarray(act.upper, float), weights=np.asarray(act.weights, float))
    elif isinstance(act, WeightedQuadratic):
        spec.update(barrier=False, weights=np.asarray(act.weights, float))
    else:
        raise TypeError(f"activation {type(act).__name__} has no compiled twin")
    spec["weight"] = float(cost.weight)
    return spec


def constraint_spec(con, contact_frames) -> dict:
    spec = residual_spec(con.residual, contact_frames)
    spec.update(lower=np.asarray(con.lower, float), upper=np.asarray(con.upper, float),
                kind=str(con.kind))
    return spec


def _contacts(frame_ids, placements) -> list:
    return [{"frame_id": int(f), "rotation": np.array(M.rotation),
             "translation": np.array(M.translation)} for f, M in zip(frame_ids, placements)]


def native_knot(stage, native_state):
    """The compiled knot of one robot stage."""
    nat = load()
    frames = getattr(stage, "contact_frames", ())
    costs = [cost_spec(c, frames) for c in stage.costs]
    rows = [constraint_spec(c, frames) for c in stage.constraints]
    if isinstance(stage, ContactStage):
        dyn = stage.dynamics
        return nat.robot_knot("contact", native_state, _contacts(dyn.frame_ids, dyn.placements),
                              float(dyn.alpha), float(dyn.beta), 0.0, float(stage.dt), costs,
                              rows, np.asarray(stage.u_lower, float),
                              np.asarray(stage.u_upper, float))
    if isinstance(stage, ImpulseStage):
        imp = stage.impulse
        return nat.robot_knot("impulse", native_state, _contacts(imp.frame_ids, imp.placements),
                              0.0, 0.0, float(imp.restitution), 0.0, costs, rows, np.zeros(0),
                              np.zeros(0))
    if isinstance(stage, TerminalStage):
        return nat.robot_knot("terminal", native_state, [], 0.0, 0.0, 0.0, 0.0, costs, rows,
                              np.zeros(0), np.zeros(0))
    raise TypeError(f"stage {type(stage).__name__} has no compiled twin (backend: python)")


def native_problem(problem: ShootingProblem):
    """``_native.Problem`` of the robot stages of ``problem`` (one Pinocchio model shared by
    all knots, passed by Pinocchio's own serialisation)."""
    nat = load()
    model = problem.state.model
    state = nat.MultibodyState(model.saveToString())
    knots = [native_knot(st, state) for st in problem.stages]
    terminal = native_knot(problem.terminal, state)
    return nat.Problem(np.asarray(problem.x0, float), knots, terminal, state)


class _TerminalKnot:
    """A compiled terminal knot with the TerminalModel calls (``calc(data, x)``)."""

    nu = 0

    def __init__(self, knot):
        self.knot = knot
        self.nx, self.ndx, self.nc = knot.nx, knot.ndx, knot.nc
        self.g_lower, self.g_upper, self.g_kinds = knot.g_lower, knot.g_upper, knot.g_kinds
        self._u = np.zeros(0)

    def create_data(self):
        return self.knot.create_data()

    def calc(self, data, x):
        self.knot.calc(data, x, self._u)

    def calc_diff(self, data, x):
        self.knot.calc_diff(data, x, self._u)


def native_shooting_problem(problem: ShootingProblem) -> ShootingProblem:
    """``problem`` with its knots and state space compiled, behind the abstract problem of
    :mod:`wbto.solvers.problem` (the solvers written against it evaluate compiled knots)."""
    model = problem.state.model
    state = load().MultibodyState(model.saveToString())
    knots = [native_knot(st, state) for st in problem.stages]
    terminal = _TerminalKnot(native_knot(problem.terminal, state))
    return ShootingProblem(np.asarray(problem.x0, float), tuple(knots), terminal, state)
