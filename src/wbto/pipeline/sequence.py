"""A sequence of problems (``segments`` of a description, e.g. the three jumps of
``jump_obstacles``), solved in order, each from the final state of the previous one.

A description with ``segments`` (:func:`wbto.problems.jump.build_jump` with ``jump.count`` > 1)
lists its knots as one plan; each segment ``{name, first_knot, knots, x0, terminal}`` is a
problem of its own: the knots ``first_knot .. first_knot + knots - 1`` with the segment's
terminal entry. :func:`solve_sequence` solves segment 1 from the description's ``x0``, segment
``i`` from the last state of segment ``i - 1`` (its nominal ``x0`` is replaced), and joins the
results into one plan of all knots (:class:`SequenceResult`), so that every later stage
(analysis, physics check, simulation, figures) reads it like any other plan.
"""
from __future__ import annotations

import sys
from types import SimpleNamespace

import numpy as np

from ..analysis.limits import sequence_verdict
from ..problems import build_problem


ONE_START = object()  # solve_sequence: each segment from one start


def segment_description(desc: dict, seg: dict, x0) -> dict:
    """The description of one segment, starting at ``x0`` (nx,): its knots, its phases
    (``first_knot`` counted from the segment's first knot), its terminal entry and its slice of
    the initial guess."""
    first, n = int(seg["first_knot"]), int(seg["knots"])
    knots = desc["knots"][first:first + n]
    contact_before = sum(1 for k in desc["knots"][:first] if k["kind"] == "contact")
    contact_in = sum(1 for k in knots if k["kind"] == "contact")
    sub = {k: v for k, v in desc.items() if k not in ("segments", "knots", "phases", "terminal",
                                                        "initial_guess", "x0")}
    sub["x0"] = [float(v) for v in x0]
    sub["knots"] = knots
    sub["terminal"] = seg["terminal"]
    sub["phases"] = [dict(p, first_knot=p["first_knot"] - first) for p in desc["phases"]
                     if first <= p["first_knot"] < first + n]
    sub["initial_guess"] = {"us": desc["initial_guess"]["us"][contact_before:
                                                               contact_before + contact_in]}
    sub["segment"] = seg["name"]
    return sub


def segment_warm_start(warm: dict | None, seg: dict) -> dict | None:
    """The slice of a saved solution of the whole sequence that belongs to ``seg`` (its other
    keys, e.g. ``from``, kept)."""
    if warm is None:
        return None
    first, n = int(seg["first_knot"]), int(seg["knots"])
    return dict(warm, xs=np.asarray(warm["xs"])[first:first + n + 1],
                us=np.asarray(warm["us"])[first:first + n])


def not_solved(desc: dict, seg: dict, x0, robot) -> SimpleNamespace:
    """The result of a segment that is not solved: status ``not_solved``, the state ``x0`` held
    over its knots, zero controls and gains, no iterations (its cost NaN: none computed)."""
    nu, ndx = len(desc["torque_bounds"]["lower"]), 2 * robot.model.nv
    knots = desc["knots"][int(seg["first_knot"]):int(seg["first_knot"]) + int(seg["knots"])]
    us = [np.zeros(0 if k["kind"] == "impulse" else nu) for k in knots]
    x = np.asarray(x0, float)
    return SimpleNamespace(
        status="not_solved", xs=[x.copy() for _ in range(len(knots) + 1)], us=us,
        K=[np.zeros((u.size, ndx)) for u in us], k=[np.zeros(u.size) for u in us],
        iterations=0, cost=float("nan"), stop=float("nan"), max_gap=float("nan"),
        message="not solved: an earlier segment is certified infeasible", timings={},
        history=[], diagnostics={}, dual_infeasibility=float("nan"),
        max_violation=float("nan"), qp_iterations=0, violation_per_kind={},
        warm_start={"solver": "none", "status": "not_solved", "iterations": 0},
        feasibility={"verdict": "undecided", "evidence": "not solved"})


class SequenceResult:
    """The solver results of the segments joined into one plan: states, controls and gains of
    all knots; ``status`` ``converged`` when every segment converged, else the status of the
    first segment that did not; ``cost`` the sum, ``stop`` / ``max_gap`` the largest, timings
    and iterations summed; ``segments`` one summary per segment."""

    def __init__(self, names, results, first_knots=None):
        self.segments = [{"name": name, "status": r.status, "iterations": r.iterations,
                          "cost": r.cost, "stop": r.stop, "max_gap": r.max_gap,
                          "message": r.message,
                          # the gains solved first (wbto.pipeline.solve.penalty_solve)
                          **({"baumgarte_continuation": r.continuation}
                             if getattr(r, "continuation", None) else {})}
                         for name, r in zip(names, results)]
        failed = [r for r in results if r.status != "converged"]
        self.status = failed[0].status if failed else "converged"
        self.xs = list(results[0].xs) + [x for r in results[1:] for x in list(r.xs)[1:]]
        self.us = [u for r in results for u in r.us]
        self.K = [K for r in results for K in r.K]
        self.k = [k for r in results for k in r.k]
        self.iterations = sum(r.iterations for r in results)
        # the numbers of the solved segments (one not solved has none: not_solved)
        solved = [r for r in results if r.status != "not_solved"] or results
        self.cost = float(sum(r.cost for r in solved))
        self.stop = max(float(r.stop) for r in solved)
        self.max_gap = max(float(r.max_gap) for r in solved)
        self.message = "; ".join(f"{name}: {r.message}" for name, r in zip(names, results))
        self.timings = {}
        for r in results:
            for key, value in r.timings.items():
                self.timings[key] = self.timings.get(key, 0.0) + value
        self.history = [dict(h, segment=name) for name, r in zip(names, results)
                        for h in r.history]
        self.diagnostics = {name: r.diagnostics for name, r in zip(names, results)
                            if r.diagnostics}
        if all(hasattr(r, "dual_infeasibility") for r in results):
            self.dual_infeasibility = max(float(r.dual_infeasibility) for r in solved)
        if all(hasattr(r, "max_violation") for r in results):
            self.max_violation = max(float(r.max_violation) for r in solved)
        if all(hasattr(r, "qp_iterations") for r in results):
            self.qp_iterations = sum(int(r.qp_iterations) for r in results)
            self.violation_per_kind = {}
            for r in results:
                for kind, value in (r.violation_per_kind or {}).items():
                    self.violation_per_kind[kind] = max(self.violation_per_kind.get(kind, 0.0),
                                                        float(value))
            self.warm_start = self._warm_starts(names, results)
        feas = {name: r.feasibility for name, r in zip(names, results)
                if getattr(r, "feasibility", None)}
        self.feasibility = sequence_verdict(
            names, [getattr(r, "feasibility", None) for r in results], first_knots) \
            if feas else None
        if self.feasibility is not None:
            self.diagnostics["verdict"] = {k: self.feasibility[k] for k in ("verdict",
                                                                            "evidence")}

    @staticmethod
    def _warm_starts(names, results) -> dict:
        infos = [dict(getattr(r, "warm_start", None) or {}, segment=name)
                 for name, r in zip(names, results)]
        first = infos[0]
        # a saved penalty solution of the whole sequence: each segment reports its status and
        # iterations (those of the whole plan), counted once; new warm-start solves add up
        from_file = bool(first.get("from_file"))
        out = {"solver": first.get("solver"), "from_file": first.get("from_file"),
               "status": next((i.get("status") for i in infos if i.get("status") != "converged"),
                              first.get("status")),
               "iterations": (int(first.get("iterations") or 0) if from_file else
                              sum(int(i.get("iterations") or 0) for i in infos)),
               "segments": [{k: v for k, v in i.items() if k != "solve_time_s"} for i in infos]}
        times = [i["solve_time_s"] for i in infos if "solve_time_s" in i]
        if times:
            out["solve_time_s"] = float(sum(times))
        return out


def solve_sequence(desc: dict, solve_one, solver_cfg: dict, penalty_cfg: dict | None = None,
                   warm_start: dict | None = None, second_start=ONE_START):
    """(robot, problem of all knots, :class:`SequenceResult`) of a description with
    ``segments``. ``solve_one(sub_description, solver_cfg, penalty_cfg, warm_start)`` solves one
    segment (:func:`wbto.pipeline.solve.solve_description`); ``warm_start`` (a saved solution of
    the whole sequence) is cut into the segments' slices. With ``second_start`` (another saved
    plan of the whole sequence, or None: a new penalty solve) each segment is solved by
    ``solve_one(..., warm_start, other=its slice of second_start)``
    (:func:`wbto.pipeline.solve.solve_segment`: two starts)."""
    x0 = np.asarray(desc["x0"], float)
    names, results, robot = [], [], None
    for seg in desc["segments"]:
        if results and (getattr(results[0], "feasibility", None) or {}).get(
                "verdict") == "infeasible":
            # the first jump is certified infeasible, and so is the sequence
            # (wbto.analysis.limits.sequence_verdict): the later jumps would start from the
            # end of a plan that violates its rows, their solves decide nothing
            print(f"[sequence] {seg['name']}: not solved ({names[0]} is certified infeasible)",
                  file=sys.stderr, flush=True)
            names.append(seg["name"])
            results.append(not_solved(desc, seg, x0, robot))
            continue
        sub = segment_description(desc, seg, x0)
        print(f"[sequence] {seg['name']}: {seg['knots']} knots from knot {seg['first_knot']}",
              file=sys.stderr, flush=True)
        more = ({} if second_start is ONE_START else
                {"other": segment_warm_start(second_start, seg)})
        robot, _, result = solve_one(sub, solver_cfg, penalty_cfg,
                                     segment_warm_start(warm_start, seg), **more)
        print(f"[sequence] {seg['name']}: {result.status} after {result.iterations} "
              f"iterations, cost {result.cost:.6g}", file=sys.stderr, flush=True)
        names.append(seg["name"])
        results.append(result)
        last = np.asarray(result.xs[-1], float)
        if not np.all(np.isfinite(last)):  # nothing to start the next segment from
            print(f"[sequence] {seg['name']} ended in a non-finite state: the next segments "
                  "start from their nominal states", file=sys.stderr, flush=True)
            last = None
        x0 = last if last is not None else np.asarray(
            desc["segments"][min(len(names), len(desc["segments"]) - 1)]["x0"], float)
    roles = ({} if solver_cfg["name"] == "penalty" else
             {"roles": ("cost",), "constraint_roles": ("penalty",)})
    problem = build_problem(desc, robot, **roles)
    return robot, problem, SequenceResult(names, results,
                                          [s["first_knot"] for s in desc["segments"]])
