"""Table (chapter 3): penalty vs constrained formulation, per motion (experiment) and robot.

Reads the solution metadata JSONs only. Iterations of mode `constrained` include its warm start
(the penalty solve it starts from), shown as "own (+warm start)". No solve times (they would make
the table differ between builds; the solve rule writes them to ``logs/timings/solve/``). A kind
that the experiment does not apply (no entry in `max_violation`, e.g. joint
limits) is shown as the largest limit excess of the solution (`limit_excess`) in parentheses; a
stability term that it does not apply (e.g. the CoP in the static walk) as '--'. The experiments
are the jumps and the walks (``MODES_EXPERIMENTS``), in the order of the config.
"""
from pathlib import Path

from wbto.analysis import latex, sidecar
from wbto.analysis.io import load_json, log_of, logged

# (key in max_violation, column header); limit kinds have a fallback in limit_excess
KINDS = [("cop", "CoP (N\\,m)"), ("friction", "friction (N)"),
         ("joint_position", "$q$ (rad)"), ("joint_velocity", "$\\dot q$ (rad/s)"),
         ("torque", "$\\tau$ (N\\,m)")]
LIMIT_KINDS = {"torque", "joint_position", "joint_velocity"}


def sig(value):
    """Three significant digits (scientific below 1e-3, as latex.num)."""
    if isinstance(value, (int, float)) and value and 1e-3 <= abs(value) < 1e5:
        return f"{value:.3g}"
    return latex.num(value)


def violation(meta, kind):
    """(cell text, applied?) of one kind."""
    viol = meta.get("max_violation") or {}
    if kind in viol:
        return sig(viol[kind]), True
    excess = (meta.get("limit_excess") or {}).get(kind) or {}
    if kind in LIMIT_KINDS and excess.get("max") is not None:
        return f"({sig(excess['max'])})", False
    return "--", False


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    robots = list(snakemake.params.robots)
    experiments = list(snakemake.params.experiments)
    solvers = list(snakemake.params.solvers)
    solutions = {}
    for path in snakemake.input.solutions:
        p = Path(path)
        solutions[(p.parent.parent.name, p.parent.name, p.stem)] = load_json(p)

    header = (["robot", "mode", "status", "iter.", "cost"]
              + [h for _, h in KINDS])
    ncols = len(header)
    lines, cells_csv = [], []
    not_applied = False
    unused = False  # a kind that an experiment does not apply and that is no limit ('--')
    for e, experiment in enumerate(experiments):
        if e:
            lines.append("\\midrule")
        lines.append(f"\\multicolumn{{{ncols}}}{{l}}{{\\texttt{{{latex.escape(experiment)}}}}} \\\\")
        for robot in robots:
            for solver in solvers:
                meta = solutions.get((robot, experiment, solver))
                if meta is None:
                    continue
                cells = []
                for kind, _ in KINDS:
                    text, applied = violation(meta, kind)
                    not_applied |= not applied and text != "--"
                    unused |= text == "--"
                    cells.append(text)
                row = ([latex.escape(robot), latex.escape(solver),
                        latex.status(meta), latex.iterations(meta),
                        latex.num(meta.get("cost"), 5)] + cells)
                lines.append(" & ".join(row) + " \\\\")
                cells_csv.append([experiment] + row)
    body = "\n".join([
        f"\\begin{{tabular}}{{llllr{'r' * len(KINDS)}}}", "\\toprule",
        " & ".join(header[:5]) + f" & \\multicolumn{{{len(KINDS)}}}{{c}}{{max.\\ violation}} \\\\",
        f"\\cmidrule(lr){{6-{ncols}}}",
        " & ".join([""] * 5 + [h for _, h in KINDS]) + " \\\\",
        "\\midrule", *lines, "\\bottomrule", "\\end{tabular}"])
    caption = ("Penalty vs constrained formulation: solver status (and whether the plan meets its "
               "task), iterations (mode constrained: "
               "its own iterations + those of its penalty warm start), final cost and the largest "
               "violation of each constraint kind over the trajectory (CoP: the four linear rows "
               "$A\\,w \\ge 0$; friction: the pyramid and unilaterality rows, in N\\,s at "
               "an impulse knot).")
    if not_applied:
        caption += (" Values in parentheses: limits not applied by the experiment; largest "
                    "excess of the limit instead.")
    if unused:
        caption += " A dash: a stability term that the experiment does not apply."
    text = "\n".join([
        "\\begin{table}[htbp]", "\\centering", "\\small", "\\resizebox{\\linewidth}{!}{%",
        body + "}", f"\\caption{{{caption}}}", "\\label{tab:modes}", "\\end{table}"])
    latex.write(snakemake.output.tex, text)
    sidecar.write_csv(snakemake.output.csv, ["experiment"] + header, cells_csv)
