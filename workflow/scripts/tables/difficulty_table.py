"""Table (chapter 6): how demanding each motion is and how each controller executes it.

Reads the problem descriptions and solutions (wbto.analysis.difficulty: contacts, base motion,
swing-foot height, steps, impacts, peak force, flight), the validation JSONs (upright or the
fall time) and the push studies (the largest survived push during the final hold, and for the
motions with steps during a double support, as fractions of the weight). No run times.
"""
import pandas as pd

from wbto.analysis import latex, tables
from wbto.analysis.difficulty import AT_LEAST, motion_difficulty, push_cell
from wbto.analysis.io import load_json, load_npz, log_of, logged

FEET, COM, STEPS, FLIGHT = "feet", "CoM (m)", "steps", "flight"
MOTION = [("", "robot"), ("", "motion"), (FEET, "min"), (FEET, "max"), (COM, "travel"),
          (COM, "range"), ("", "swing (m)"), (STEPS, "n"), (STEPS, "kind"), ("", "impacts"),
          ("", "peak force (BW)"), (FLIGHT, "phases"), (FLIGHT, "time (s)")]
CONTROLLERS = "per controller"
FORMATS = {(COM, "travel"): "{:.2f}", (COM, "range"): "{:.2f}", ("", "swing (m)"): "{:.2f}",
           ("", "peak force (BW)"): "{:.1f}", (FLIGHT, "time (s)"): "{:.2f}"}


def result_text(validation: dict, study: dict | None) -> str:
    """'up', 'falls 2.4 s' or 'up (0.25 / >=0.5)' (largest survived pushes: hold / double
    support), as plain text."""
    if not validation.get("upright"):
        fallen = validation.get("fallen_at_s")
        return "falls" if fallen is None else f"falls {float(fallen):.1f} s"
    if study is None:
        return "up"
    pushes = [push_cell(study, "hold"), push_cell(study, "double_support")]
    return "up (" + " / ".join(p for p in pushes if p) + ")"


def result_latex(text: str) -> str:
    """A controller's (escaped) cell in LaTeX: the lower-bound mark as math."""
    return text.replace(AT_LEAST, "$\\geq$").replace(" s", "\\,s")


def motion_cells(robot: str, experiment: str, solver: str) -> list:
    """The cells of MOTION of one motion (from its problem description and solution)."""
    desc = load_json(f"data/problems/{robot}/{experiment}.json")
    base = f"data/solutions/{robot}/{experiment}/{solver}"
    meta = load_json(base + ".json")
    d = motion_difficulty(desc, load_npz(base + ".npz"),
                          float(meta["physics_check"]["weight_N"]))
    kind = d["step_kind"][:-1] if d["steps"] == 1 else d["step_kind"]
    return [robot, experiment, d["contacts_min"], d["contacts_max"], d["com_travel_m"],
            d["com_vertical_range_m"], d["swing_height_m"], d["steps"] or None,
            kind if d["steps"] else None, d["impacts"], d["peak_force_bw"],
            d["flight_phases"] or None, d["flight_time_s"] if d["flight_phases"] else None]


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    p = snakemake.params  # noqa: F821
    controllers, pushed = list(p.controllers), set(p.push_controllers)
    columns = pd.MultiIndex.from_tuples(MOTION + [(CONTROLLERS, c) for c in controllers])
    rows = []
    for robot in p.robots:
        for experiment in p.experiments:
            row = motion_cells(robot, experiment, p.solver)
            for c in controllers:
                val = load_json(f"data/validation/{robot}/{experiment}/{p.solver}/{c}.json")
                study = (load_json(f"data/pushes/{robot}/{experiment}/{p.solver}/{c}.json")
                         if c in pushed else None)
                row.append(result_text(val, study))
            rows.append(row)
    df = tables.frame(rows, columns)
    formats = {**FORMATS, **{(CONTROLLERS, c): result_latex for c in controllers}}
    caption = (
        f"Difficulty of the motions (solver mode \\texttt{{{latex.escape(p.solver)}}}, from "
        "the saved plans) and their execution in MuJoCo per controller. \\emph{feet}: feet in "
        "contact (fewest, most); CoM travel: horizontal CoM displacement, range: vertical CoM "
        "range; \\emph{swing}: highest sole above the ground while lifted; \\emph{impacts}: "
        "touchdown impulses; peak force: summed vertical sole force over the weight; "
        "\\emph{flight}: flight phases and their total time. Per controller: \\emph{up} or "
        "the time of the fall; in brackets the largest lateral push (fraction of the weight, "
        "0.1\\,s) survived in the final hold and, for motions with steps, in a double support.")
    text = tables.latex_table(df, "ll" + "r" * 6 + "l" + "r" * 4 + "l" * len(controllers),
                              caption, "tab:difficulty", formats, size="\\scriptsize",
                              resize="\\textwidth")
    tables.write(snakemake.output.tex, snakemake.output.csv, text, df)  # noqa: F821
