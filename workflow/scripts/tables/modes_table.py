"""Table (chapter 3): penalty vs constrained formulation, per motion (experiment) and robot.

Reads the solution metadata JSONs only. Iterations of mode `constrained` include its warm start
(the penalty solve it starts from), shown as "own (+warm start)". No solve times (they would make
the table differ between builds; the solve rule writes them to ``logs/timings/solve/``). A kind
that the experiment does not apply (no entry in `max_violation`, e.g. joint
limits) is shown as the largest limit excess of the solution (`limit_excess`) in parentheses; a
stability term that it does not apply (e.g. the CoP in the static walk) as '--'. The experiments
are the jumps and the walks (``MODES_EXPERIMENTS``), in the order of the config.
"""
from functools import partial
from pathlib import Path

import pandas as pd

from wbto.analysis import latex, tables
from wbto.analysis.io import load_json, log_of, logged

# (key in max_violation, column header); limit kinds have a fallback in limit_excess
KINDS = [("cop", "CoP (N$\\,$m)"), ("friction", "friction (N)"),
         ("joint_position", "$q$ (rad)"), ("joint_velocity", "$\\dot q$ (rad/s)"),
         ("torque", "$\\tau$ (N$\\,$m)")]
LIMIT_KINDS = {"torque", "joint_position", "joint_velocity"}
PLAN_COLUMNS = ["experiment", "robot", "mode", "status", "iter.", "cost"]
GROUP = "max. violation"
COLUMNS = pd.MultiIndex.from_tuples([("", c) for c in PLAN_COLUMNS]
                                    + [(GROUP, h) for _, h in KINDS])
COST_DIGITS = 5
FORMATS = {("", "experiment"): lambda name: f"\\texttt{{{name}}}",
           ("", "cost"): partial(latex.num, digits=COST_DIGITS),
           **{(GROUP, h): latex.sig for _, h in KINDS}}


def violation(meta, kind):
    """(value, applied?) of one kind: the largest violation, else the largest limit excess of
    a limit that the experiment does not apply, else None."""
    viol = meta.get("max_violation") or {}
    if kind in viol:
        return viol[kind], True
    excess = (meta.get("limit_excess") or {}).get(kind) or {}
    if kind in LIMIT_KINDS and excess.get("max") is not None:
        return excess["max"], False
    return None, False


def modes_frame(solutions: dict, experiments, robots, solvers) -> tuple:
    """(frame, cells of a limit not applied as (row, column)) of every plan in ``solutions``
    (keyed by (robot, experiment, solver)), by experiment, robot and mode."""
    rows, excess = [], []
    for experiment in experiments:
        for robot in robots:
            for solver in solvers:
                meta = solutions.get((robot, experiment, solver))
                if meta is None:
                    continue
                cells = []
                for kind, header in KINDS:
                    value, applied = violation(meta, kind)
                    if value is not None and not applied:
                        excess.append((len(rows), (GROUP, header)))
                    cells.append(value)
                rows.append([experiment, robot, solver, latex.status(meta),
                             latex.iterations(meta), meta.get("cost")] + cells)
    return tables.frame(rows, COLUMNS), excess


def in_parentheses(value) -> str:
    """A limit excess (the limit not applied): in parentheses."""
    return f"({latex.sig(value)})"


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    smk = snakemake  # noqa: F821
    solutions = {}
    for path in smk.input.solutions:
        p = Path(path)
        solutions[(p.parent.parent.name, p.parent.name, p.stem)] = load_json(p)
    df, excess = modes_frame(solutions, list(smk.params.experiments), list(smk.params.robots),
                             list(smk.params.solvers))
    caption = ("Penalty vs constrained formulation: solver status (and whether the plan meets its "
               "task), iterations (mode constrained: "
               "its own iterations + those of its penalty warm start), final cost and the largest "
               "violation of each constraint kind over the trajectory (CoP: the four linear rows "
               "$A\\,w \\ge 0$; friction: the pyramid and unilaterality rows, in N\\,s at "
               "an impulse knot).")
    if excess:
        caption += (" Values in parentheses: limits not applied by the experiment; largest "
                    "excess of the limit instead.")
    if df[[(GROUP, h) for _, h in KINDS]].isna().any(axis=None):
        caption += " A dash: a stability term that the experiment does not apply."
    cells = [([row], column, in_parentheses) for row, column in excess]
    text = tables.latex_table(df, "lllllr" + "r" * len(KINDS), caption, "tab:modes", FORMATS,
                              resize="\\linewidth", cell_formats=cells)
    tables.write(smk.output.tex, smk.output.csv, text, df)
