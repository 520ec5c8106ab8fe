"""Table (chapter 5): is a jump possible that respects every limit? Per robot and sweep point.

Reads the mode-constrained solutions of the sweep points (``data/solutions/{robot}/{point}/
constrained.json``), in which the joint position and velocity limits (the sweep's ``limits``),
the torque box, friction and CoP are hard constraints, and the feasibility boundaries
(``data/sweeps/{robot}/{experiment}_boundary.json``, wbto.pipeline.boundary) when given. Per
point the verdict (wbto.analysis.limits.verdict): *feasible* (converged, task met, every applied
constraint kind violated by at most ``tolerance``; SI units, CoP rows in N m), *infeasible*
(the minimum-violation solve's certificate: the smallest violation it reached and the kinds),
or *undecided* with the status the solve ended with. The bisection midpoints of a boundary are
rows too. Per robot and swept experiment, the largest feasible value closes the table: bisected
with its bracket when the boundary is known, else the largest feasible grid value. No run times.
"""
import json
import logging
from pathlib import Path

from wbto.analysis import latex, limits, tables
from wbto.analysis.io import log_of, logged
from wbto.analysis.limits import load_plans, point_label

HEADER = ["robot", "motion", "plan", "largest violation", "kind", "verdict"]
#: the text columns, plain text with their math ($...$) kept by pandas' latex-math escaping
MATH_COLUMNS = ["motion", "verdict"]
#: the constraint kinds of a constrained jump, as in the solution's ``max_violation``
KINDS = limits.HARD_KINDS
log = logging.getLogger("wbto.tables.limits_hard")


def point_result(meta: dict, tolerance: float) -> dict:
    """``{feasible, status, worst_kind, worst, verdict, minimum}`` of one constrained plan
    (``verdict``: feasible / infeasible / undecided, wbto.analysis.limits.verdict)."""
    v = limits.verdict(meta, tolerance)
    return {"feasible": v["verdict"] == "feasible", "status": v["status"],
            "worst_kind": v["worst_kind"], "worst": v["largest_violation"],
            "verdict": v["verdict"], "minimum": v["smallest_violation"],
            "kinds": v["violated_kinds"], "mv_verdict": v["minimum_violation_verdict"],
            "plan_within_limits": v["plan_within_limits"]}


def verdict_cell(r: dict) -> str:
    """The verdict of one plan as plain text (numbers as :func:`latex.num`, math in $...$)."""
    if r["verdict"] == "feasible":
        return "feasible"
    if r["verdict"] == "infeasible":
        kinds = ", ".join(r["kinds"])
        return (f"infeasible: smallest violation {latex.num(r['minimum'])}"
                + (f" ({kinds})" if kinds else ""))
    text = f"undecided ({r['status']}"
    if r.get("plan_within_limits"):
        return text + "; a plan within every limit, not converged)"
    if r["mv_verdict"]:
        text += f"; minimum-violation solve {r['mv_verdict']}"
        if r["minimum"] is not None:
            text += f", {latex.num(r['minimum'])}"
    return text + ")"


def hard_rows(plans: list, tolerance: float) -> tuple:
    """(rows, largest feasible value per (robot, experiment)) of ``plans`` (as load_plans)."""
    order = limits.order_plans(plans)
    rows, largest = [], {}
    for robot, sweep, meta, _ in order:
        r = point_result(meta, tolerance)
        if r["feasible"]:
            key = (robot, sweep["experiment"])
            largest[key] = max(largest.get(key, float("-inf")), float(sweep["value"]))
        label = point_label(sweep) + (" (bisection)" if sweep.get("bisection") else "")
        if (meta.get("warm_start") or {}).get("screening"):  # above a certified infeasible point
            label += " (screened)"
        rows.append([robot, label, latex.status(meta), r["worst"],
                     None if r["worst"] is None else r["worst_kind"], verdict_cell(r)])
        log.info("%s %s: %s", robot, sweep.get("point"), r)
    return rows, largest


def step_kind(step: dict) -> str:
    """How a boundary step was solved, for its row label: a search past the grid, a step of the
    march from the plan one tolerance below it, a grid point
    re-solved from the plan above it (``warm_from``: that value), a bisection midpoint, a value
    half a tolerance beside an undecided midpoint, that midpoint again from the plan below, the
    bracket's upper end again from the plan at its lower end, or a probe two tolerances above
    it."""
    if step.get("kind") == "search":
        return "search past the grid"
    if step.get("kind") == "march":
        return f"march, from the plan at {step.get('warm_from'):g}"
    if step.get("kind") == "side":
        return "beside an undecided value"
    if step.get("kind") == "confirm":
        return f"bracket's upper end, again from the plan at {step.get('warm_from'):g}"
    if step.get("kind") == "probe":
        return f"probe above the bracket, from the plan at {step.get('warm_from'):g}"
    if step.get("kind") == "retry":
        return f"again from the plan at {step.get('warm_from'):g}"
    if step.get("kind") == "recheck":
        above = step.get("warm_from")
        return "re-solved from the plan " + (f"at {above:g}" if above is not None else "above")
    return "bisection"


def boundary_rows(boundaries: list) -> list:
    """Rows of the bisection solves of the boundary JSONs, in the form of the grid rows."""
    rows = []
    for b in boundaries:
        leaf = b["key"].rsplit(".", 1)[-1]
        for s in b.get("bisection") or []:
            sweep = {"experiment": b["experiment"], "key": b["key"], "value": s["value"]}
            r = {"verdict": s["verdict"], "status": s["status"], "minimum":
                 s["smallest_violation"], "kinds": s["violated_kinds"],
                 "mv_verdict": s.get("minimum_violation_verdict"),
                 "plan_within_limits": s.get("plan_within_limits")}
            worst = s.get("largest_violation")
            kind = step_kind(s)
            rows.append([b["robot"], point_label(sweep) + f" ({kind})", str(s["status"]),
                         worst, None if worst is None else s["worst_kind"], verdict_cell(r)])
        log.info("%s %s boundary (%s): %s", b["robot"], b["experiment"], leaf, b["case_text"])
    return rows


def largest_cell(value, b: dict | None) -> str:
    """The 'largest feasible value' cell (plain text, math in $...$): from the boundary JSON
    ``b`` when given."""
    if b is None:
        return "--" if value is None else f"{value:.2f} m (grid)"
    lo, hi = b.get("largest_feasible"), b.get("smallest_infeasible")
    case = b["case"]
    g = b["bracket_grid"]
    grid = {"bracketed": lambda: f"grid {g['feasible']:.2f}--{g['infeasible']:.2f}",
            "below_grid": lambda: f"searched below the grid's {g['infeasible']:.2f}",
            "above_grid": lambda: f"searched above the grid's {g['feasible']:.2f}"}
    if lo is not None and hi is not None and case in grid:
        how = "marched" if b.get("method") == "march" else "bisected"
        text = (f"{lo:.3f} m ({how} to {latex.num(b['interval_width'])} m: "
                f"feasible {lo:.3f}, infeasible {hi:.3f}; {grid[case]()})")
        if not b.get("resolved"):
            text += f", stopped: {b['bisection_stopped']}"
        return text
    if case == "below_grid" and hi is not None and b.get("resolved"):
        return (f"$<$ {hi:.3f} m (infeasible down to {hi:.3f} m, "
                f"{grid[case]()}: no feasible value)")
    if case == "above_grid":
        return f"$\\ge$ {lo:.2f} m (every grid point feasible: above the grid)"
    if case == "below_grid":
        return f"$<$ {hi:.2f} m (no grid point feasible: below the grid)"
    return ("--" if lo is None else f"{lo:.2f} m (grid)") + " (undecided above)"


def largest_rows(largest: dict, plans: list, boundaries: list = ()) -> list:
    """Rows 'largest feasible value' per robot and experiment (-- when none): bisected with
    its bracket from the boundary JSON when there is one, else the grid's."""
    by_key = {(b["robot"], b["experiment"]): b for b in boundaries}
    out, seen = [], []
    for robot, sweep, _, _ in plans:
        key = (robot, sweep["experiment"])
        if key in seen:
            continue
        seen.append(key)
        leaf = str(sweep["key"]).rsplit(".", 1)[-1]
        out.append([robot, f"{sweep['experiment']}: largest {leaf}", "", "", "",
                    largest_cell(largest.get(key), by_key.get(key))])
    return out


def hard_table(df, tolerance: float) -> str:
    """The LaTeX table of the frame ``df`` (rows of :func:`hard_rows`, :func:`boundary_rows`,
    :func:`largest_rows`)."""
    caption = ("Jumps within every limit (mode constrained: joint position, velocity and torque "
               "limits, friction and CoP as hard constraints), per sweep point: the plan's "
               "status, its largest violation (SI units; CoP in N\\,m) and its kind, and "
               "whether it is feasible (converged, task met, every violation $\\le$ "
               f"{latex.num(tolerance)}"
               "); infeasible: certified by the minimum-violation solve (smallest violation "
               "reached, kinds); undecided: neither, with the status the solve ended with. "
               "Screened: a point above a certified infeasible one of its sweep, solved with "
               "smaller iteration budgets. "
               "Last rows: the largest feasible value, bisected between the grid points where "
               "the grid brackets it.")
    return tables.latex_table(df, "lp{0.17\\linewidth}p{0.12\\linewidth}rlp{0.25\\linewidth}",
                              caption, "tab:jump:limits-hard", {"largest violation": latex.num},
                              math_columns=MATH_COLUMNS)


def load_boundaries(smk) -> list:
    """The boundary JSONs: input ``boundaries`` when the rule names it, else those of
    ``data/sweeps/{robot}/`` next to the solutions' robots that exist."""
    files = smk.input.get("boundaries", None)
    if files is None:
        robots = sorted({Path(p).parent.parent.name for p in smk.input.solutions})
        files = [p for r in robots for p in sorted(Path("data/sweeps", r).glob("*_boundary.json"))]
    files = [files] if isinstance(files, str) else list(files)
    return [json.loads(Path(p).read_text()) for p in files]


def main(smk) -> None:
    with logged(log_of(smk)):
        tolerance = float(smk.params.tolerance)
        plans = load_plans(smk.input.solutions, [])
        boundaries = load_boundaries(smk)
        rows, largest = hard_rows(plans, tolerance)
        rows += boundary_rows(boundaries)
        rows += largest_rows(largest, plans, boundaries)
        df = tables.frame(rows, HEADER)
        tables.write(smk.output.tex, smk.output.csv, hard_table(df, tolerance), df)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821 (injected by Snakemake)
