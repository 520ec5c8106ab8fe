"""Table (chapter 6): can flat rigid soles execute each plan? Per robot, experiment and mode.

Reads the solution metadata JSONs only (their ``executability`` and ``formulation``,
:func:`wbto.analysis.admissibility.contact_admissibility`): the worst sink and slip of a sole
in contact against where it landed (mm), its rotation (deg), the smallest CoP margin to the sole
edge (mm, negative outside), the worst yaw-moment row (N m, positive outside its bound), the
smallest joint-range margin (rad, negative outside) and the verdict with the failed conditions.
"""
from pathlib import Path

from wbto.analysis import latex, tables
from wbto.analysis.admissibility import summary
from wbto.analysis.io import load_json, log_of, logged

COLUMNS = ["robot", "experiment", "formulation", "mode", "sink (mm)", "slip (mm)", "turn (deg)",
           "CoP margin (mm)", "yaw (N m)", "joint margin (rad)", "executable"]
FORMATS = {"experiment": lambda name: f"\\texttt{{{name}}}",  # (name escaped by latex_table)
           **{c: latex.sig for c in COLUMNS[4:10]}}
SHORT = {"normal_force": "$f_z$", "friction": "friction", "cop": "CoP", "yaw_moment": "yaw",
         "sole_sink": "sink", "sole_lift": "lift", "sole_slip": "slip",
         "sole_rotation": "turn", "joint_range": "$q$"}


def verdict(report: dict) -> str:
    if report["executable"]:
        return "yes"
    return "no (" + ", ".join(SHORT.get(n, n) for n in report["failed"]) + ")"


def plan_row(path) -> list | None:
    p = Path(path)
    meta = load_json(p)
    report = meta.get("executability")
    if report is None:  # a solve whose analysis failed (fallback results)
        return None
    s = summary(report)
    yaw = report["checks"]["yaw_moment"]["value"]
    return [p.parent.parent.name, p.parent.name, meta.get("formulation", "executable"), p.stem,
            s["sink_mm"], s["slip_mm"],
            s["rotation_deg"], s["cop_margin_mm"], yaw, s["joint_margin_rad"],
            verdict(report)]


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    smk = snakemake  # noqa: F821
    rows = [r for r in (plan_row(p) for p in smk.input.solutions) if r is not None]
    df = tables.frame(rows, COLUMNS)
    limits = load_json(smk.input.solutions[0])["executability"]["limits"] if rows else {}
    caption = ("Can flat rigid soles execute the plans? Per plan, over every knot and foot in "
               "contact: how far a sole sinks into the ground, slips and turns against where it "
               "landed, the smallest margin of the centre of pressure to the sole's edge "
               "(negative: outside the sole), the largest violation of the sole's yaw-moment "
               "bounds (positive: outside) and the smallest margin of a joint to its range "
               "(negative: outside). \\emph{formulation}: \\texttt{executable}, wbto's default, or "
               "\\texttt{thesis}, the thesis's formulation kept as a variant (the experiment "
               "id's suffix \\texttt{\\_thesis}). ")
    if limits:
        caption += (f"A plan is executable when the soles move by at most "
                    f"{latex.num(1e3 * limits['sole_normal_m'])}\\,mm along the normal and "
                    f"{latex.num(1e3 * limits['sole_tangential_m'])}\\,mm along the ground, "
                    f"turn by at most {latex.num(limits['sole_rotation_deg'])}$^\\circ$, and "
                    "every force, CoP, yaw and joint condition holds (docs/validation.md).")
    text = tables.latex_table(df, "llll" + "r" * 6 + "l", caption, "tab:executability", FORMATS,
                              resize="\\linewidth")
    tables.write(smk.output.tex, smk.output.csv, text, df)
