"""Table (chapter 5): is a jump possible that respects every limit? Per robot and sweep point.

Reads the mode-constrained solutions of the sweep points (``data/solutions/{robot}/{point}/
constrained.json``), in which the joint position and velocity limits (the sweep's ``limits``),
the torque box, friction and CoP are hard constraints. A point is *feasible* when its plan
converged, meets its task and every applied constraint kind is violated by at most
``tolerance`` (SI units; the CoP rows in N m); otherwise the table gives the status and, when
the minimum-violation solve ran (wbto.solvers.feasibility), its verdict and the smallest
violation it reached. Per robot and swept experiment, the largest feasible value of the grid
closes the table (bisection between grid points is not done here). No run times.
"""
import logging

from wbto.analysis import latex, limits, sidecar
from wbto.analysis.io import log_of, logged
from wbto.analysis.limits import load_plans, point_label

HEADER = ["robot", "motion", "plan", "largest violation", "verdict"]
#: the constraint kinds of a constrained jump, as in the solution's ``max_violation``
KINDS = ("joint_position", "joint_velocity", "torque", "friction", "cop")
log = logging.getLogger("wbto.tables.limits_hard")


def point_result(meta: dict, tolerance: float) -> dict:
    """``{feasible, status, worst_kind, worst, verdict, minimum}`` of one constrained plan."""
    viol = meta.get("max_violation") or {}
    worst_kind = max((k for k in KINDS if k in viol), key=lambda k: viol[k], default=None)
    worst = viol.get(worst_kind) if worst_kind else None
    feasible = (meta.get("status") == "converged" and meta.get("task_achieved") is not False
                and worst is not None and worst <= tolerance
                and all(k in viol for k in ("joint_position", "joint_velocity")))
    fz = meta.get("feasibility") or {}
    minimum = (fz.get("minimum_violation") or {}).get("max_violation")
    return {"feasible": bool(feasible), "status": meta.get("status"), "worst_kind": worst_kind,
            "worst": worst, "verdict": fz.get("verdict"), "minimum": minimum}


def hard_rows(plans: list, tolerance: float) -> tuple:
    """(rows, largest feasible value per (robot, experiment)) of ``plans`` (as load_plans)."""
    order = limits.order_plans(plans)
    rows, largest = [], {}
    for robot, sweep, meta, _ in order:
        r = point_result(meta, tolerance)
        worst = ("--" if r["worst"] is None else
                 f"{latex.num(r['worst'])} ({latex.escape(r['worst_kind'])})")
        if r["feasible"]:
            verdict = "feasible"
            key = (robot, sweep["experiment"])
            largest[key] = max(largest.get(key, float("-inf")), float(sweep["value"]))
        elif r["verdict"]:
            verdict = (f"none found: {latex.escape(r['verdict'])}, smallest violation "
                       f"{latex.num(r['minimum'])}" if r["minimum"] is not None
                       else f"none found: {latex.escape(r['verdict'])}")
        else:
            verdict = "none found"
        rows.append([latex.escape(robot), point_label(sweep), latex.status(meta), worst, verdict])
        log.info("%s %s: %s", robot, sweep.get("point"), r)
    return rows, largest


def largest_rows(largest: dict, plans: list) -> list:
    """Rows 'largest feasible value' per robot and experiment of the grid (-- when none)."""
    out, seen = [], []
    for robot, sweep, _, _ in plans:
        key = (robot, sweep["experiment"])
        if key in seen:
            continue
        seen.append(key)
        leaf = str(sweep["key"]).rsplit(".", 1)[-1]
        value = largest.get(key)
        out.append([latex.escape(robot), latex.escape(f"{sweep['experiment']}: largest {leaf}"),
                    "", "", "--" if value is None else f"{value:.2f}\\,m (grid)"])
    return out


def hard_table(rows: list, tolerance: float) -> str:
    body = latex.tabular("lllll", HEADER, rows)
    caption = ("Jumps within every limit (mode constrained: joint position, velocity and torque "
               "limits, friction and CoP as hard constraints), per sweep point: the plan's "
               "status, its largest violation (SI units; CoP in N\\,m) and whether it is "
               f"feasible (converged, task met, every violation $\\le$ {latex.num(tolerance)}"
               "); otherwise the minimum-violation verdict and the smallest violation found. "
               "Last rows: the largest feasible value of the grid.")
    return "\n".join(["\\begin{table}[htbp]", "\\centering", "\\small", body,
                      f"\\caption{{{caption}}}", "\\label{tab:jump:limits-hard}",
                      "\\end{table}"])


def main(smk) -> None:
    with logged(log_of(smk)):
        tolerance = float(smk.params.tolerance)
        plans = load_plans(smk.input.solutions, [])
        rows, largest = hard_rows(plans, tolerance)
        rows += largest_rows(largest, plans)
        latex.write(smk.output.tex, hard_table(rows, tolerance))
        sidecar.write_csv(smk.output.csv, HEADER, rows)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821 (injected by Snakemake)
