"""Table (chapter 6): MuJoCo tracking of the planned motions, per robot, experiment, controller.

Reads the validation JSONs only. Per run: whether the robot stayed upright through the plan and
the hold after it ("yes", else the time of the fall in the column "fell at (s)"), the joint RMSE
over the planned motion and the drift of the floating base from the held reference at the end of
the hold. No run times (they would make the table differ between builds).
"""
from pathlib import Path

from wbto.analysis import latex, tables
from wbto.analysis.difficulty import plan_rmse
from wbto.analysis.io import load_json, log_of, logged

COLUMNS = ["robot", "experiment", "controller", "upright", "fell at (s)", "joint RMSE (rad)",
           "base drift (m)"]
FORMATS = {"upright": latex.yes_no, "fell at (s)": "{:.2f}", "joint RMSE (rad)": latex.num,
           "base drift (m)": latex.num}


def seconds(values) -> str:
    """'3\\,s' for one distinct value, '0.5 / 3\\,s' for several."""
    distinct = sorted({float(v) for v in values if v is not None})
    return " / ".join(latex.num(v) for v in distinct) + "\\,s" if distinct else "an unknown time"


def run_row(path) -> tuple:
    """(row, hold, fall thresholds) of one validation JSON."""
    p = Path(path)
    meta = load_json(p)
    fallen = meta.get("fallen_at_s")
    upright = bool(meta.get("upright"))
    row = [p.parents[2].name, p.parents[1].name, meta.get("controller", p.stem), upright,
           None if upright or fallen is None else float(fallen), plan_rmse(meta),
           meta.get("final_base_drift_m")]
    return row, meta.get("hold_s"), meta.get("fall_thresholds") or {}


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    runs = [run_row(p) for p in snakemake.input.validations]  # noqa: F821
    df = tables.frame([r for r, _, _ in runs], COLUMNS)
    tilt = sorted({float(t["max_tilt_deg"]) for _, _, t in runs if "max_tilt_deg" in t})
    fraction = sorted({float(t["min_base_height_fraction"]) for _, _, t in runs
                       if "min_base_height_fraction" in t})
    fall_text = ""
    if len(tilt) == 1 and len(fraction) == 1:
        fall_text = (f" It has fallen once the base tilts more than {latex.num(tilt[0])}$^\\circ$ "
                     f"from the vertical or drops below {latex.num(fraction[0])} of its nominal "
                     "height.")
    solver = latex.escape(snakemake.params.solver)  # noqa: F821
    caption = (f"Tracking of the planned motions (solver mode \\texttt{{{solver}}}) in MuJoCo "
               f"at 1\\,kHz; after the plan the last reference is held for "
               f"{seconds([h for _, h, _ in runs])}. \\emph{{upright}}: whether the robot stayed "
               "up through the plan and the hold; \\emph{fell at}: else the time of the fall "
               f"(from the start of the plan).{fall_text} Joint RMSE over all joints during the "
               "planned motion; base drift: distance of the floating base from the held "
               "reference at the end of the hold.")
    text = tables.latex_table(df, "lllcrrr", caption, "tab:validation", FORMATS)
    tables.write(snakemake.output.tex, snakemake.output.csv, text, df)  # noqa: F821
