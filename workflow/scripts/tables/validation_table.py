"""Table (chapter 6): MuJoCo tracking of the planned motions, per robot, experiment, controller.

Reads the validation JSONs only.
"""
from pathlib import Path

from wbto.analysis import latex
from wbto.analysis.io import load_json, log_of, logged


def scalar(value, keys=("all", "total", "mean", "overall", "value")):
    """A number from a value that may be a number, a list (norm of it) or a dict."""
    if isinstance(value, dict):
        for key in keys:
            if key in value:
                return scalar(value[key])
        return None
    if isinstance(value, (list, tuple)):
        numbers = [float(v) for v in value if isinstance(v, (int, float))]
        return max(abs(v) for v in numbers) if numbers else None
    return value


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    header = ["robot", "experiment", "controller", "joint RMSE (rad)", "max base dev.\\ (m)",
              "final base dev.\\ (m)", "upright", "fallen at (s)", "real-time factor"]
    rows = []
    for path in snakemake.input.validations:
        p = Path(path)
        meta = load_json(p)
        robot, experiment = p.parents[2].name, p.parents[1].name
        rows.append([latex.escape(robot), latex.escape(experiment),
                     latex.escape(meta.get("controller", p.stem)),
                     latex.num(scalar(meta.get("joint_rmse"))),
                     latex.num(scalar(meta.get("max_base_deviation"))),
                     latex.num(scalar(meta.get("final_base_deviation"))),
                     latex.num(bool(meta.get("upright"))),
                     latex.num(meta.get("fallen_at_s")),
                     latex.num(meta.get("real_time_factor"), 2)])
    solver = latex.escape(snakemake.params.solver)
    text = "\n".join([
        "\\begin{table}[htbp]", "\\centering", "\\small", "\\resizebox{\\linewidth}{!}{%",
        latex.tabular("lll" + "r" * (len(header) - 3), header, rows) + "}",
        f"\\caption{{Tracking of the planned motions (solver mode \\texttt{{{solver}}}) in MuJoCo "
        "at 1\\,kHz: joint RMSE over all joints, maximum and final deviation of the floating "
        "base from its planned position, and whether the robot stayed upright.}",
        "\\label{tab:validation}", "\\end{table}"])
    latex.write(snakemake.output.tex, text)
