"""Table (chapter 4): gait characteristics of the walks, per walk, robot and solver mode.

Reads the solution metadata JSONs only (their ``walk`` block, wbto.analysis.solution.walk_report,
and ``status`` / ``task_achieved`` / ``task_errors``). Per plan: the step length and the apex of
the swing sole of each step, the summed single- and double-support durations, the total time,
the average forward CoM speed, the largest lateral CoM excursion, the peak summed vertical
ground-reaction force (body weights) and the status (whether the solver converged and whether
the plan meets its task; the failed task checks are named). When the gait cells of the two modes
of a walk and robot are the same, they share one row (mode "both") and the status cell names the
status of each mode. No run times (byte-identical rebuilds).
"""
from pathlib import Path

from wbto.analysis import latex, sidecar
from wbto.analysis.io import load_json, log_of, logged

HEADER = ["walk", "robot", "mode", "step length (m)", "apex (m)", "single supp.\\ (s)",
          "double supp.\\ (s)", "total (s)", "CoM speed (m/s)", "lateral CoM (m)",
          "peak $\\sum F_z$ (BW)", "status"]


def fixed(value, digits: int) -> str:
    return "--" if value is None else f"{float(value):.{digits}f}"


def per_step(steps, key, digits) -> str:
    """'0.400 / 0.400': one value per step (in the order of the footsteps)."""
    return " / ".join(fixed(s.get(key), digits) for s in steps) if steps else "--"


def status_text(meta: dict) -> str:
    """Solver status and task (latex.status), with the failed task checks when not met."""
    text = latex.status(meta)
    if meta.get("task_achieved") is False:
        failed = [k for k, v in sorted((meta.get("task_errors") or {}).items())
                  if isinstance(v, dict) and not v.get("ok", True)]
        if failed:
            text += " (" + ", ".join(latex.escape(k) for k in failed) + ")"
    return text


def gait_cells(meta: dict) -> list:
    """The gait cells of one plan (from its ``walk`` block), step length to peak force."""
    walk = meta.get("walk") or {}
    steps = walk.get("steps") or []
    return [per_step(steps, "length_m", 3), per_step(steps, "apex_m", 3),
            fixed(walk.get("single_support_s"), 2), fixed(walk.get("double_support_s"), 2),
            fixed(walk.get("total_time_s"), 2),
            fixed(walk.get("average_forward_com_speed_mps"), 3),
            fixed(walk.get("max_lateral_com_excursion_m"), 3),
            fixed(walk.get("peak_vertical_grf_bw"), 2)]


def gait_rows(solutions: dict, robots, experiments, solvers) -> list:
    """Rows (cells as in HEADER) of every (walk, robot, mode) in ``solutions`` (keyed by
    (robot, experiment, solver)); modes with the same gait cells share a row."""
    rows = []
    for experiment in experiments:
        for robot in robots:
            plans = [(s, solutions[(robot, experiment, s)]) for s in solvers
                     if (robot, experiment, s) in solutions]
            cells = [(s, gait_cells(m), status_text(m)) for s, m in plans]
            name = f"\\texttt{{{latex.escape(experiment)}}}"
            if len(cells) > 1 and all(c[1] == cells[0][1] for c in cells):
                status = "; ".join(f"{latex.escape(s)}: {st}" for s, _, st in cells)
                rows.append([name, latex.escape(robot), "both"] + cells[0][1] + [status])
                continue
            for s, gait, st in cells:
                rows.append([name, latex.escape(robot), latex.escape(s)] + gait + [st])
    return rows


def gait_table(rows: list) -> str:
    """The LaTeX table of ``rows``."""
    body = latex.tabular("lll" + "r" * 8 + "p{0.2\\linewidth}", HEADER, rows)
    caption = ("Gait characteristics of the walks computed from the saved plans: step length "
               "(horizontal displacement of the swing sole from lift-off to touchdown) and apex "
               "height of the swing sole of each step, summed single- and double-support "
               "durations, total time, average forward CoM speed (CoM displacement along the "
               "walking direction over the total time), largest lateral CoM excursion from the "
               "line joining the start and end stances, peak summed vertical ground-reaction "
               "force in body weights (running knots), and the solver status with whether the "
               "plan meets its task (failed checks in parentheses). Mode ``both'': the two "
               "formulations give the same cells.")
    return "\n".join(["\\begin{table}[htbp]", "\\centering", "\\small",
                      "\\resizebox{\\linewidth}{!}{%", body + "}",
                      f"\\caption{{{caption}}}", "\\label{tab:walk:gait}", "\\end{table}"])


def load_solutions(paths) -> dict:
    """{(robot, experiment, solver): metadata} of solution JSON paths."""
    out = {}
    for path in paths:
        p = Path(path)
        out[(p.parent.parent.name, p.parent.name, p.stem)] = load_json(p)
    return out


def main(smk) -> None:
    with logged(log_of(smk)):
        solutions = load_solutions(smk.input.solutions)
        rows = gait_rows(solutions, list(smk.params.robots), list(smk.params.experiments),
                         list(smk.params.solvers))
        latex.write(smk.output.tex, gait_table(rows))
        sidecar.write_csv(smk.output.csv, HEADER, rows)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821 (injected by Snakemake)
