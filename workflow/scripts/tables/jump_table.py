"""Table (chapter 5): jump characteristics, constraint set, and the solve statistics per robot.

Reads the experiment config, the problem JSONs and the solution metadata JSONs only. Four
tables (one DataFrame each, written together as the CSV beside them): the characteristics and
constraint set of the experiment, the solve statistics, the jump characteristics measured on the
plans and, for a sequence of jumps, each jump.
"""
from functools import partial
from pathlib import Path

import pandas as pd

from wbto.analysis import latex, tables
from wbto.analysis.io import load_experiment_config, load_json, log_of, logged

COST_DIGITS = 4
CHARACTERISTICS = ["quantity", "value"]
SOLVE_PLAN = ["robot", "solver", "status", "iter.", "cost"]
PEAK, TORQUE, VELOCITY = ("peak $\\sum F_z$", "within 1 % of the torque limit",
                          "velocity limit exceeded")
TOUCHDOWN, VIOLATION = "touchdown (m)", "max. violation"
MEASURED = pd.MultiIndex.from_tuples(
    [("", "robot"), ("", "solver"), ("", "flight (s)"), ("", "feet apex (m)"),
     (TOUCHDOWN, "landing error"), (TOUCHDOWN, "sole height"), (PEAK, "N"), (PEAK, "BW"),
     (TORQUE, "joints"), (TORQUE, "longest"), (TORQUE, "ms"), (VELOCITY, "joints"),
     (VELOCITY, "largest"), (VELOCITY, "rad/s"), ("", "final $\\max|v|$")])
MEASURED_FORMATS = {("", "flight (s)"): latex.num, ("", "feet apex (m)"): latex.num,
                    (TOUCHDOWN, "landing error"): latex.num,
                    (TOUCHDOWN, "sole height"): latex.num, (PEAK, "N"): "{:.0f}",
                    (PEAK, "BW"): "{:.2f}", (TORQUE, "ms"): "{:.0f}",
                    (VELOCITY, "rad/s"): "+{:.2f}", ("", "final $\\max|v|$"): latex.num}
JUMPS = ["robot", "solver", "jump", "status", "iter.", "feet apex (m)", "displacement (m)",
         "flight (s)"]
JUMP_FORMATS = {"feet apex (m)": latex.num, "displacement (m)": latex.num,
                "flight (s)": latex.num}


def phase_text(phase, dt):
    """A phase of the problem description: name, knots and duration, feet in contact, tasks."""
    feet = "+".join(phase.get("contacts", [])) or "none"
    if phase.get("impulse"):
        return f"{phase['name']} (impulse, {feet})"
    tasks = ", ".join(phase.get("tasks", []))
    return (f"{phase['name']} {phase['knots']} knots = {phase['knots'] * dt:.2f} s "
            f"({feet}{'; ' + tasks if tasks else ''})")


def first_segment_phases(desc):
    """The phases of a description, or of its first segment when it is a sequence (the others
    repeat them), with the ``jump1_`` prefix removed."""
    segments = desc.get("segments") or []
    if not segments:
        return desc["phases"]
    end = segments[0]["first_knot"] + segments[0]["knots"]
    prefix = f"{segments[0]['name']}_"
    return [dict(ph, name=ph["name"][len(prefix):] if ph["name"].startswith(prefix)
                 else ph["name"]) for ph in desc["phases"] if ph["first_knot"] < end]


def per_jump_rows(robot, solver, meta):
    """One row per jump of a sequence: its solve (status, iterations), apex, displacement."""
    jumps = (meta.get("jump") or {}).get("jumps") or []
    solves = {s["name"]: s for s in meta.get("sequence") or []}
    rows = []
    for j in jumps:
        seg = solves.get(j["segment"], {})
        rows.append([robot, solver, j["segment"], seg.get("status"), seg.get("iterations"),
                     j.get("apex_height_m"), j.get("landing_displacement_m"),
                     j.get("flight_time_s")])
    return rows


def characteristics_row(robot, solver, meta):
    """Jump characteristics computed from a saved plan (solution JSON keys ``jump``,
    ``touchdown``, ``final_state``): cells as in MEASURED (the torque-limit joints: their
    number, the one there longest and its time; the joints over their velocity limit: their
    number, the one with the largest excess and that excess)."""
    jump = meta.get("jump") or {}
    touch = [ft for td in meta.get("touchdown") or [] for ft in td["feet"].values()]
    limit = jump.get("time_at_torque_limit_ms") or {}
    longest = max(sorted(limit.items()), key=lambda kv: kv[1]) if limit else (None, None)
    over = jump.get("velocity_limit_exceeded") or {}
    worst = jump.get("largest_velocity_excess") or (None, None)
    return [robot, solver, jump.get("flight_time_s"), jump.get("apex_height_m"),
            jump.get("landing_error_m"),
            max(abs(f["height_m"]) for f in touch) if touch else None,
            jump.get("peak_vertical_grf_n"), jump.get("peak_vertical_grf_bw"),
            len(limit), longest[0], longest[1], len(over), worst[0], worst[1],
            (meta.get("final_state") or {}).get("max_abs_velocity")]


def characteristics_frame(exp: dict, first: dict, robots, problems, solutions, solvers):
    """(frame, cell formats) of the characteristics and constraint set: one row per quantity,
    numbers as numbers (their unit in the quantity) and text as text."""
    dt = float(exp["dt"])
    segments = first.get("segments") or []
    total = sum(ph["knots"] for ph in first["phases"] if not ph.get("impulse")) * dt
    jump = exp.get("jump", {})
    knots = {r: len(problems[r].get("knots", [])) for r in robots}
    nu = {r: len(next((solutions[(r, s)].get("actuated_joints") or [] for s in solvers), []))
          for r in robots}
    stab = ", ".join(exp.get("stability", [])) or "none"
    two = "{:.2f}".format
    rows = [
        ("jump length (m)", float(jump.get("length", 0.0)), two),
        ("jump height (feet apex, m)", float(jump.get("height", 0.0)), two),
        ("total time (s)", total, two),
        ("time step (s)", dt, "{:g}".format),
        ("knots (robot: N)", ", ".join(f"{r}: {knots[r]}" for r in robots) or None, None),
        ("model reduction", exp["reduction"] + (
            " (" + ", ".join(f"{r}: {nu[r]} joints" for r in robots) + ")" if robots else ""),
         None),
        ("phases" + (" (per jump)" if segments else ""),
         "; ".join(phase_text(ph, dt) for ph in first_segment_phases(first)), None),
        ("Baumgarte gains $(\\alpha, \\beta)$",
         f"({exp['baumgarte']['alpha']:g}, {exp['baumgarte']['beta']:g})", None),
        ("restitution", float(exp.get("restitution", 0.0)), "{:g}".format),
        ("limits applied (hard)", ", ".join(exp.get("applied_limits", [])) or "none", None),
        ("stability terms", f"{stab} (penalties in mode penalty, constraints in mode "
                            "constrained)", None),
        ("CoP region (fraction of the sole)", float(exp.get("cop_fraction", 1.0)),
         lambda v: f"{100 * v:.0f}\\,\\%"),
        ("min. normal force (N)", float(exp.get("min_normal_force", 0.0)), "{:g}".format),
    ]
    if segments:
        rows.insert(2, ("jumps", f"{len(segments)} in sequence, each solved from the previous "
                                 "final state", None))
    if first.get("scene", {}).get("boxes"):
        boxes = first["scene"]["boxes"]
        size = " $\\times$ ".join(f"{v:.2f}" for v in boxes[0]["size"])
        clear = (first.get("task") or {}).get("reference_clearance") or {}
        rows.insert(3, ("obstacles", f"{len(boxes)} boxes of {size} m, half-way in each "
                        "jump; swing-sole references at least "
                        f"{100 * clear.get('min_distance_m', float('nan')):.1f} cm from them",
                        None))
    df = tables.frame([[q, v] for q, v, _ in rows], CHARACTERISTICS)
    return df, [([i], "value", f) for i, (_, _, f) in enumerate(rows) if f is not None]


def solve_frame(robots, solvers, solutions):
    """(frame, formats) of the solve statistics: status, iterations, cost, largest violation
    of each constraint kind, largest dynamics gap."""
    kinds = sorted({k for meta in solutions.values() for k in (meta.get("max_violation") or {})})
    viol_columns = [(VIOLATION, k) for k in kinds]
    rows = []
    for r in robots:
        for s in solvers:
            meta = solutions[(r, s)]
            viol = meta.get("max_violation") or {}
            rows.append([r, s, latex.status(meta), latex.iterations(meta), meta.get("cost")]
                        + [viol.get(k) for k in kinds] + [meta.get("max_dynamics_gap")])
    formats = {("", "cost"): partial(latex.num, digits=COST_DIGITS), ("", "max gap"): latex.num,
               **{c: latex.num for c in viol_columns}}
    columns = pd.MultiIndex.from_tuples([("", c) for c in SOLVE_PLAN] + viol_columns
                                        + [("", "max gap")])
    return tables.frame(rows, columns), formats


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    smk = snakemake  # noqa: F821
    exp = load_experiment_config(smk.input.experiment)
    robots, solvers = list(smk.params.robots), list(smk.params.solvers)
    problems = {r: load_json(p) for r, p in zip(robots, smk.input.problems)}
    solutions = {}
    for path in smk.input.solutions:
        p = Path(path)
        solutions[(p.parent.parent.name, p.stem)] = load_json(p)
    first = problems[robots[0]] if robots else {"phases": [], "dt": exp["dt"]}

    characteristics, value_formats = characteristics_frame(exp, first, robots, problems,
                                                           solutions, solvers)
    solve, solve_formats = solve_frame(robots, solvers, solutions)
    measured = tables.frame([characteristics_row(r, s, solutions[(r, s)])
                             for r in robots for s in solvers], MEASURED)
    jumps = tables.frame([row for r in robots for s in solvers
                          for row in per_jump_rows(r, s, solutions[(r, s)])], JUMPS)
    name = latex.escape(exp["id"])
    label = f"tab:{exp['id']}"
    parts = [
        tables.latex_table(
            characteristics, "lp{0.62\\linewidth}",
            f"Characteristics and constraint set of \\texttt{{{name}}}.",
            f"{label}:characteristics", math_columns=CHARACTERISTICS,
            cell_formats=value_formats),
        tables.latex_table(
            solve, "lll" + "r" * (len(solve.columns) - 3),
            f"Solve statistics of \\texttt{{{name}}}: status (and whether the plan meets its "
            "task: apex, landing, touchdown, rest, physics check), iterations (mode "
            "constrained: own + those of its penalty warm start), final cost, largest violation "
            "of each constraint kind (SI units) and largest dynamics gap.",
            f"{label}:solve", solve_formats, resize="\\linewidth"),
        tables.latex_table(
            measured, "ll" + "r" * 7 + "lrrlrr",
            f"Jump characteristics of \\texttt{{{name}}} computed from the saved plans: "
            "flight time, apex height of the soles, landing error (horizontal, at the "
            "touchdown), largest sole height at the touchdown, peak summed vertical "
            "ground-reaction force (forces, not impulses; in N and in body weights), the joints "
            "within 1\\,\\% of their torque limit (their number, the one there longest and its "
            "time in ms), the joints whose velocity limit is exceeded (their number, the one "
            "with the largest excess and that excess), largest velocity at the last knot.",
            f"{label}:measured", MEASURED_FORMATS, resize="\\linewidth"),
    ]
    frames = {"characteristics": characteristics, "solve": solve, "measured": measured}
    if len(jumps):
        parts.append(tables.latex_table(
            jumps, "lllllrrr",
            f"Each jump of \\texttt{{{name}}}, solved in sequence from the final state of the "
            "one before: the solver's status and iterations, the apex of the soles and the "
            "horizontal displacement of the soles from the jump's first knot to its touchdown, "
            "from the saved plan.", f"{label}:jumps", JUMP_FORMATS))
        frames["jumps"] = jumps
    tables.write(smk.output.tex, smk.output.csv, "\n\n".join(parts), frames)
