"""Table (chapter 3): the contact-stability parameters of each robot (from the robot configs)."""
from wbto.analysis import latex, sidecar
from wbto.analysis.io import load_yaml, log_of, logged

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    rows = []
    for path in snakemake.input.robots:
        cfg = load_yaml(path)
        length, width = cfg["sole"]["length"], cfg["sole"]["width"]
        rows.append([latex.escape(cfg["name"]),
                     f"{length:.2f} $\\times$ {width:.2f}",
                     f"{length / 2:.3f}", f"{width / 2:.3f}",
                     f"{cfg['friction_coefficient']:g}",
                     latex.escape(cfg["feet"]["left"]["frame"]) + ", "
                     + latex.escape(cfg["feet"]["right"]["frame"])])
    header = ["robot", "sole (m)", "$X$ (m)", "$Y$ (m)", "$\\mu$", "sole frames"]
    text = "\n".join([
        "\\begin{table}[htbp]", "\\centering", "\\small",
        latex.tabular("lrrrrl", header, rows),
        "\\caption{Contact-stability parameters: sole rectangle, half-lengths $X$, $Y$ of the "
        "CoP region (100\\,\\% of the sole) and friction coefficient.}",
        "\\label{tab:contact-stability}", "\\end{table}"])
    latex.write(snakemake.output.tex, text)
    sidecar.write_csv(snakemake.output.csv, header, rows)
