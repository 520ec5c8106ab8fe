"""wbto problem description -> the same optimal-control problem in Crocoddyl (peer venv only).

Runs in ``benchmarks/peers/.venv`` (pin 4.0.0 + crocoddyl 3.2.1 + mim-solvers 0.3.0, wbto
installed there with ``--no-deps``): the robot model is built by wbto's own loader
(``wbto.robots.load_robot``: reduction, rotor armature, nominal posture), the description by
wbto's builders (``wbto.pipeline.generate.describe``) or read from the JSON that
``wbto.pipeline`` writes. Every knot of the description becomes a Crocoddyl action model:

- contact knot: ``DifferentialActionModelContactFwdDynamics`` (6D ``ContactModel6D`` in the sole
  frame, LOCAL, Baumgarte gains ``[alpha, beta]`` of the description, no inverse damping) or, in
  flight, ``DifferentialActionModelFreeFwdDynamics``, integrated by
  ``IntegratedActionModelEuler`` (``v' = v + a dt``, ``q' = q ⊕ v' dt``: wbto's symplectic
  Euler), running cost ``dt * l``;
- impulse knot: ``ActionModelImpulseFwdDynamics`` (``ImpulseModel6D``, restitution of the
  description), cost not scaled;
- terminal: ``IntegratedActionModelEuler`` of a free-dynamics model with ``dt = 0`` (cost only).

Terms (``residual.type`` of the description -> Crocoddyl residual):

============== ===============================================================================
state          ``ResidualModelState`` (``x ⊖ x_ref``), ``ActivationModelWeightedQuad``
control        ``ResidualModelControl``
frame_placement ``ResidualModelFramePlacement`` (``log6(oMref^-1 oMf)``)
com_position   ``ResidualModelCoMPosition``
velocity       all velocities: ``ResidualModelState`` with zero weights on the positions; a
               subset (the terminal rest rows): :class:`VelocityRows` (a Python residual)
joint_position ``ResidualModelState`` with ``x_ref = (neutral, 0)``: the bounds on the joint rows
joint_velocity (``6..`` / ``nv + 6..``), none on the others (the walks' applied limits)
wrench_linear  row selection of the sole wrench: ``ResidualModelContactForce`` (6 rows, LOCAL)
               with zero weight on the rows not selected
friction       ``ResidualModelContactFrictionCone`` (``FrictionCone(I, mu, 4, inner=False)``):
               the rows of wbto's ``friction_matrix``, the last one (``f_z >= f_min``) with the
               opposite sign
cop            ``ResidualModelContactCoPPosition`` (``CoPSupport(I, (2 X, 2 Y))``): the rows
               of wbto's ``cop_matrix`` permuted
============== ===============================================================================

``mode="constrained"`` (CSQP): terms of role ``cost`` are costs; terms of role ``penalty``
(friction, CoP, touchdown placement, terminal rest) are ``ConstraintModelResidual`` rows with
wbto's set (``lower == upper`` for the equalities); the torque box is a constraint row set
``ResidualModelControl`` in ``[-tau_max, tau_max]`` on every running knot (mim-solvers' CSQP
takes bounds only through constraint models). ``mode="penalty"`` (Box-FDDP): every term is a
cost (the quadratic barriers as ``ActivationModel(Weighted)QuadraticBarrier``) and the torque
box the action models' control bounds.

:func:`build` also returns, per knot, the map from Crocoddyl's stacked constraint rows
(``ConstraintModelManager`` stacks them in the order of the constraint names) to wbto's rows:
``g_wbto = sign * g_croc[index]`` (see ``check_same_problem.py``).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin  # noqa: F401  (import before crocoddyl/mim_solvers: shared libraries)
import crocoddyl

ROOT = Path(__file__).resolve().parents[2]
TORQUE_BOX = "torque_box"
# Crocoddyl row -> wbto row: wbto row i = SIGN[i] * croc row PERM[i]
FRICTION_PERM, FRICTION_SIGN = [0, 1, 2, 3, 4], [1.0, 1.0, 1.0, 1.0, -1.0]
COP_PERM, COP_SIGN = [3, 2, 0, 1], [1.0, 1.0, 1.0, 1.0]


class VelocityRows(crocoddyl.ResidualModelAbstract):
    """``r = v[indices]``: wbto's ``velocity`` residual on a subset of the velocities (the
    terminal rest rows); a Python residual, used on the terminal knot only."""

    def __init__(self, state, indices, nu):
        self.indices = np.asarray(indices, int)
        super().__init__(state, len(self.indices), nu, False, True, False)
        self.nq, self.nv = state.nq, state.nv
        self._Rx = np.zeros((len(self.indices), state.ndx))
        self._Rx[np.arange(len(self.indices)), self.nv + self.indices] = 1.0

    def calc(self, data, x, u=None):
        data.r[:] = np.asarray(x)[self.nq + self.indices]

    def calcDiff(self, data, x, u=None):
        data.Rx[:, :] = self._Rx


def load_description(path=None, robot_cfg=None, experiment_cfg=None) -> dict:
    """The problem description: the JSON that ``wbto.pipeline`` writes (``path``), else built
    in-process from the configs the way ``wbto.pipeline.generate`` does."""
    if path is not None:
        return json.loads(Path(path).read_text())
    from wbto.config import load_config
    from wbto.pipeline.generate import describe
    robot_cfg = robot_cfg or ROOT / "configs" / "robots" / "talos.yaml"
    experiment_cfg = experiment_cfg or ROOT / "configs" / "experiments" / "jump_forward.yaml"
    return describe(load_config(robot_cfg, "robot"), load_config(experiment_cfg, "experiment"))


def _se3(d):
    return pin.SE3(np.array(d["rotation"], float), np.array(d["translation"], float))


def _bounds(values, default):
    return np.array([default if v is None else float(v) for v in values], float)


class Builder:
    """Crocoddyl models of a description on a wbto robot (see the module docstring)."""

    def __init__(self, desc: dict, robot, mode: str = "constrained"):
        if mode not in ("constrained", "penalty"):
            raise ValueError(f"mode: '{mode}' (allowed: constrained, penalty)")
        self.desc, self.robot, self.mode = desc, robot, mode
        self.model = robot.model
        self.state = crocoddyl.StateMultibody(self.model)
        self.actuation = crocoddyl.ActuationModelFloatingBase(self.state)
        self.nu = self.actuation.nu
        self.nv = self.model.nv
        self.u_lower = np.array(desc["torque_bounds"]["lower"], float)
        self.u_upper = np.array(desc["torque_bounds"]["upper"], float)
        b = desc["baumgarte"]
        self.gains = np.array([float(b["alpha"]), float(b["beta"])])
        self.restitution = float(desc.get("restitution", 0.0))

    # ----- residuals --------------------------------------------------------------------------
    def fid(self, foot):
        return self.robot.feet[foot].frame_id

    def residual(self, spec: dict, nu: int, impulse=False):
        """(Crocoddyl residual, activation weights or None, row map (perm, sign) to wbto rows).

        The weights are those that make ``0.5 w' r_c^2`` equal to wbto's activation of the
        description's residual (zeros on rows that wbto's residual does not have)."""
        kind, st, nv = spec["type"], self.state, self.nv
        fwddyn = True
        if kind == "state":
            return crocoddyl.ResidualModelState(st, np.array(spec["reference"], float), nu), None, None
        if kind == "control":
            return crocoddyl.ResidualModelControl(st, np.array(spec["reference"], float)), None, None
        if kind == "frame_placement":
            return (crocoddyl.ResidualModelFramePlacement(st, self.model.getFrameId(spec["frame"]),
                                                          _se3(spec), nu), None, None)
        if kind == "com_position":
            return crocoddyl.ResidualModelCoMPosition(st, np.array(spec["reference"], float), nu), None, None
        if kind == "velocity":
            idx = [int(i) for i in spec["indices"]]
            if idx == list(range(nv)):
                xref = np.concatenate([self.robot.q_nominal, np.zeros(nv)])
                w = np.concatenate([np.zeros(nv), np.ones(nv)])
                return crocoddyl.ResidualModelState(st, xref, nu), w, (list(range(nv, 2 * nv)),
                                                                       [1.0] * nv)
            return VelocityRows(st, idx, nu), None, None
        if kind in ("joint_position", "joint_velocity"):
            # x ⊖ x_ref with x_ref = (neutral q, 0): rows 6.. are the (revolute) joint angles,
            # rows nv + 6.. the joint velocities; the other rows get no weight / no bounds
            xref = np.concatenate([pin.neutral(self.model), np.zeros(nv)])
            first = 6 if kind == "joint_position" else nv + 6
            rows = list(range(first, first + nv - 6))
            w = np.zeros(2 * nv)
            w[rows] = 1.0
            return crocoddyl.ResidualModelState(st, xref, nu), w, (rows, [1.0] * len(rows))
        if kind == "wrench_linear":
            A = np.array(spec["matrix"], float)
            rows = [int(np.flatnonzero(a)[0]) for a in A]
            if not np.allclose(A, np.eye(6)[rows]):
                raise ValueError("wrench_linear: only row selections of the wrench are mapped")
            w = np.zeros(6)
            w[rows] = 1.0
            res = crocoddyl.ResidualModelContactForce(st, self.fid(spec["foot"]), pin.Force.Zero(),
                                                      6, nu, fwddyn)
            return res, w, (rows, [1.0] * len(rows))
        if kind == "friction":
            cone = crocoddyl.FrictionCone(np.eye(3), float(spec["mu"]), 4, False)
            res = crocoddyl.ResidualModelContactFrictionCone(st, self.fid(spec["foot"]), cone, nu,
                                                             fwddyn)
            return res, None, (FRICTION_PERM, FRICTION_SIGN)
        if kind == "cop":
            box = np.array([2.0 * spec["half_length"], 2.0 * spec["half_width"]], float)
            support = crocoddyl.CoPSupport(np.eye(3), box)
            res = crocoddyl.ResidualModelContactCoPPosition(st, self.fid(spec["foot"]), support,
                                                            nu, fwddyn)
            return res, None, (COP_PERM, COP_SIGN)
        raise ValueError(f"residual.type: '{kind}' is not mapped to Crocoddyl")

    @staticmethod
    def _to_croc_bounds(lower, upper, rowmap, nr):
        """wbto's set (lower, upper) of its rows -> bounds of the Crocoddyl rows."""
        if rowmap is None:
            return lower.copy(), upper.copy()
        lb, ub = np.full(nr, -np.inf), np.full(nr, np.inf)
        for i, (j, s) in enumerate(zip(*rowmap)):
            lb[j], ub[j] = (lower[i], upper[i]) if s > 0 else (-upper[i], -lower[i])
        return lb, ub

    def _term_set(self, term):
        if "set" in term:
            return (_bounds(term["set"]["lower"], -np.inf), _bounds(term["set"]["upper"], np.inf))
        act = term["activation"]
        return _bounds(act["lower"], -np.inf), _bounds(act["upper"], np.inf)

    def cost(self, term, nu, impulse=False):
        res, w_map, rowmap = self.residual(term["residual"], nu, impulse)
        act = term["activation"]
        nr = res.nr
        if act["type"] == "weighted_quadratic":
            w = np.array(act["weights"], float)
            if w_map is not None:  # wbto rows -> Crocoddyl rows
                wc = np.zeros(nr)
                for i, (j, s) in enumerate(zip(*rowmap)):
                    wc[j] = w[i]
                w = wc
            return crocoddyl.CostModelResidual(self.state, crocoddyl.ActivationModelWeightedQuad(w), res)
        if act["type"] == "quadratic_barrier":
            lo, hi = self._term_set({"activation": act})
            lb, ub = self._to_croc_bounds(lo, hi, rowmap, nr)
            bounds = crocoddyl.ActivationBounds(lb, ub)
            if act.get("weights") is not None:
                w = np.array(act["weights"], float)
                if rowmap is not None:
                    wc = np.zeros(nr)
                    for i, (j, s) in enumerate(zip(*rowmap)):
                        wc[j] = w[i]
                    w = wc
                a = crocoddyl.ActivationModelWeightedQuadraticBarrier(bounds, w)
            else:
                a = crocoddyl.ActivationModelQuadraticBarrier(bounds)
            return crocoddyl.CostModelResidual(self.state, a, res)
        raise ValueError(f"activation.type: '{act['type']}' is not mapped")

    # ----- knots ------------------------------------------------------------------------------
    def _costs_constraints(self, terms, nu, impulse=False, running=True):
        """(CostModelSum, ConstraintModelManager or None, row map of the constraint rows)."""
        costs = crocoddyl.CostModelSum(self.state, nu)
        cons = crocoddyl.ConstraintModelManager(self.state, nu)
        hard = {}  # name -> (nr, rowmap)
        cost_roles = ("cost",) if self.mode == "constrained" else ("cost", "penalty")
        for t in terms:
            if t["role"] in cost_roles:
                costs.addCost(t["name"], self.cost(t, nu, impulse), float(t["weight"]))
            elif self.mode == "constrained" and t["role"] == "penalty":
                res, _, rowmap = self.residual(t["residual"], nu, impulse)
                lo, hi = self._term_set(t)
                lb, ub = self._to_croc_bounds(lo, hi, rowmap, res.nr)
                cons.addConstraint(t["name"], crocoddyl.ConstraintModelResidual(self.state, res, lb, ub))
                hard[t["name"]] = (res.nr, rowmap)
        if self.mode == "constrained" and running and nu:
            res = crocoddyl.ResidualModelControl(self.state, nu)
            cons.addConstraint(TORQUE_BOX, crocoddyl.ConstraintModelResidual(
                self.state, res, self.u_lower, self.u_upper))
        # wbto's row order (terms in description order) from Crocoddyl's (names sorted)
        offsets, k = {}, 0
        names = sorted(hard) + ([TORQUE_BOX] if (self.mode == "constrained" and running and nu) else [])
        for name in sorted(names):
            offsets[name] = k
            k += hard[name][0] if name in hard else nu
        index, sign = [], []
        for t in terms:
            if t["name"] not in hard:
                continue
            nr, rowmap = hard[t["name"]]
            perm, sg = rowmap if rowmap is not None else (list(range(nr)), [1.0] * nr)
            index += [offsets[t["name"]] + j for j in perm]
            sign += list(sg)
        use_cons = self.mode == "constrained" and k > 0
        return costs, (cons if use_cons else None), {"index": index, "sign": sign, "ng": k}

    def contact_knot(self, knot):
        nu = self.nu
        costs, cons, rows = self._costs_constraints(knot["terms"], nu)
        if knot["contacts"]:
            contacts = crocoddyl.ContactModelMultiple(self.state, nu)
            for f in knot["contacts"]:
                contacts.addContact(f"contact_{f}", crocoddyl.ContactModel6D(
                    self.state, self.fid(f), _se3(knot["placements"][f]), pin.LOCAL, nu,
                    self.gains))
            args = (self.state, self.actuation, contacts, costs) + ((cons,) if cons else ())
            dam = crocoddyl.DifferentialActionModelContactFwdDynamics(*args, 0.0, True)
        else:
            args = (self.state, self.actuation, costs) + ((cons,) if cons else ())
            dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(*args)
        if self.mode == "penalty":
            dam.u_lb, dam.u_ub = self.u_lower, self.u_upper
        iam = crocoddyl.IntegratedActionModelEuler(dam, float(knot["dt"]))
        return iam, rows

    def impulse_knot(self, knot):
        costs, cons, rows = self._costs_constraints(knot["terms"], 0, impulse=True, running=False)
        impulses = crocoddyl.ImpulseModelMultiple(self.state)
        for f in knot["contacts"]:
            impulses.addImpulse(f"impulse_{f}", crocoddyl.ImpulseModel6D(self.state, self.fid(f),
                                                                         pin.LOCAL))
        args = (self.state, impulses, costs) + ((cons,) if cons else ())
        return crocoddyl.ActionModelImpulseFwdDynamics(*args, self.restitution, 0.0, True), rows

    def terminal(self):
        costs, cons, rows = self._costs_constraints(self.desc["terminal"]["terms"], self.nu,
                                                    running=False)
        args = (self.state, self.actuation, costs) + ((cons,) if cons else ())
        dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(*args)
        return crocoddyl.IntegratedActionModelEuler(dam, 0.0), rows

    def problem(self):
        running, rowmaps = [], []
        for knot in self.desc["knots"]:
            m, rows = (self.impulse_knot(knot) if knot["kind"] == "impulse"
                       else self.contact_knot(knot))
            running.append(m)
            rowmaps.append(rows)
        terminal, rows = self.terminal()
        rowmaps.append(rows)
        x0 = np.array(self.desc["x0"], float)
        return crocoddyl.ShootingProblem(x0, running, terminal), rowmaps


def build(desc: dict, mode: str = "constrained", robot=None):
    """(crocoddyl.ShootingProblem, robot, row maps per knot incl. terminal) of a description."""
    if robot is None:
        from wbto.robots import load_robot
        robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    problem, rowmaps = Builder(desc, robot, mode).problem()
    return problem, robot, rowmaps


def initial_guess(desc: dict, problem, kind: str = "nominal"):
    """wbto's initial guess (``wbto.problems.build.initial_guess``) for a Crocoddyl problem:
    the description's quasi-static torques (zero at impulses and in flight) and the initial
    state repeated (``nominal``) or the Crocoddyl rollout of those torques (``rollout``)."""
    us_contact = iter(desc["initial_guess"]["us"])
    us = [np.array(next(us_contact), float) if m.nu else np.zeros(0)
          for m in problem.runningModels]
    if kind == "nominal":
        return [np.array(problem.x0, float) for _ in range(problem.T + 1)], us
    if kind == "rollout":
        return list(problem.rollout(us)), us
    raise ValueError(f"initial guess '{kind}' (allowed: nominal, rollout)")


if __name__ == "__main__":
    import argparse
    import time
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--description", help="problem JSON written by wbto.pipeline (generate)")
    ap.add_argument("--robot-config")
    ap.add_argument("--experiment-config")
    ap.add_argument("--mode", default="constrained", choices=("constrained", "penalty"))
    ap.add_argument("--boxfddp", action="store_true", help="solve the penalty build with "
                    "Crocoddyl's Box-FDDP from the nominal guess (wbto penalty.yaml: at most 500 "
                    "iterations, stop 1e-7, initial regularisation 0.1)")
    a = ap.parse_args()
    if a.boxfddp:
        a.mode = "penalty"
    t = time.perf_counter()
    desc = load_description(a.description, a.robot_config, a.experiment_config)
    problem, robot, _ = build(desc, a.mode)
    xs, us = initial_guess(desc, problem)
    print(f"{desc['robot']['name']}/{desc['experiment']} ({a.mode}): {problem.T} knots, "
          f"nx {problem.nx}, nu {robot.nu}, built in {time.perf_counter() - t:.2f} s; cost at the "
          f"nominal guess {problem.calc(xs, us):.10g}")
    if a.boxfddp:
        solver = crocoddyl.SolverBoxFDDP(problem)
        solver.th_stop = 1e-7
        t = time.perf_counter()
        solver.solve(xs, us, 500, False, 0.1)
        print(f"Box-FDDP: {solver.iter} iterations, {time.perf_counter() - t:.2f} s, cost "
              f"{solver.cost:.10g}, stop {solver.stop:.2e}, gaps feasible {solver.isFeasible}")
