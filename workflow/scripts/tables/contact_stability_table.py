"""Table (chapter 3): the contact-stability parameters of each robot (from the robot configs)."""
import pandas as pd

from wbto.analysis import tables
from wbto.analysis.io import load_robot_config, log_of, logged

SOLE = "sole (m)"
COLUMNS = pd.MultiIndex.from_tuples([("", "robot"), (SOLE, "length"), (SOLE, "width"),
                                     ("", "$X$ (m)"), ("", "$Y$ (m)"), ("", "$\\mu$"),
                                     ("", "sole frames (left, right)")])
FORMATS = {(SOLE, "length"): "{:.2f}", (SOLE, "width"): "{:.2f}", ("", "$X$ (m)"): "{:.3f}",
           ("", "$Y$ (m)"): "{:.3f}", ("", "$\\mu$"): "{:g}"}
CAPTION = ("Contact-stability parameters: sole rectangle, half-lengths $X$, $Y$ of the CoP "
           "region (100\\,\\% of the sole) and friction coefficient.")


def stability_frame(configs: list):
    """One row per robot config: sole, CoP half-lengths, friction coefficient, sole frames."""
    rows = []
    for cfg in configs:
        length, width = float(cfg["sole"]["length"]), float(cfg["sole"]["width"])
        rows.append([cfg["name"], length, width, length / 2, width / 2,
                     float(cfg["friction_coefficient"]),
                     f"{cfg['feet']['left']['frame']}, {cfg['feet']['right']['frame']}"])
    return tables.frame(rows, COLUMNS)


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    df = stability_frame([load_robot_config(p) for p in snakemake.input.robots])  # noqa: F821
    text = tables.latex_table(df, "lrrrrrl", CAPTION, "tab:contact-stability", FORMATS)
    tables.write(snakemake.output.tex, snakemake.output.csv, text, df)  # noqa: F821
