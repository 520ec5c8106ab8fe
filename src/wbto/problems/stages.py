"""Knots of a robot problem in the solver's stage interface.

- :class:`ContactStage`: KKT contact dynamics (or free flight) integrated by symplectic Euler,
  ``v' = v + a dt``, ``q' = q ⊕ v' dt``, running cost ``dt * sum(costs)``;
- :class:`ImpulseStage`: touchdown impact, ``q' = q``, ``v' = v+`` (no control);
- :class:`TerminalStage`: terminal cost.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..dynamics import (ContactDynamicsModel, ImpulseDynamicsModel, MultibodyState,
                        contact_dynamics, contact_dynamics_diff, impulse_dynamics,
                        impulse_dynamics_diff)
from ..constraints import stack
from ..costs.sum import CostSum
from ..residuals.base import KnotContext
from ..solvers.problem import StageData, StageModel, TerminalModel


def _constraint_values(constraints, ctx, data):
    data.g = (np.concatenate([c.value(ctx) for c in constraints]) if constraints
              else np.zeros(0))


def _constraint_jacobians(constraints, ctx, data, nu):
    if not constraints:
        return
    jac = [c.residual.calc_diff(ctx) for c in constraints]
    data.Gx = np.vstack([j[0] for j in jac])
    data.Gu = np.vstack([j[1] for j in jac]) if nu else np.zeros((data.Gx.shape[0], 0))


class ConstrainedMixin:
    """Stage inequality constraints ``g_lower <= g(x, u) <= g_upper`` (rows of ``constraints``);
    ``calc`` fills ``data.g`` (nc,), ``calc_diff`` fills ``data.Gx`` (nc, ndx) and
    ``data.Gu`` (nc, nu)."""

    def _init_constraints(self, constraints):
        self.constraints = tuple(constraints)
        self.g_lower, self.g_upper, self.g_kinds = stack(self.constraints)
        self.nc = self.g_lower.shape[0]


class RobotStageData(StageData):
    def __init__(self, stage, dyn_data):
        super().__init__(stage.ndx, stage.nu, stage.nx)
        self.dyn = dyn_data
        # the costs' kinematics (frame placements, joint Jacobians at q) on the dynamics' own
        # pin.Data: the stages update them after the dynamics at the same q (same values), and
        # a pin.Data is about 1 MB whose first allocation dominated creating the solver's data
        self.kin = dyn_data.pin
        self.ctx = KnotContext(stage.model, self.kin, np.zeros(stage.nx), np.zeros(stage.nu),
                               stage.contact_frames)


class ContactStage(ConstrainedMixin, StageModel):
    """Running knot with the rigid sole contacts ``contact_frames`` (possibly none)."""

    kind = "contact"

    def __init__(self, state: MultibodyState, dynamics: ContactDynamicsModel, costs, dt: float,
                 u_lower, u_upper, constraints=()):
        self.state, self.dynamics, self.costs, self.dt = state, dynamics, tuple(costs), dt
        self._init_constraints(constraints)
        self.model = state.model
        self.nx, self.ndx, self.nu = state.nx, state.ndx, state.nv - 6
        self.contact_frames = tuple(dynamics.frame_ids)
        self.cost_sum = CostSum(self.costs, self.contact_frames)
        self.nonnegative_cost = self.cost_sum.nonnegative and self.dt >= 0.0
        self.set_control_bounds(u_lower, u_upper)

    def create_data(self):
        return RobotStageData(self, self.dynamics.create_data())

    def _context(self, data, x, u):
        ctx = data.ctx
        ctx.x, ctx.u = x, u
        ctx.forces, ctx.df_dx, ctx.df_du = data.dyn.forces, data.dyn.df_dx, data.dyn.df_du
        return ctx

    def calc(self, data, x, u):
        nq, model, dt = self.state.nq, self.model, self.dt
        q, v = x[:nq], x[nq:]
        contact_dynamics(self.dynamics, data.dyn, q, v, u)
        data.v_next = v + data.dyn.a * dt
        data.xnext = np.concatenate([pin.integrate(model, q, data.v_next * dt), data.v_next])
        pin.framesForwardKinematics(model, data.kin, q)
        ctx = self._context(data, x, u)
        data.cost = dt * self.cost_sum.value(ctx)
        _constraint_values(self.constraints, ctx, data)

    def calc_diff(self, data, x, u):
        nq, nv, model, dt = self.state.nq, self.state.nv, self.model, self.dt
        q, v = x[:nq], x[nq:]
        contact_dynamics_diff(self.dynamics, data.dyn, q, v, u)
        dyn = data.dyn
        dvn_dx = dt * dyn.da_dx
        dvn_dx[:, nv:] += np.eye(nv)
        dvn_du = dt * dyn.da_du
        step = data.v_next * dt
        Jq = pin.dIntegrate(model, q, step, pin.ArgumentPosition.ARG0)
        Jv = pin.dIntegrate(model, q, step, pin.ArgumentPosition.ARG1)
        data.Fx[:nv] = (dt * Jv) @ dvn_dx
        data.Fx[:nv, :nv] += Jq
        data.Fx[nv:] = dvn_dx
        data.Fu[:nv] = (dt * Jv) @ dvn_du
        data.Fu[nv:] = dvn_du
        pin.computeJointJacobians(model, data.kin, q)
        pin.updateFramePlacements(model, data.kin)
        ctx = self._context(data, x, u)
        self.cost_sum.accumulate(ctx, data, dt)
        _constraint_jacobians(self.constraints, ctx, data, self.nu)


class ImpulseStage(ConstrainedMixin, StageModel):
    """Touchdown knot: impact of the soles ``contact_frames``, ``nu = 0``; costs are not scaled
    by a time step."""

    kind = "impulse"

    def __init__(self, state: MultibodyState, impulse: ImpulseDynamicsModel, costs,
                 constraints=()):
        self.state, self.impulse, self.costs = state, impulse, tuple(costs)
        self._init_constraints(constraints)
        self.model = state.model
        self.nx, self.ndx, self.nu = state.nx, state.ndx, 0
        self.contact_frames = tuple(impulse.frame_ids)
        self.cost_sum = CostSum(self.costs, self.contact_frames)
        self.nonnegative_cost = self.cost_sum.nonnegative
        self.dt = 0.0

    def create_data(self):
        return RobotStageData(self, self.impulse.create_data())

    def _context(self, data, x):
        ctx = data.ctx
        ctx.x, ctx.u = x, np.zeros(0)
        ctx.forces, ctx.df_dx = data.dyn.impulses, data.dyn.dimpulse_dx
        ctx.df_du = np.zeros((ctx.forces.shape[0], 0))
        return ctx

    def calc(self, data, x, u):
        nq = self.state.nq
        q = x[:nq]
        impulse_dynamics(self.impulse, data.dyn, q, x[nq:])
        data.xnext = np.concatenate([q, data.dyn.v_plus])
        pin.framesForwardKinematics(self.model, data.kin, q)
        ctx = self._context(data, x)
        data.cost = self.cost_sum.value(ctx)
        _constraint_values(self.constraints, ctx, data)

    def calc_diff(self, data, x, u):
        nq, nv = self.state.nq, self.state.nv
        q = x[:nq]
        impulse_dynamics_diff(self.impulse, data.dyn, q, x[nq:])
        data.Fx[:] = 0.0
        data.Fx[:nv, :nv] = np.eye(nv)
        data.Fx[nv:] = data.dyn.dvplus_dx
        pin.computeJointJacobians(self.model, data.kin, q)
        pin.updateFramePlacements(self.model, data.kin)
        ctx = self._context(data, x)
        self.cost_sum.accumulate(ctx, data, 1.0, with_u=False)
        _constraint_jacobians(self.constraints, ctx, data, 0)


class TerminalStage(ConstrainedMixin, TerminalModel):
    """Terminal cost and optional pure-state constraints (``g`` (nc,), ``Gx`` (nc, ndx))."""

    kind = "terminal"

    def __init__(self, state: MultibodyState, costs, constraints=()):
        self.state, self.costs, self.model = state, tuple(costs), state.model
        self.cost_sum = CostSum(self.costs)
        self.nonnegative_cost = self.cost_sum.nonnegative
        self._init_constraints(constraints)
        self.nx, self.ndx = state.nx, state.ndx
        self.contact_frames = ()

    def create_data(self):
        data = StageData(self.ndx, 0, self.nx)
        data.kin = self.model.createData()
        data.ctx = KnotContext(self.model, data.kin, np.zeros(self.nx), np.zeros(0))
        return data

    def calc(self, data, x):
        pin.framesForwardKinematics(self.model, data.kin, x[:self.state.nq])
        data.ctx.x = x
        data.cost = self.cost_sum.value(data.ctx)
        _constraint_values(self.constraints, data.ctx, data)

    def calc_diff(self, data, x):
        q = x[:self.state.nq]
        pin.computeJointJacobians(self.model, data.kin, q)
        pin.updateFramePlacements(self.model, data.kin)
        data.ctx.x = x
        self.cost_sum.accumulate(data.ctx, data, 1.0, with_u=False)
        _constraint_jacobians(self.constraints, data.ctx, data, 0)
