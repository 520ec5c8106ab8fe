"""The abstract multi-stage optimal-control problem that the solvers know.

A problem is an initial state ``x0``, a state space (``integrate``/``difference`` on a manifold),
``N`` running stages and a terminal stage. The solvers see nothing else: no robot, no contact,
no experiment. A stage model is immutable; its data (``create_data``) holds the work buffers.

Running stage ``k`` maps ``(x_k, u_k)`` to ``x_{k+1} = f_k(x_k, u_k)`` and costs ``l_k(x_k, u_k)``;
``calc_diff`` provides the derivatives in tangent coordinates:

- ``Fx`` (ndx, ndx), ``Fu`` (ndx, nu): ``f(x ⊕ dx, u + du) ≈ f(x, u) ⊕ (Fx dx + Fu du)``;
- ``Lx`` (ndx,), ``Lu`` (nu,), ``Lxx`` (ndx, ndx), ``Lxu`` (ndx, nu), ``Luu`` (nu, nu).

Stages with ``nu == 0`` (for example an impact) have no control. ``u_lower``/``u_upper``
(nu,) are box bounds on the controls (``-inf``/``+inf`` where unbounded).
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np


class StateSpace(ABC):
    """A state manifold of dimension ``nx`` with tangent dimension ``ndx``."""

    nx: int
    ndx: int

    @abstractmethod
    def integrate(self, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """``x ⊕ dx``: (nx,), (ndx,) -> (nx,)."""

    @abstractmethod
    def difference(self, x0: np.ndarray, x1: np.ndarray) -> np.ndarray:
        """``x1 ⊖ x0``: the (ndx,) tangent vector with ``x0 ⊕ (x1 ⊖ x0) = x1``."""


class EuclideanSpace(StateSpace):
    """R^n with ordinary addition; used by small reference problems."""

    def __init__(self, n: int):
        self.nx = self.ndx = n

    def integrate(self, x, dx):
        return x + dx

    def difference(self, x0, x1):
        return x1 - x0


class StageData:
    """Work buffers of one running stage, allocated once by ``StageModel.create_data``."""

    def __init__(self, ndx: int, nu: int, nx: int):
        self.xnext = np.zeros(nx)
        self.cost = 0.0
        self.Fx = np.zeros((ndx, ndx))
        self.Fu = np.zeros((ndx, nu))
        self.Lx = np.zeros(ndx)
        self.Lu = np.zeros(nu)
        self.Lxx = np.zeros((ndx, ndx))
        self.Lxu = np.zeros((ndx, nu))
        self.Luu = np.zeros((nu, nu))
        self.g = np.zeros(0)
        self.Gx = np.zeros((0, ndx))
        self.Gu = np.zeros((0, nu))


class StageModel(ABC):
    """One running stage: discrete dynamics and cost with derivatives.

    Optional inequality constraints ``g_lower <= g(x, u) <= g_upper`` (``nc`` rows): ``calc``
    then fills ``data.g`` (nc,) and ``calc_diff`` ``data.Gx`` (nc, ndx), ``data.Gu`` (nc, nu).
    ``g_kinds`` (nc,) names the kind of each row for diagnostics.
    """

    nx: int
    ndx: int
    nu: int
    nc: int = 0
    g_lower = np.zeros(0)
    g_upper = np.zeros(0)
    g_kinds: tuple = ()
    # True when ``data.cost`` is never negative (sums of weighted squares)
    nonnegative_cost: bool = False

    def cost_lower_bound(self) -> float:
        """A constant below every value of ``data.cost`` (``-inf``: none known). With it a
        solver may stop a trial rollout as soon as the cost so far plus the bounds of the knots
        still to come exceeds what it would accept."""
        return 0.0 if self.nonnegative_cost else -np.inf

    _u_lower = None
    _u_upper = None

    def set_control_bounds(self, lower=None, upper=None) -> None:
        """Box ``lower <= u <= upper`` (nu,); ``None`` leaves that side unbounded."""
        self._u_lower = None if lower is None else np.asarray(lower, float)
        self._u_upper = None if upper is None else np.asarray(upper, float)

    @property
    def u_lower(self) -> np.ndarray:
        return np.full(self.nu, -np.inf) if self._u_lower is None else self._u_lower

    @property
    def u_upper(self) -> np.ndarray:
        return np.full(self.nu, np.inf) if self._u_upper is None else self._u_upper

    def create_data(self) -> StageData:
        return StageData(self.ndx, self.nu, self.nx)

    @abstractmethod
    def calc(self, data: StageData, x: np.ndarray, u: np.ndarray) -> None:
        """Fill ``data.xnext`` (nx,) and ``data.cost``."""

    @abstractmethod
    def calc_diff(self, data: StageData, x: np.ndarray, u: np.ndarray) -> None:
        """Fill the derivatives; ``calc`` has been called at the same point."""


class TerminalModel(ABC):
    """Terminal cost ``l_N(x_N)``; its data uses ``cost``, ``Lx`` and ``Lxx``.

    Optional pure-state constraints ``g_lower <= g(x_N) <= g_upper`` (``nc`` rows) as for a
    stage: ``calc`` fills ``data.g`` (nc,), ``calc_diff`` ``data.Gx`` (nc, ndx)."""

    nx: int
    ndx: int
    nu = 0
    nc: int = 0
    g_lower = np.zeros(0)
    g_upper = np.zeros(0)
    g_kinds: tuple = ()
    nonnegative_cost: bool = False  # as for StageModel

    def cost_lower_bound(self) -> float:
        """As :meth:`StageModel.cost_lower_bound`."""
        return 0.0 if self.nonnegative_cost else -np.inf

    def create_data(self) -> StageData:
        return StageData(self.ndx, 0, self.nx)

    @abstractmethod
    def calc(self, data: StageData, x: np.ndarray) -> None:
        """Fill ``data.cost``."""

    @abstractmethod
    def calc_diff(self, data: StageData, x: np.ndarray) -> None:
        """Fill ``data.Lx`` (ndx,) and ``data.Lxx`` (ndx, ndx)."""


@dataclass(frozen=True)
class ShootingProblem:
    """``x0`` (nx,), running stages ``stages`` (N), ``terminal`` model and the state space."""

    x0: np.ndarray
    stages: tuple
    terminal: TerminalModel
    state: StateSpace

    @property
    def horizon(self) -> int:
        return len(self.stages)

    def rollout(self, us) -> list:
        """States ``xs`` (N+1) of the nonlinear dynamics from ``x0`` under controls ``us``."""
        xs = [np.array(self.x0, dtype=float)]
        for stage, u in zip(self.stages, us):
            data = stage.create_data()
            stage.calc(data, xs[-1], u)
            xs.append(data.xnext.copy())
        return xs


def row_violation(g, lower, upper) -> np.ndarray:
    """Distance of each constraint row ``g`` (nc,) outside ``[lower, upper]`` (nc,), >= 0."""
    return np.maximum(g - upper, 0.0) + np.maximum(lower - g, 0.0)


def changeable_rows(problem: "ShootingProblem", x0, u0) -> list:
    """(nc,) bool per stage: the rows a solver can change. All but the pure state rows of
    knot 0 (rows whose ``Gu`` is zero there, or every row of a knot 0 without control): they
    depend on the fixed ``x_0`` only."""
    masks = [np.ones(st.nc, bool) for st in problem.stages]
    st0 = problem.stages[0]
    if st0.nc and st0.nu:
        d = st0.create_data()
        st0.calc(d, np.asarray(x0, float), np.asarray(u0, float))
        st0.calc_diff(d, np.asarray(x0, float), np.asarray(u0, float))
        masks[0] = np.any(d.Gu != 0.0, axis=1)
    elif st0.nc:
        masks[0] = np.zeros(st0.nc, bool)
    return masks
