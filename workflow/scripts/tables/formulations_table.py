"""Table (chapter 6): the thesis's and the executable formulation of each motion in MuJoCo.

Reads, for the (executable, thesis) pairs of experiment ids of ``params.pairs`` and the solver
mode ``params.solver``, the solution JSONs (``formulation``, ``executability.executable``), the
validation JSONs (``upright``, ``fallen_at_s``, ``joint_rmse.plan``, ``final_base_drift_m``)
and, for the controllers of ``params.push_controllers``, the push-study JSONs (the largest
survived push in the hold, :func:`wbto.analysis.difficulty.survived_push`). One row per robot,
pair and controller, the cells of each formulation under its own header. A pair whose plans do
not carry the formulations it claims, or whose JSONs are not among the inputs, stops the script.
No run times (byte-identical rebuilds).
"""
from pathlib import Path

import pandas as pd

from wbto.analysis import latex, tables
from wbto.analysis.difficulty import AT_LEAST, plan_rmse, push_cell
from wbto.analysis.io import load_json, log_of, logged

#: the two formulations, in the order of the column groups (a pair is (executable, thesis))
FORMULATIONS = ("thesis", "executable")
FLAT, UPRIGHT, RMSE, DRIFT, PUSH = ("flat feet", "upright / fell (s)", "RMSE (rad)",
                                    "drift (mm)", "push (BW)")
CELLS = [FLAT, UPRIGHT, RMSE, DRIFT, PUSH]
KEYS = [("", "robot"), ("", "motion"), ("", "controller")]
COLUMNS = pd.MultiIndex.from_tuples(KEYS + [(f, c) for f in FORMULATIONS for c in CELLS])


def outcome(validation: dict):
    """'yes' (upright through plan and hold), else the fall time (s), 'no' when unknown."""
    if validation.get("upright"):
        return "yes"
    fallen = validation.get("fallen_at_s")
    return "no" if fallen is None else float(fallen)


def formulation_cells(solution: dict, validation: dict, study: dict | None) -> list:
    """The CELLS of one plan and controller: raw values (None: not available)."""
    report = solution.get("executability")
    flat = None if report is None else bool(report.get("executable"))
    drift = validation.get("final_base_drift_m")
    drift_mm = 1e3 * float(drift) if validation.get("upright") and drift is not None else None
    return [flat, outcome(validation), plan_rmse(validation), drift_mm, push_cell(study, "hold")]


def index(paths, depth: int) -> dict:
    """{(the last ``depth`` folders of the path, then its stem): path} of input JSONs, e.g.
    (robot, experiment, solver) of data/solutions/{robot}/{experiment}/{solver}.json."""
    out = {}
    for path in paths:
        p = Path(path)
        out[tuple(p.parts[-1 - depth:-1]) + (p.stem,)] = path
    return out


def pick(found: dict, key: tuple, what: str) -> dict:
    if key not in found:
        raise ValueError(f"formulations table: no {what} JSON of {'/'.join(key)} among the "
                         "rule's inputs")
    return load_json(found[key])


def formulation_rows(inputs, robots, pairs, solver, controllers, push_controllers) -> list:
    """The rows of the table (raw cells as in COLUMNS) from ``inputs`` (``solutions``,
    ``validations``, optional ``pushes``: lists of paths)."""
    solutions = index(inputs.solutions, 2)
    validations = index(inputs.validations, 3)
    pushes = index(getattr(inputs, "pushes", None) or [], 3)
    pushed = set(push_controllers)
    rows = []
    for robot in robots:
        for pair in pairs:
            executable, thesis = pair
            plans = dict(zip(("executable", "thesis"), pair))
            metas = {}
            for formulation, experiment in plans.items():
                meta = pick(solutions, (robot, experiment, solver), "solution")
                found = meta.get("formulation", "executable")
                if found != formulation:
                    raise ValueError(
                        f"formulations table: {robot}/{experiment}/{solver} is a plan of the "
                        f"formulation {found!r}, but the pair ({executable}, {thesis}) takes "
                        f"it as {formulation!r}")
                metas[formulation] = meta
            for controller in controllers:
                row = [robot, executable, controller]
                for formulation in FORMULATIONS:
                    key = (robot, plans[formulation], solver, controller)
                    study = (pick(pushes, key, "push-study") if controller in pushed else None)
                    row += formulation_cells(metas[formulation],
                                             pick(validations, key, "validation"), study)
                rows.append(row)
    return rows


def upright_latex(value) -> str:
    return value if isinstance(value, str) else f"{float(value):.2f}"


def push_latex(text: str) -> str:
    """A push cell (escaped) in LaTeX: the lower-bound mark as math."""
    return text.replace(AT_LEAST, "$\\geq$")


#: the format of each formulation's cells (the same under both headers)
CELL_FORMATS = {FLAT: latex.yes_no, UPRIGHT: upright_latex, RMSE: "{:.3f}", DRIFT: "{:.1f}",
                PUSH: push_latex}
FORMATS = {("", "motion"): lambda name: f"\\texttt{{{name}}}",
           **{(f, c): fmt for f in FORMULATIONS for c, fmt in CELL_FORMATS.items()}}


def caption(solver: str, empty: bool) -> str:
    text = (
        "The thesis's formulation of each motion (the plans \\texttt{\\{id\\}\\_thesis}) and "
        "wbto's executable formulation (the default plans \\texttt{\\{id\\}}) in MuJoCo, solver "
        f"mode \\texttt{{{latex.escape(solver)}}}, per robot and controller. "
        "\\emph{flat feet}: whether flat rigid soles can execute the plan "
        "(Table~\\ref{tab:executability}); \\emph{upright}: yes if the robot stayed up through "
        "the plan and the hold, else the time of the fall (s, from the start of the plan); "
        "RMSE: joint RMSE over the planned motion; drift: distance of the floating base from "
        "the held reference at the end of the hold (upright runs); push: the largest lateral "
        "push survived in the hold, as a fraction of the weight ($\\geq$: survived the "
        "largest push tried; 0: falls without a push; --: not studied for this controller).")
    if empty:
        text += " No motion of this build has both formulations."
    return text


def main(smk) -> None:
    p = smk.params
    rows = formulation_rows(smk.input, list(p.robots), [tuple(x) for x in p.pairs], p.solver,
                            list(p.controllers), list(p.push_controllers))
    df = tables.frame(rows, COLUMNS)
    text = tables.latex_table(df, "lll" + "crrrr" * len(FORMULATIONS),
                              caption(p.solver, not rows), "tab:formulations", FORMATS,
                              resize="\\linewidth")
    tables.write(smk.output.tex, smk.output.csv, text, df)


if "snakemake" in globals():
    with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
        main(snakemake)  # noqa: F821
