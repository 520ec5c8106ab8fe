"""Table (chapter 5): jump characteristics, constraint set, and the solve statistics per robot.

Reads the experiment config, the problem JSONs and the solution metadata JSONs only.
"""
from pathlib import Path

from wbto.analysis import latex
from wbto.analysis.io import load_json, load_yaml, log_of, logged

STATUS = {"converged": "converged", "max_iterations": "max.\\ iter.", "diverged": "diverged",
          "infeasible": "infeasible"}


def phase_text(phase):
    feet = "+".join(phase.get("contacts", [])) or "none"
    if phase.get("impulse"):
        return f"{latex.escape(phase['name'])} (impulse, {feet})"
    return f"{latex.escape(phase['name'])} {phase['duration']:.2f}\\,s ({feet})"


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    exp = load_yaml(snakemake.input.experiment)
    robots, solvers = list(snakemake.params.robots), list(snakemake.params.solvers)
    problems = {r: load_json(p) for r, p in zip(robots, snakemake.input.problems)}
    solutions = {}
    for path in snakemake.input.solutions:
        p = Path(path)
        solutions[(p.parent.parent.name, p.stem)] = load_json(p)

    total = sum(ph.get("duration", 0.0) for ph in exp["phases"])
    jump = exp.get("jump", {})
    knots = {r: len(problems[r].get("knots", [])) for r in robots}
    nu = {r: len(next((solutions[(r, s)].get("actuated_joints") or [] for s in solvers), []))
          for r in robots}
    stab = ", ".join(exp.get("stability", [])) or "none"
    rows = [
        ["jump length", f"{jump.get('length', 0.0):.2f}\\,m"],
        ["jump height (feet apex)", f"{jump.get('height', 0.0):.2f}\\,m"],
        ["total time", f"{total:.2f}\\,s"],
        ["time step", f"{exp['dt']}\\,s"],
        ["knots (robot: N)", ", ".join(f"{r}: {knots[r]}" for r in robots) or "--"],
        ["model reduction", latex.escape(exp["reduction"]) + (
            " (" + ", ".join(f"{r}: {nu[r]} joints" for r in robots) + ")" if robots else "")],
        ["phases", "; ".join(phase_text(ph) for ph in exp["phases"])],
        ["Baumgarte gains $(\\alpha, \\beta)$",
         f"({exp['baumgarte']['alpha']:g}, {exp['baumgarte']['beta']:g})"],
        ["restitution", f"{exp.get('restitution', 0.0):g}"],
        ["limits applied (hard)", latex.escape(", ".join(exp.get("applied_limits", [])) or "none")],
        ["stability terms", f"{stab} (penalties in mode penalty, constraints in mode constrained)"],
        ["CoP region", f"{exp.get('cop_fraction', 1.0):.0%} of the sole".replace("%", "\\%")],
        ["min.\\ normal force", f"{exp.get('min_normal_force', 0.0):g}\\,N"],
    ]
    characteristics = latex.tabular("ll", ["quantity", "value"],
                                    [[a, b] for a, b in rows]).replace(
        "\\begin{tabular}{ll}", "\\begin{tabular}{lp{0.62\\linewidth}}")

    kinds = sorted({k for meta in solutions.values() for k in (meta.get("max_violation") or {})})
    header = ["robot", "solver", "status", "iter.", "cost", "time (s)"] + [
        f"max viol.\\ {latex.escape(k)}" for k in kinds] + ["max gap"]
    stats = []
    for r in robots:
        for s in solvers:
            meta = solutions[(r, s)]
            viol = meta.get("max_violation") or {}
            stats.append([latex.escape(r), latex.escape(s),
                          STATUS.get(meta.get("status"), latex.escape(meta.get("status", "--"))),
                          latex.iterations(meta), latex.num(meta.get("cost"), 4),
                          latex.num(latex.solve_time(meta), 3)]
                         + [latex.num(viol.get(k)) for k in kinds]
                         + [latex.num(meta.get("max_dynamics_gap"))])
    statistics = latex.tabular("ll" + "l" + "r" * (len(header) - 3), header, stats)
    name = latex.escape(exp["id"])
    text = "\n".join([
        "\\begin{table}[htbp]", "\\centering", "\\small", characteristics,
        f"\\caption{{Characteristics and constraint set of \\texttt{{{name}}}.}}",
        f"\\label{{tab:{exp['id']}:characteristics}}", "\\end{table}", "",
        "\\begin{table}[htbp]", "\\centering", "\\small", "\\resizebox{\\linewidth}{!}{%",
        statistics + "}",
        f"\\caption{{Solve statistics of \\texttt{{{name}}}: status, iterations, final cost, "
        "solve time, largest violation of each constraint kind (SI units) and largest dynamics "
        "gap.}", f"\\label{{tab:{exp['id']}:solve}}", "\\end{table}"])
    latex.write(snakemake.output.tex, text)
