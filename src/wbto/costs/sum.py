"""The cost of a knot: the sum of its costs and the Gauss-Newton derivatives of the sum.

Two implementations that agree to round-off (``tests/test_cost_sum.py``):

- :func:`accumulate_reference`: every cost on its own, ``Rx' g``, ``Rx' diag(h) Rx``, ... with
  the full Jacobians of its residual (the readable definition);
- :class:`CostSum`: the same sum with the structure of the residuals (issue 11: in a
  double-support knot this generic accumulation took about 75 % of ``calc_diff``):

  * a control residual ``u - u_ref`` has ``Ru = I``, ``Rx = 0``: its terms go straight onto the
    diagonal of ``Luu`` and into ``Lu`` (no products);
  * the rows of every wrench residual ``A w_c`` of the same contact are linear in its wrench
    ``w_c`` (6,): they are stacked into one matrix with their intervals and weights, evaluated
    in one go, and their gradient and Hessian are summed in wrench space (``A' g``, ``A' diag(h)
    A``, (6,), (6, 6)) and mapped through ``dw_c/dx`` (6, ndx) and ``dw_c/du`` (6, nu) once per
    contact, instead of once per residual;
  * a state residual ``x ⊖ x_ref`` of a free-flyer robot with one-dof joints has
    ``Rx = blockdiag(J6, I)`` (``J6`` (6, 6) on the base rows): products on that block only;
  * selections of the state (joint positions and velocities, the rest velocities:
    ``tangent_rows``) go straight onto entries of ``Lx`` and the diagonal of ``Lxx``;
  * residuals of ``q`` only (frames, CoM: ``configuration_only``) are stacked and their
    products taken on the (nv, nv) block once;
  * the other residuals as in the reference; all summed unscaled and scaled once.
"""
from __future__ import annotations

import numpy as np

from . import QuadraticBarrier, WeightedQuadratic
from ..residuals.contact_wrench import WrenchLinearResidual
from ..residuals.state import ControlResidual, StateResidual


def accumulate_reference(costs, ctx, data, scale: float, with_u: bool = True) -> None:
    """``data.Lx`` (ndx,), ``Lxx`` (ndx, ndx) and, ``with_u``, ``Lu`` (nu,), ``Luu`` (nu, nu),
    ``Lxu`` (ndx, nu) of ``scale * sum(costs)``, each cost with its full Jacobians."""
    data.Lx[:] = 0.0
    data.Lxx[:] = 0.0
    if with_u:
        data.Lu[:] = 0.0
        data.Luu[:] = 0.0
        data.Lxu[:] = 0.0
    for cost in costs:
        Lx, Lu, Lxx, Lxu, Luu = cost.derivatives(ctx)
        data.Lx += scale * Lx
        data.Lxx += scale * Lxx
        if with_u:
            data.Lu += scale * Lu
            data.Luu += scale * Luu
            data.Lxu += scale * Lxu


class _WrenchRows:
    """The wrench costs of a knot stacked: rows ``A w`` of the wrenches ``w`` (6 nc,) of all its
    contacts (``A`` (nr, 6 nc), one block of columns per contact), with the intervals and weights
    of their activations (a weighted quadratic is the interval [0, 0] that keeps its curvature
    at ``r = 0``)."""

    def __init__(self, costs, contact_frames):
        frames = list(contact_frames)
        blocks, lo, hi, w, quad = [], [], [], [], []
        for c in costs:
            res, act = c.residual, c.activation
            if res.frame_id not in frames:
                raise ValueError(f"cost '{c.name}': frame {res.frame_id} is not a contact of "
                                 f"the knot (contacts {frames})")
            block = np.zeros((res.A.shape[0], 6 * len(frames)))
            i = frames.index(res.frame_id)
            block[:, 6 * i:6 * i + 6] = res.A
            blocks.append(block)
            nr = res.A.shape[0]
            if isinstance(act, QuadraticBarrier):
                lo.append(act.lower)
                hi.append(act.upper)
                quad.append(np.zeros(nr, bool))
            else:  # WeightedQuadratic
                lo.append(np.zeros(nr))
                hi.append(np.zeros(nr))
                quad.append(np.ones(nr, bool))
            w.append(c.weight * act.weights)
        self.A = np.vstack(blocks)
        self.lower, self.upper = np.concatenate(lo), np.concatenate(hi)
        self.weights, self.quadratic = np.concatenate(w), np.concatenate(quad)

    def excess(self, forces):
        """(nr,) distance of the rows ``A w`` outside their intervals (signed)."""
        r = self.A @ forces
        return r - np.clip(r, self.lower, self.upper)


class CostSum:
    """The costs of one knot, grouped by the structure of their residuals (immutable; see the
    module docstring). ``value`` and ``accumulate`` give the same sum and derivatives as
    ``Cost.value`` and :func:`accumulate_reference` (to round-off). ``contact_frames``: the
    frame ids of the knot's contacts, in the order of ``ctx.forces``."""

    def __init__(self, costs, contact_frames=()):
        self.costs = tuple(costs)
        self.control = tuple(c for c in self.costs if isinstance(c.residual, ControlResidual))
        wrench = tuple(c for c in self.costs if isinstance(c.residual, WrenchLinearResidual)
                       and isinstance(c.activation, (QuadraticBarrier, WeightedQuadratic)))
        self.wrench = _WrenchRows(wrench, contact_frames) if wrench else None
        self.state = tuple(c for c in self.costs if type(c.residual) is StateResidual
                           and getattr(c.residual.state, "euclidean_joints", False))
        self.selection = tuple(c for c in self.costs if c.residual.tangent_rows is not None)
        self.configuration = tuple(c for c in self.costs if c.residual.configuration_only
                                   and id(c) not in {id(d) for d in wrench + self.state})
        grouped = {id(c) for c in (self.control + wrench + self.state + self.selection
                                   + self.configuration)}
        self.generic = tuple(c for c in self.costs if id(c) not in grouped)

        ndx = self.costs[0].residual.ndx if self.costs else 0
        self._diag = (np.arange(ndx), np.arange(ndx))
        # every cost a weighted square with nonnegative weights: the sum is never negative
        self.nonnegative = all(
            c.weight >= 0.0 and isinstance(c.activation, (WeightedQuadratic, QuadraticBarrier))
            and bool(np.all(c.activation.weights >= 0.0)) for c in self.costs)

    def value(self, ctx) -> float:
        """``sum(costs)`` at the knot context ``ctx``."""
        total = (sum(c.value(ctx) for c in self.generic) + sum(c.value(ctx) for c in self.state)
                 + sum(c.value(ctx) for c in self.selection)
                 + sum(c.value(ctx) for c in self.configuration)
                 + sum(c.value(ctx) for c in self.control))
        if self.wrench is not None:
            e = self.wrench.excess(ctx.forces)
            total += 0.5 * float(self.wrench.weights @ (e * e))
        return total

    def accumulate(self, ctx, data, scale: float, with_u: bool = True) -> None:
        """Fill ``data.Lx``, ``Lxx`` (and ``with_u``: ``Lu``, ``Luu``, ``Lxu``) with the
        Gauss-Newton derivatives of ``scale * sum(costs)``."""
        ndx = data.Lx.shape[0]
        Lx, Lxx = np.zeros(ndx), np.zeros((ndx, ndx))
        nu = data.Lu.shape[0] if with_u else 0
        Lu, Luu, Lxu = np.zeros(nu), np.zeros((nu, nu)), np.zeros((ndx, nu))
        for cost in self.generic:
            r = cost.residual.calc(ctx)
            Rx, Ru = cost.residual.calc_diff(ctx)
            g, h = cost.activation.gradient_hessian(r)
            g, h = cost.weight * g, cost.weight * h
            hRx = h[:, None] * Rx
            Lx += Rx.T @ g
            Lxx += Rx.T @ hRx
            if nu:
                hRu = h[:, None] * Ru
                Lu += Ru.T @ g
                Luu += Ru.T @ hRu
                Lxu += Rx.T @ hRu
        if self.configuration:
            # residuals of q only: their rows stacked, products on the (nv, nv) block
            nv = ndx // 2
            Jq, gs, hs = [], [], []
            for cost in self.configuration:
                g, h = cost.activation.gradient_hessian(cost.residual.calc(ctx))
                Jq.append(cost.residual.calc_diff(ctx)[0][:, :nv])
                gs.append(cost.weight * g)
                hs.append(cost.weight * h)
            Jq, g, h = np.vstack(Jq), np.concatenate(gs), np.concatenate(hs)
            Lx[:nv] += Jq.T @ g
            Lxx[:nv, :nv] += Jq.T @ (h[:, None] * Jq)
        hd = np.zeros(ndx)  # diagonal of Lxx from the selections and the state rows 6..
        for cost in self.selection:
            # Rx = rows of the identity: gradient and Hessian go onto those entries
            rows = cost.residual.tangent_rows
            g, h = cost.activation.gradient_hessian(cost.residual.calc(ctx))
            Lx[rows] += cost.weight * g
            hd[rows] += cost.weight * h
        if self.state:
            # Rx = blockdiag(J6, I): J6 (6, 6) on the base rows, identity on all others
            for cost in self.state:
                res = cost.residual
                g, h = cost.activation.gradient_hessian(res.calc(ctx))
                g, h = cost.weight * g, cost.weight * h
                J6 = res.state.jdifference_base(res.x_ref, ctx.x)
                Lx[:6] += J6.T @ g[:6]
                Lx[6:] += g[6:]
                Lxx[:6, :6] += J6.T @ (h[:6, None] * J6)
                hd[6:] += h[6:]
        if self.state or self.selection:
            Lxx[self._diag] += hd
        if nu:
            diag = np.zeros(nu)
            for cost in self.control:
                g, h = cost.activation.gradient_hessian(cost.residual.calc(ctx))
                Lu += cost.weight * g
                diag += cost.weight * h
            Luu[np.diag_indices(nu)] += diag
        if self.wrench is not None:
            rows = self.wrench
            e = rows.excess(ctx.forces)
            h = rows.weights * ((e != 0.0) | rows.quadratic)
            gw = rows.A.T @ (rows.weights * e)           # (6 nc,)
            Hw = rows.A.T @ (h[:, None] * rows.A)        # (6 nc, 6 nc)
            HWx = Hw @ ctx.df_dx
            Lx += ctx.df_dx.T @ gw
            Lxx += ctx.df_dx.T @ HWx
            if nu:
                HWu = Hw @ ctx.df_du
                Lu += ctx.df_du.T @ gw
                Luu += ctx.df_du.T @ HWu
                Lxu += ctx.df_dx.T @ HWu
        data.Lx[:] = scale * Lx
        data.Lxx[:] = scale * Lxx
        if with_u:
            data.Lu[:] = scale * Lu
            data.Luu[:] = scale * Luu
            data.Lxu[:] = scale * Lxu
