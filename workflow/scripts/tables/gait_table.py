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

from wbto.analysis import latex, tables
from wbto.analysis.io import load_json, log_of, logged

GAIT = ["step length (m)", "apex (m)", "single supp. (s)", "double supp. (s)", "total (s)",
        "CoM speed (m/s)", "lateral CoM (m)", "peak $\\sum F_z$ (BW)"]
HEADER = ["walk", "robot", "mode"] + GAIT + ["status"]
#: digits of the gait columns (per step: one value per step, in the order of the footsteps)
DIGITS = dict(zip(GAIT, [3, 3, 2, 2, 2, 3, 3, 2]))
PER_STEP = {"step length (m)": "length_m", "apex (m)": "apex_m"}


def fixed(digits: int):
    """The formatter of a gait column: fixed ``digits``, a per-step tuple as '0.400 / 0.400'."""
    def text(value) -> str:
        if isinstance(value, tuple):
            return " / ".join(text(v) for v in value) if value else tables.NA_REP
        return tables.NA_REP if value is None else f"{float(value):.{digits}f}"
    return text


FORMATS = {"walk": lambda name: f"\\texttt{{{name}}}",
           **{c: fixed(d) for c, d in DIGITS.items()}}


def status_text(meta: dict) -> str:
    """Solver status and task (latex.status), with the failed task checks when not met."""
    text = latex.status(meta)
    if meta.get("task_achieved") is False:
        failed = [k for k, v in sorted((meta.get("task_errors") or {}).items())
                  if isinstance(v, dict) and not v.get("ok", True)]
        if failed:
            text += " (" + ", ".join(failed) + ")"
    return text


def gait_cells(meta: dict) -> list:
    """The gait cells of one plan (from its ``walk`` block), step length to peak force: raw
    numbers, a tuple per step for the per-step columns."""
    walk = meta.get("walk") or {}
    steps = walk.get("steps") or []
    per_step = [tuple(s.get(key) for s in steps) for key in PER_STEP.values()]
    return per_step + [walk.get("single_support_s"), walk.get("double_support_s"),
                       walk.get("total_time_s"), walk.get("average_forward_com_speed_mps"),
                       walk.get("max_lateral_com_excursion_m"),
                       walk.get("peak_vertical_grf_bw")]


def shown(cells: list) -> list:
    """The gait cells as the table shows them (two modes share a row when these are equal)."""
    return [FORMATS[c](v) for c, v in zip(GAIT, cells)]


def gait_rows(solutions: dict, robots, experiments, solvers) -> list:
    """Rows (raw cells as in HEADER) of every (walk, robot, mode) in ``solutions`` (keyed by
    (robot, experiment, solver)); modes whose gait cells the table shows alike share a row."""
    rows = []
    for experiment in experiments:
        for robot in robots:
            plans = [(s, solutions[(robot, experiment, s)]) for s in solvers
                     if (robot, experiment, s) in solutions]
            cells = [(s, gait_cells(m), status_text(m)) for s, m in plans]
            if len(cells) > 1 and all(shown(c[1]) == shown(cells[0][1]) for c in cells):
                status = "; ".join(f"{s}: {st}" for s, _, st in cells)
                rows.append([experiment, robot, "both"] + cells[0][1] + [status])
                continue
            for s, gait, st in cells:
                rows.append([experiment, robot, s] + gait + [st])
    return rows


def gait_frame(rows: list):
    return tables.frame(rows, HEADER)


def gait_table(df) -> str:
    """The LaTeX table of the frame ``df`` (:func:`gait_frame`)."""
    caption = ("Gait characteristics of the walks computed from the saved plans: step length "
               "(horizontal displacement of the swing sole from lift-off to touchdown) and apex "
               "height of the swing sole of each step, summed single- and double-support "
               "durations, total time, average forward CoM speed (CoM displacement along the "
               "walking direction over the total time), largest lateral CoM excursion from the "
               "line joining the start and end stances, peak summed vertical ground-reaction "
               "force in body weights (running knots), and the solver status with whether the "
               "plan meets its task (failed checks in parentheses). Mode ``both'': the two "
               "formulations give the same cells.")
    return tables.latex_table(df, "lll" + "r" * len(GAIT) + "p{0.2\\linewidth}", caption,
                              "tab:walk:gait", FORMATS, resize="\\linewidth")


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
        df = gait_frame(rows)
        tables.write(smk.output.tex, smk.output.csv, gait_table(df), df)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821 (injected by Snakemake)
