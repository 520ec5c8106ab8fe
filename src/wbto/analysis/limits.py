"""Which joint limits a saved plan respects (thesis chapter 5, the "system-limit" table).

Per limit kind (``joint_position``, ``joint_velocity``, ``torque``) a plan either satisfies the
limit or exceeds it in some joints; a torque limit that is satisfied but held at its maximum for
longer than ``reserve_ms`` in one go counts as satisfied "with reserve concerns" (the thesis's
bracketed tick). In mode penalty only the torque box is applied (a hard box on u), so the joint
position and velocity limits can be exceeded and are read off the solution here.

Everything is computed from the saved solution (``{solver}.npz`` arrays and ``{solver}.json``
metadata); nothing is re-solved.

Two torque-time quantities must not be confused:

* ``jump.time_at_torque_limit_ms`` in the solution JSON (wbto.analysis.solution.jump_report) is
  the TOTAL time per joint within 1 % of its torque limit, summed over all running knots, even
  when the knots are far apart;
* the reserve rule here uses the LONGEST CONTIGUOUS run of running knots at the limit, computed
  from the npz (``us``, ``t``, ``knot_kind``, ``tau_limit``). Two separate 30 ms runs give 60 ms
  total but a 30 ms longest run: satisfied, not reserve.

Without the arrays :func:`classify` falls back to the JSON: positions / velocities / torques
from ``limit_excess`` and, for the reserve rule, the total time as an upper bound of the
contiguous run (marked ``"source": "json"``; it can flag a reserve the npz would not).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import latex
from .io import load_json, load_npz

KINDS = ("joint_position", "joint_velocity", "torque")

#: an excess above this counts as exceeding the limit (as in solution.limit_excess)
EXCESS_TOL = 1e-9
#: slack (ms) of the reserve comparison: a run of 5 knots of 0.01 s is 50 ms, not 50.000001 ms
TIME_TOL_MS = 1e-6


def knot_durations(t, knot_kind=None) -> np.ndarray:
    """(N,) duration (s) of each knot: ``t[k+1] - t[k]`` of the (N+1,) knot times ``t`` (s);
    0 at the impulse knots (``knot_kind == "impulse"``, the touchdown impacts take no time)."""
    dts = np.diff(np.asarray(t, float))
    if knot_kind is not None:
        kinds = np.asarray(knot_kind).astype(str)[:len(dts)]
        dts = np.where(kinds == "impulse", 0.0, dts)
    return dts


def longest_runs_ms(mask, dts, impulse=None) -> np.ndarray:
    """(nu,) longest contiguous run (ms) per column of the (N, nu) boolean ``mask`` (True: the
    joint is at its limit at that knot), each knot weighted by its duration ``dts`` (N,) in s.

    An impulse knot (``impulse`` (N,) True) adds no time and does not break a run either: the
    impact is instantaneous, the torque before and after it is held continuously in time
    (it holds no torque in the saved plans anyway: its row of ``us`` is zero)."""
    mask = np.asarray(mask, bool)
    dts = np.asarray(dts, float)
    impulse = np.zeros(len(dts), bool) if impulse is None else np.asarray(impulse, bool)
    best = np.zeros(mask.shape[1])
    run = np.zeros(mask.shape[1])
    for k in range(mask.shape[0]):
        if impulse[k]:
            continue
        run = np.where(mask[k], run + dts[k], 0.0)
        best = np.maximum(best, run)
    return 1e3 * best


def _kind_result(per_joint_excess, names, longest=None, reserve_ms=None, source="npz") -> dict:
    """The classification of one limit kind from its (nu,) largest excess per joint."""
    per_joint_excess = np.asarray(per_joint_excess, float)
    over = np.flatnonzero(per_joint_excess > EXCESS_TOL)
    longest = {} if longest is None else longest
    reserve = sorted((j for j, ms in longest.items() if ms > reserve_ms + TIME_TOL_MS),
                     key=list(names).index) if reserve_ms is not None else []
    status = "exceeded" if len(over) else ("reserve" if reserve else "satisfied")
    return {"status": status, "joints": int(len(over)), "names": [names[i] for i in over],
            "max_excess": float(per_joint_excess.max()) if per_joint_excess.size else 0.0,
            "longest_at_limit_ms": longest, "reserve_names": reserve, "source": source}


def classify(meta: dict, arrays: dict | None = None, reserve_ms: float = 50.0,
             at_limit_fraction: float = 0.99) -> dict:
    """Per limit kind, whether the saved plan respects it.

    Parameters
    ----------
    meta : the solution JSON (uses ``actuated_joints``; without ``arrays`` also
        ``limit_excess`` and ``jump.time_at_torque_limit_ms``).
    arrays : the solution npz, or None: ``xs`` (N+1, nx) states with q = base position (3),
        quaternion (4), joints (nu) [m, -, rad] and v = base twist (6), joints (nu) [rad/s]
        (nq = 7 + nu), ``us`` (N, nu) joint torques [N m] (zero rows at impulse knots), ``t``
        (N+1,) knot times [s], ``knot_kind`` (N,) ("impulse" for the touchdown knots),
        ``tau_limit``, ``v_limit``, ``q_lower``, ``q_upper`` (nu,) [N m, rad/s, rad, rad].
    reserve_ms : a torque held within ``at_limit_fraction`` of its limit for longer than this
        (ms, one contiguous run of running knots) marks a satisfied torque limit as "reserve".
    at_limit_fraction : |u| >= at_limit_fraction * tau_limit counts as at the limit.

    Returns
    -------
    {kind: {"status": "satisfied" | "reserve" | "exceeded", "joints": number of joints that
    exceed the limit (excess > 1e-9), "names": their names, "max_excess": largest excess over
    all knots and joints (rad, rad/s, N m; 0 when satisfied), "longest_at_limit_ms": {joint:
    longest contiguous run at the limit in ms} (torque only, joints with a run > 0; empty for
    the state limits), "reserve_names": joints whose run exceeds ``reserve_ms`` (torque only),
    "source": "npz" | "json"}} for kind in :data:`KINDS`. "reserve" only applies to the torque
    limit and only when no joint exceeds it.
    """
    if arrays is None:
        return _classify_json(meta, reserve_ms)
    us = np.asarray(arrays["us"], float)
    nu = us.shape[1]
    names = list(meta.get("actuated_joints") or [])
    if len(names) != nu:
        names = [f"joint {i}" for i in range(nu)]
    xs = np.asarray(arrays["xs"], float)
    nq = 7 + nu
    q, v = xs[:, 7:nq], xs[:, nq + 6:nq + 6 + nu]
    lo, hi = np.asarray(arrays["q_lower"], float), np.asarray(arrays["q_upper"], float)
    v_lim, tau_lim = np.asarray(arrays["v_limit"], float), np.asarray(arrays["tau_limit"], float)
    kinds = np.asarray(arrays.get("knot_kind", np.array(["contact"] * len(us)))).astype(str)
    impulse = kinds[:len(us)] == "impulse"
    dts = knot_durations(arrays["t"], kinds)
    running = ~impulse
    excess_q = (np.maximum(q - hi, 0) + np.maximum(lo - q, 0)).max(axis=0)
    excess_v = np.maximum(np.abs(v) - v_lim, 0).max(axis=0)
    excess_u = (np.maximum(np.abs(us[running]) - tau_lim, 0).max(axis=0) if running.any()
                else np.zeros(nu))
    at_limit = (np.abs(us) >= at_limit_fraction * tau_lim[None, :]) & running[:, None]
    runs = longest_runs_ms(at_limit, dts, impulse)
    longest = {names[i]: float(runs[i]) for i in range(nu) if runs[i] > 0}
    return {"joint_position": _kind_result(excess_q, names),
            "joint_velocity": _kind_result(excess_v, names),
            "torque": _kind_result(excess_u, names, longest, reserve_ms)}


def _classify_json(meta: dict, reserve_ms: float) -> dict:
    """:func:`classify` from the JSON only (``limit_excess``; the total time at the torque limit
    as an upper bound of the contiguous run)."""
    excess = meta.get("limit_excess") or {}
    names = list(meta.get("actuated_joints") or [])
    out = {}
    for kind in KINDS:
        entry = excess.get(kind) or {}
        over = list(entry.get("exceeding") or [])
        status = "exceeded" if entry.get("joints", len(over)) else "satisfied"
        out[kind] = {"status": status, "joints": int(entry.get("joints", len(over))),
                     "names": over, "max_excess": float(entry.get("max", 0.0)),
                     "longest_at_limit_ms": {}, "reserve_names": [], "source": "json"}
    total = dict(((meta.get("jump") or {}).get("time_at_torque_limit_ms")) or {})
    order = names + sorted(set(total) - set(names))
    reserve = [j for j in order if j in total and total[j] > reserve_ms + TIME_TOL_MS]
    out["torque"]["longest_at_limit_ms"] = total
    out["torque"]["reserve_names"] = reserve
    if out["torque"]["status"] == "satisfied" and reserve:
        out["torque"]["status"] = "reserve"
    return out


def counts(plan: dict) -> bool:
    """Whether a plan counts in the system-limit table: converged and its task achieved."""
    return plan.get("status") == "converged" and plan.get("task_achieved") is not False


# ------------------------------------------------------------ sweep plans (tables)

#: symbol of a swept config leaf in the row label
SYMBOLS = {"height": "h", "length": "l"}


def sweep_of(meta: dict, path=None) -> dict:
    """The ``sweep`` block of a solution JSON ({point, experiment, key, value}); without one,
    parsed from the folder name ``{experiment}@{leaf}={value}`` of ``path`` (key ``jump.{leaf}``
    assumed)."""
    if meta.get("sweep"):
        return dict(meta["sweep"])
    point = Path(path).parent.name if path is not None else ""
    if "@" not in point or "=" not in point:
        raise ValueError(f"{path}: no 'sweep' block and not a sweep point folder ({point!r})")
    experiment, rest = point.split("@", 1)
    leaf, value = rest.split("=", 1)
    return {"point": point, "experiment": experiment, "key": f"jump.{leaf}",
            "value": float(value)}


def point_label(sweep: dict) -> str:
    """'vertical, $h = 0.20$ m' of a sweep block (experiment without the 'jump_' prefix, the
    symbol of the swept leaf, the value in m): plain text with its math, a table cell that
    pandas escapes as ``latex-math`` (which leaves the math alone: a leaf without a symbol is
    escaped here, inside its ``\\text{}``)."""
    motion = str(sweep["experiment"])
    motion = motion[len("jump_"):] if motion.startswith("jump_") else motion
    leaf = str(sweep["key"]).rsplit(".", 1)[-1]
    symbol = SYMBOLS.get(leaf, "\\text{" + latex.escape(leaf) + "}")
    return f"{motion}, ${symbol} = {value_text(sweep['value'])}$ m"


def value_text(value) -> str:
    """A sweep value in m with two decimals, more where it has them (a bisection midpoint:
    0.14375, not 0.14, which would read as another row's value)."""
    text = f"{float(value):.6f}".rstrip("0")
    return text if len(text.split(".")[1]) > 2 else f"{float(value):.2f}"


def load_plans(json_paths, npz_paths=()) -> list:
    """(robot, sweep block, meta, arrays) of solution JSON paths; the npz of the same stem in
    ``npz_paths`` (or next to the JSON) when present, else None (classified from the JSON)."""
    npz = {Path(p).with_suffix(""): p for p in npz_paths}
    plans = []
    for path in json_paths:
        p = Path(path)
        meta = load_json(p)
        arrays_path = npz.get(p.with_suffix(""))
        if arrays_path is None and p.with_suffix(".npz").exists():
            arrays_path = p.with_suffix(".npz")
        arrays = load_npz(arrays_path) if arrays_path is not None else None
        robot = (meta.get("robot") or {}).get("name") or p.parent.parent.name
        plans.append((robot, sweep_of(meta, p), meta, arrays))
    return plans


def order_plans(plans: list) -> list:
    """``plans`` (as :func:`load_plans`) ordered by robot and experiment (in the order of their
    first appearance) and then by the swept value."""
    robots, experiments = [], []
    for robot, sweep, _, _ in plans:
        robots += [robot] if robot not in robots else []
        experiments += [sweep["experiment"]] if sweep["experiment"] not in experiments else []
    return sorted(plans, key=lambda p: (robots.index(p[0]), experiments.index(p[1]["experiment"]),
                                        float(p[1]["value"])))


# ------------------------------------------------- hard limits (mode constrained, verdicts)

#: a plan is within limits when every applied constraint kind is violated by at most this
TOLERANCE = 1e-6
#: the constraint kinds of a constrained jump's ``max_violation`` (cop_distance is derived)
HARD_KINDS = ("joint_position", "joint_velocity", "torque", "friction", "cop")


def within_limits(meta: dict, tolerance: float = TOLERANCE) -> bool:
    """Whether a saved constrained plan is a plan within every limit: converged, task achieved
    (not False), every applied constraint kind of ``max_violation`` at most ``tolerance`` and the
    joint limits among them."""
    viol = meta.get("max_violation") or {}
    kinds = [k for k in HARD_KINDS if k in viol]
    return (meta.get("status") == "converged" and meta.get("task_achieved") is not False
            and bool(kinds) and all(viol[k] is not None and viol[k] <= tolerance for k in kinds)
            and all(k in viol for k in ("joint_position", "joint_velocity")))


def sequence_verdict(names, feasibilities, first_knots=None) -> dict:
    """The verdict of a sequence (``jump_obstacles``, solved segment by segment) from its
    segments' ``feasibility`` dicts (``verdict``, ``evidence``, ``minimum_violation``; None
    where a segment has none), with its evidence:

    * ``feasible``: every segment feasible (a plan within every row for each, in order);
    * ``infeasible``: the **first** segment is certified infeasible. It starts from the
      sequence's own initial state and its rows (its terminal rest included) are those the
      sequence puts on its first jump, so no plan of the sequence meets them. The
      certificate's knots are counted in the whole plan (``first_knots``);
    * ``undecided`` otherwise, also when a later segment is certified infeasible: it starts
      from the end of the segment before, one plan of it among others, so that certificate is
      conditional on it.

    Returns ``{verdict, evidence, segments: {name: verdict}}`` (+ ``minimum_violation`` when
    infeasible)."""
    first_knots = list(first_knots) if first_knots is not None else [0] * len(names)
    feas = [f or {} for f in feasibilities]
    verdicts = [f.get("verdict", "undecided") for f in feas]
    out = {"segments": dict(zip(names, verdicts))}
    if all(v == "feasible" for v in verdicts):
        out.update(verdict="feasible", evidence="every segment is feasible: " + "; ".join(
            f"{n}: {f.get('evidence')}" for n, f in zip(names, feas)))
        return out
    i = next(j for j, v in enumerate(verdicts) if v != "feasible")
    mv = feas[i].get("minimum_violation")
    if i == 0 and verdicts[0] == "infeasible" and mv:
        out.update(verdict="infeasible", evidence=(
            f"segment {names[0]}, the first jump from the sequence's initial state with the "
            f"rows the sequence puts on it (its terminal rest included), is certified "
            f"infeasible: "
            f"{feas[0].get('evidence')}"),
            minimum_violation=dict(mv, violated_knots=sorted(
                int(k) + int(first_knots[0]) for k in mv.get("violated_knots") or [])))
        return out
    cond = (" (conditional on the plan of the segments before it, which fixes its start)"
            if verdicts[i] == "infeasible" else "")
    out.update(verdict="undecided", evidence=f"segment {names[i]} is {verdicts[i]}{cond}")
    return out



def verdict(meta: dict, tolerance: float = TOLERANCE) -> dict:
    """The verdict of one constrained solution JSON with its evidence: ``feasible`` (within
    every limit, :func:`within_limits`), ``infeasible`` (the minimum-violation solve's
    certificate, with which the solver ends ``infeasible``: a stationary point of the violation above
    ``tolerance``) or ``undecided`` (anything else: the status it ended with). Returns
    ``{verdict, status, task_achieved, iterations, largest_violation, worst_kind,
    smallest_violation, violated_kinds, violated_knots, minimum_violation_verdict,
    warm_start_from, plan_within_limits, evidence}`` (the violation fields None where they do
    not apply; ``evidence``: the whole-horizon SQP's statement of what its verdict rests on;
    ``plan_within_limits``: not converged, but a dynamically consistent plan within every limit
    that meets every task check except the solver status, e.g. after the minimum-violation
    solve's restoration: evidence for feasibility, still ``undecided``)."""
    viol = meta.get("max_violation") or {}
    kinds = [k for k in HARD_KINDS if viol.get(k) is not None]
    worst_kind = max(kinds, key=lambda k: viol[k], default=None)
    fz = meta.get("feasibility") or {}
    if meta.get("sequence") and "verdict" not in fz and fz:
        # a sequence whose JSON holds its segments' verdicts only: decided from them
        names = [s["name"] for s in meta["sequence"]]
        fz = sequence_verdict(names, [fz.get(n) for n in names])
    mv = fz.get("minimum_violation") or {}
    out = {"verdict": "undecided", "status": meta.get("status"),
           "task_achieved": meta.get("task_achieved"), "iterations": meta.get("iterations"),
           "largest_violation": viol.get(worst_kind) if worst_kind else None,
           "worst_kind": worst_kind, "smallest_violation": None, "violated_kinds": [],
           "violated_knots": [], "minimum_violation_verdict": fz.get("verdict"),
           "warm_start_from": (meta.get("warm_start") or {}).get("from")}
    # a dynamically consistent plan within every limit whose only missed task check is the
    # solver status (not converged: no optimality): evidence of a feasible jump, but not the
    # verdict `feasible`, which needs a converged plan
    errors = meta.get("task_errors") or {}
    out["plan_within_limits"] = bool(
        meta.get("status") != "converged" and kinds
        and all(viol[k] <= tolerance for k in kinds)
        and all(k in viol for k in ("joint_position", "joint_velocity"))
        and (meta.get("max_dynamics_gap") is not None and meta["max_dynamics_gap"] < 1e-9)
        and errors and all(e.get("ok") for name, e in errors.items() if name != "status"))
    # the whole-horizon SQP (wbto.solvers.sqp) states its verdict with its evidence; its
    # `feasible` without a KKT point (a dynamically exact trajectory meeting every row) counts
    # when the data agree: the plan within every limit and every task check met but the status
    solver_verdict = (meta.get("diagnostics") or {}).get("verdict") or (
        fz if meta.get("sequence") else {})
    out["evidence"] = solver_verdict.get("evidence")
    if within_limits(meta, tolerance):
        out["verdict"] = "feasible"
    elif out["plan_within_limits"] and solver_verdict.get("verdict") == "feasible":
        out["verdict"] = "feasible"
    elif (fz.get("verdict") == "infeasible" and mv.get("max_violation") is not None
          and mv["max_violation"] > tolerance):  # the certificate (the solver: infeasible)
        out.update(verdict="infeasible", smallest_violation=float(mv["max_violation"]),
                   violated_kinds=sorted(k for k, v in (mv.get("per_kind") or {}).items()
                                         if v > tolerance),
                   violated_knots=list(mv.get("violated_knots") or []))
    elif mv.get("max_violation") is not None:  # a minimum-violation solve without a verdict
        out["smallest_violation"] = float(mv["max_violation"])
    return out
