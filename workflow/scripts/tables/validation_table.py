"""Table (chapter 6): MuJoCo tracking of the planned motions, per robot, experiment, controller.

Reads the validation JSONs only. Per run: whether the robot stayed upright through the plan and
the hold after it ("yes" or "fell at <t> s"), the joint RMSE over the planned motion and the
drift of the floating base from the held reference at the end of the hold. No run times (they
would make the table differ between builds).
"""
from pathlib import Path

from wbto.analysis import latex, sidecar
from wbto.analysis.io import load_json, log_of, logged


def outcome(meta) -> str:
    """'yes' when upright at the end of the hold, else 'fell at <t> s'."""
    if meta.get("upright"):
        return "yes"
    fallen = meta.get("fallen_at_s")
    return "no" if fallen is None else f"fell at {float(fallen):.2f}\\,s"


def plan_rmse(meta):
    rmse = meta.get("joint_rmse")
    if isinstance(rmse, dict):
        return rmse.get("plan", rmse.get("overall"))
    return rmse


def seconds(values) -> str:
    """'3\\,s' for one distinct value, '0.5 / 3\\,s' for several."""
    distinct = sorted({float(v) for v in values if v is not None})
    return " / ".join(latex.num(v) for v in distinct) + "\\,s" if distinct else "an unknown time"


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    header = ["robot", "experiment", "controller", "upright", "joint RMSE (rad)",
              "base drift (m)"]
    rows, holds, tilts, fractions = [], [], [], []
    for path in snakemake.input.validations:
        p = Path(path)
        meta = load_json(p)
        robot, experiment = p.parents[2].name, p.parents[1].name
        holds.append(meta.get("hold_s"))
        thresholds = meta.get("fall_thresholds") or {}
        tilts.append(thresholds.get("max_tilt_deg"))
        fractions.append(thresholds.get("min_base_height_fraction"))
        rows.append([latex.escape(robot), latex.escape(experiment),
                     latex.escape(meta.get("controller", p.stem)), outcome(meta),
                     latex.num(plan_rmse(meta)), latex.num(meta.get("final_base_drift_m"))])
    tilt = sorted({float(v) for v in tilts if v is not None})
    fraction = sorted({float(v) for v in fractions if v is not None})
    fall_text = ""
    if len(tilt) == 1 and len(fraction) == 1:
        fall_text = (f" It has fallen once the base tilts more than {latex.num(tilt[0])}$^\\circ$ "
                     f"from the vertical or drops below {latex.num(fraction[0])} of its nominal "
                     "height.")
    solver = latex.escape(snakemake.params.solver)
    text = "\n".join([
        "\\begin{table}[htbp]", "\\centering", "\\small",
        latex.tabular("llllrr", header, rows),
        f"\\caption{{Tracking of the planned motions (solver mode \\texttt{{{solver}}}) in MuJoCo "
        f"at 1\\,kHz; after the plan the last reference is held for {seconds(holds)}. "
        "\\emph{upright}: whether the robot stayed up through the plan and the hold, else the "
        f"time of the fall (from the start of the plan).{fall_text} Joint RMSE over all joints "
        "during the planned motion; base drift: distance of the floating base from the held "
        "reference at the end of the hold.}",
        "\\label{tab:validation}", "\\end{table}"])
    latex.write(snakemake.output.tex, text)
    sidecar.write_csv(snakemake.output.csv, header, rows)
