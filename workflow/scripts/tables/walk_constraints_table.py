"""Table (chapter 4): the constraint set of each walk and the largest violations measured.

Part 1 (from the experiment configs and the robot configs, as jump_table.py): per walk the gait
it asks (reduction, footsteps, step height, swing profile, timings), the applied limits, the
stability terms, the CoP region, the CoM reference, the touchdown and terminal-rest terms, and how
each term is treated in mode penalty (a cost with its weight) and in mode constrained (a hard
constraint). Part 2 (from the solution JSONs): per walk, robot and mode the solver status and
the largest violation of each constraint kind over the plan (``max_violation``; a kind that the
walk does not apply: '--'), the largest touchdown position error of the landing soles and the
largest velocity of the last state (the equality constraints of mode constrained). No run times.
"""
from pathlib import Path

from wbto.analysis import latex, tables
from wbto.analysis.io import load_experiment_config, load_json, load_yaml, log_of, logged

# (key in max_violation, column header)
KINDS = [("cop", "CoP (N$\\,$m)"), ("cop_distance", "CoP dist. (mm)"),
         ("friction", "friction (N)"), ("joint_position", "$q$ (rad)"),
         ("joint_velocity", "$\\dot q$ (rad/s)"), ("torque", "$\\tau$ (N$\\,$m)")]
SCALE = {"cop_distance": 1e3}
MM = 1e3  # m -> mm
MEASURED_HEADER = (["walk", "robot", "mode", "status"] + [h for _, h in KINDS]
                   + ["touchdown (mm)", "final $\\max|v|$"])
MEASURED_FORMATS = {"walk": lambda name: f"\\texttt{{{name}}}",
                    **{h: latex.sig for h in MEASURED_HEADER[4:]}}


weight = latex.power  # a weight as $10^{k}$ (or $a \times 10^{k}$)


def treated(exp: dict, key: str, hard: str = "hard") -> str:
    """'penalty w / hard': a penalised term in mode penalty (weight ``weights[key]``) that mode
    constrained makes a constraint."""
    return f"pen. {weight(exp['weights'][key])} / {hard}"


def percent(fraction) -> str:
    return f"{float(fraction):.0%}".replace("%", " %")


def seconds(value) -> str:
    return f"{float(value):.2f}"


def constraint_rows(exps: list, mu: dict) -> list:
    """[quantity, cell per walk] rows of the constraint set (plain text, math in $...$);
    ``mu``: {robot: friction coeff.}."""
    mus = sorted(set(mu.values()))
    mu_text = (f"{mus[0]:g}" if len(mus) == 1
               else ", ".join(f"{r}: {m:g}" for r, m in sorted(mu.items()))) if mus else "--"

    def row(label, fn):
        return [label] + [fn(e) for e in exps]

    def timing(e):
        t = e["walk"]["timing"]
        return (f"{seconds(t['initial'])} + {len(e['walk']['footsteps'])} $\\times$ "
                f"({seconds(t['single_support'])} + impulse) with {seconds(t['double_support'])} "
                f"between, {seconds(t['final'])} + {seconds(t['standing'])}")

    def limit(kind, key):
        def cell(e):
            if kind not in e.get("applied_limits", []):
                return "--"
            return "hard box (both)" if key is None else treated(e, key)
        return cell

    def stability(kind, key):
        def cell(e):
            if kind not in e.get("stability", []):
                return "--"
            text = treated(e, key)
            if kind == "cop":
                force = float(e.get("cop_fraction", 1.0))
                impulse = float(e.get("impulse_cop_fraction", force))
                text = f"{percent(force)} of the sole" + (
                    f" (impulses: {percent(impulse)})" if impulse != force else "") + ": " + text
            return text
        return cell

    def com(e):
        if e["walk"].get("com_reference", "none") == "none":
            return "none"
        return f"over the stance sole, $(x, y)$: cost {weight(e['weights']['com'])} (both)"

    return [
        row("model reduction", lambda e: e["reduction"].replace("_", " ")),
        row("time step (s)", lambda e: f"{float(e['dt']):g}"),
        row("footsteps (forward, m)", lambda e: ", ".join(
            f"{s['foot']} {float(s.get('forward', 0.0)):.2f}" for s in e["walk"]["footsteps"])),
        row("step height (m)", lambda e: f"{float(e['walk']['step_height']):.2f}"),
        row("phases (s)", timing),
        row("swing profile", lambda e: e["walk"].get("swing_profile", "smooth")),
        row("swing-sole tracking", lambda e: f"cost {weight(e['weights']['foot_tracking'])} (both)"),
        row("CoM reference", com),
        row("torque limits", limit("torque", None)),
        row("joint position limits", limit("joint_position", "joint_limit_penalty")),
        row("joint velocity limits", limit("joint_velocity", "joint_limit_penalty")),
        row(f"friction pyramid ($\\mu = {mu_text}$)", stability("friction", "friction_penalty")),
        row("CoP rectangle", stability("cop", "cop_penalty")),
        row("min. normal force (N)", lambda e: f"{float(e.get('min_normal_force', 0.0)):g}"),
        row("touchdown placement", lambda e: treated(e, "touchdown_placement", "equality")),
        row("terminal rest", lambda e: treated(e, "terminal_velocity", "equality")),
        row("Baumgarte $(\\alpha, \\beta)$", lambda e: (f"({float(e['baumgarte']['alpha']):g}, "
                                                       f"{float(e['baumgarte']['beta']):g})")),
        row("restitution", lambda e: f"{float(e.get('restitution', 0.0)):g}"),
    ]


def measured_row(experiment: str, robot: str, solver: str, meta: dict) -> list:
    """Raw cells (as MEASURED_HEADER) of one plan: largest violation per kind (None: not
    applied), largest touchdown error (mm) and largest final velocity."""
    viol = meta.get("max_violation") or {}
    walk = meta.get("walk") or {}
    cells = [viol[k] * SCALE.get(k, 1.0) if viol.get(k) is not None else None
             for k, _ in KINDS]
    err = walk.get("touchdown_placement_error_max_m")
    return ([experiment, robot, solver, latex.status(meta)] + cells
            + [MM * err if err is not None else None,
               (meta.get("final_state") or {}).get("max_abs_velocity")])


def measured_rows(solutions: dict, robots, experiments, solvers) -> list:
    return [measured_row(e, r, s, solutions[(r, e, s)])
            for e in experiments for r in robots for s in solvers if (r, e, s) in solutions]


def frames(names: list, rows: list, measured: list) -> dict:
    """{part: frame} of the two tables: the constraint set (a term per row, a walk per
    column) and the violations measured on the plans."""
    return {"constraints": tables.frame(rows, ["term"] + list(names)),
            "violations": tables.frame(measured, MEASURED_HEADER)}


def constraints_table(parts: dict) -> str:
    """The LaTeX of the two tables of ``parts`` (:func:`frames`)."""
    settings = parts["constraints"]
    walks = len(settings.columns) - 1
    width = f"{0.63 / max(walks, 1):.2f}"
    return "\n\n".join([
        tables.latex_table(
            settings, "p{0.2\\linewidth}" + f"p{{{width}\\linewidth}}" * walks,
            "Constraint set of the walks. A term written `pen.\\ $w$ / hard' is a cost of "
            "weight $w$ (quadratic outside its bounds) in mode penalty and a hard constraint in "
            "mode constrained; `equality': an equality constraint in mode constrained; `(both)': "
            "the same in both modes; `--': not applied. Phases: initial double support, per step "
            "single support and the touchdown impulse, double support between the steps, final "
            "double support and the standing phase (rest).",
            "tab:walk:constraints", math_columns=list(settings.columns), size="\\footnotesize"),
        tables.latex_table(
            parts["violations"], "llll" + "r" * (len(KINDS) + 2),
            "Largest violation of each constraint kind measured on the saved plans of the "
            "walks, per mode (CoP: the four linear rows $A\\,w \\ge 0$ and the distance of the "
            "CoP outside its rectangle; friction: the pyramid and unilaterality rows, impulses "
            "in N\\,s at the touchdowns; joint and torque limits: largest excess; `--': not "
            "applied), the largest 3D position error of a landing sole at its touchdown and the "
            "largest velocity of the last state (m/s, rad/s).",
            "tab:walk:violations", MEASURED_FORMATS, resize="\\linewidth")])


def main(smk) -> None:
    with logged(log_of(smk)):
        names = list(smk.params.experiments)
        exps = [load_experiment_config(p) for p in smk.input.experiments]
        mu = {Path(p).stem: float(load_yaml(p).get("friction_coefficient", 0.0))
              for p in smk.input.robots}
        solutions = {}
        for path in smk.input.solutions:
            p = Path(path)
            solutions[(p.parent.parent.name, p.parent.name, p.stem)] = load_json(p)
        rows = constraint_rows(exps, mu)
        measured = measured_rows(solutions, list(smk.params.robots), names,
                                 list(smk.params.solvers))
        parts = frames(names, rows, measured)
        tables.write(smk.output.tex, smk.output.csv, constraints_table(parts), parts)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821 (injected by Snakemake)
