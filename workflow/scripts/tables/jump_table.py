"""Table (chapter 5): jump characteristics, constraint set, and the solve statistics per robot.

Reads the experiment config, the problem JSONs and the solution metadata JSONs only.
"""
from pathlib import Path

from wbto.analysis import latex, sidecar
from wbto.analysis.io import load_json, load_yaml, log_of, logged



def phase_text(phase, dt):
    """A phase of the problem description: name, knots and duration, feet in contact, tasks."""
    feet = "+".join(phase.get("contacts", [])) or "none"
    if phase.get("impulse"):
        return f"{latex.escape(phase['name'])} (impulse, {feet})"
    tasks = ", ".join(phase.get("tasks", []))
    return (f"{latex.escape(phase['name'])} {phase['knots']} knots = "
            f"{phase['knots'] * dt:.2f}\\,s ({feet}{'; ' + latex.escape(tasks) if tasks else ''})")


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
        rows.append([latex.escape(robot), latex.escape(solver), latex.escape(j["segment"]),
                     latex.escape(seg.get("status", "--")), str(seg.get("iterations", "--")),
                     latex.num(j.get("apex_height_m")), latex.num(j.get("landing_displacement_m")),
                     latex.num(j.get("flight_time_s"))])
    return rows


def torque_limit_text(limit: dict) -> str:
    """'n joints, longest: name t ms' of the per-joint time within 1 % of the torque limit."""
    if not limit:
        return "none"
    joint, ms = max(sorted(limit.items()), key=lambda kv: kv[1])
    return f"{len(limit)}, longest: {latex.escape(joint)} {ms:.0f}"


def characteristics_row(robot, solver, meta):
    """Jump characteristics computed from a saved plan (solution JSON keys ``jump``,
    ``touchdown``, ``final_state``)."""
    jump = meta.get("jump") or {}
    touch = [ft for td in meta.get("touchdown") or [] for ft in td["feet"].values()]
    limit = jump.get("time_at_torque_limit_ms") or {}
    over = jump.get("velocity_limit_exceeded") or {}
    worst = jump.get("largest_velocity_excess")
    return [latex.escape(robot), latex.escape(solver),
            latex.num(jump.get("flight_time_s")),
            latex.num(jump.get("apex_height_m")),
            latex.num(jump.get("landing_error_m")),
            latex.num(max(abs(f["height_m"]) for f in touch) if touch else None),
            (f"{jump['peak_vertical_grf_n']:.0f} ({jump['peak_vertical_grf_bw']:.2f})"
             if jump.get("peak_vertical_grf_n") is not None else "--"),
            torque_limit_text(limit),
            (f"{len(over)}: {latex.escape(worst[0])} +{worst[1]:.2f}" if worst else "none"),
            latex.num((meta.get("final_state") or {}).get("max_abs_velocity"))]


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    exp = load_yaml(snakemake.input.experiment)
    robots, solvers = list(snakemake.params.robots), list(snakemake.params.solvers)
    problems = {r: load_json(p) for r, p in zip(robots, snakemake.input.problems)}
    solutions = {}
    for path in snakemake.input.solutions:
        p = Path(path)
        solutions[(p.parent.parent.name, p.stem)] = load_json(p)

    first = problems[robots[0]] if robots else {"phases": [], "dt": exp["dt"]}
    segments = first.get("segments") or []
    total = sum(ph["knots"] for ph in first["phases"] if not ph.get("impulse")) * exp["dt"]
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
        ["phases" + (" (per jump)" if segments else ""),
         "; ".join(phase_text(ph, exp["dt"]) for ph in first_segment_phases(first))],
        ["Baumgarte gains $(\\alpha, \\beta)$",
         f"({exp['baumgarte']['alpha']:g}, {exp['baumgarte']['beta']:g})"],
        ["restitution", f"{exp.get('restitution', 0.0):g}"],
        ["limits applied (hard)", latex.escape(", ".join(exp.get("applied_limits", [])) or "none")],
        ["stability terms", f"{stab} (penalties in mode penalty, constraints in mode constrained)"],
        ["CoP region", f"{exp.get('cop_fraction', 1.0):.0%} of the sole".replace("%", "\\%")],
        ["min.\\ normal force", f"{exp.get('min_normal_force', 0.0):g}\\,N"],
    ]
    if segments:
        rows.insert(2, ["jumps", f"{len(segments)} in sequence, each solved from the previous "
                                 "final state"])
    if first.get("scene", {}).get("boxes"):
        boxes = first["scene"]["boxes"]
        size = " $\\times$ ".join(f"{v:.2f}" for v in boxes[0]["size"])
        clear = (first.get("task") or {}).get("reference_clearance") or {}
        rows.insert(3, ["obstacles", f"{len(boxes)} boxes of {size}\\,m, half-way in each "
                        "jump; swing-sole references at least "
                        f"{100 * clear.get('min_distance_m', float('nan')):.1f}\\,cm from them"])
    characteristics = latex.tabular("ll", ["quantity", "value"],
                                    [[a, b] for a, b in rows]).replace(
        "\\begin{tabular}{ll}", "\\begin{tabular}{lp{0.62\\linewidth}}")

    kinds = sorted({k for meta in solutions.values() for k in (meta.get("max_violation") or {})})
    header = ["robot", "solver", "status", "iter.", "cost"] + [
        f"max viol.\\ {latex.escape(k)}" for k in kinds] + ["max gap"]
    stats = []
    for r in robots:
        for s in solvers:
            meta = solutions[(r, s)]
            viol = meta.get("max_violation") or {}
            stats.append([latex.escape(r), latex.escape(s),
                          latex.status(meta),
                          latex.iterations(meta), latex.num(meta.get("cost"), 4)]
                         + [latex.num(viol.get(k)) for k in kinds]
                         + [latex.num(meta.get("max_dynamics_gap"))])
    statistics = latex.tabular("ll" + "l" + "r" * (len(header) - 3), header, stats)
    data_header = ["robot", "solver", "flight (s)", "feet apex (m)", "landing error (m)",
                   "touchdown height (m)", "peak $\\sum F_z$ (N (BW))",
                   "joints within 1\\,\\% of torque limit (ms)", "velocity limit exceeded (rad/s)",
                   "final $\\max|v|$"]
    data_rows = [characteristics_row(r, s, solutions[(r, s)]) for r in robots for s in solvers]
    measured = latex.tabular("ll" + "r" * 5 + "p{0.2\\linewidth}p{0.16\\linewidth}r",
                             data_header, data_rows)
    name = latex.escape(exp["id"])
    text = "\n".join([
        "\\begin{table}[htbp]", "\\centering", "\\small", characteristics,
        f"\\caption{{Characteristics and constraint set of \\texttt{{{name}}}.}}",
        f"\\label{{tab:{exp['id']}:characteristics}}", "\\end{table}", "",
        "\\begin{table}[htbp]", "\\centering", "\\small", "\\resizebox{\\linewidth}{!}{%",
        statistics + "}",
        f"\\caption{{Solve statistics of \\texttt{{{name}}}: status (and whether the plan meets its "
        "task: apex, landing, touchdown, rest, physics check), iterations (mode constrained: "
        "own + those of its penalty warm start), final cost, largest violation of each constraint kind (SI units) and largest dynamics "
        "gap.}", f"\\label{{tab:{exp['id']}:solve}}", "\\end{table}", "",
        "\\begin{table}[htbp]", "\\centering", "\\small", "\\resizebox{\\linewidth}{!}{%",
        measured + "}",
        f"\\caption{{Jump characteristics of \\texttt{{{name}}} computed from the saved plans: "
        "flight time, apex height of the soles, landing error (horizontal, at the touchdown), "
        "largest sole height at the touchdown, peak summed vertical ground-reaction force "
        "(forces, not impulses; in body weights), time per joint within 1\\,\\% of its torque "
        "limit, joints whose velocity limit is exceeded (largest excess), largest velocity at "
        "the last knot.}", f"\\label{{tab:{exp['id']}:measured}}", "\\end{table}"])
    jump_rows = [row for r in robots for s in solvers
                 for row in per_jump_rows(r, s, solutions[(r, s)])]
    jump_header = ["robot", "solver", "jump", "status", "iter.", "feet apex (m)",
                   "displacement (m)", "flight (s)"]
    if jump_rows:
        text += "\n" + "\n".join([
            "", "\\begin{table}[htbp]", "\\centering", "\\small",
            latex.tabular("lllllrrr", jump_header, jump_rows),
            f"\\caption{{Each jump of \\texttt{{{name}}}, solved in sequence from the final "
            "state of the one before: the solver's status and iterations, the apex of the soles "
            "and the horizontal displacement of the soles from the jump's first knot to its "
            "touchdown, from the saved plan.}", f"\\label{{tab:{exp['id']}:jumps}}",
            "\\end{table}"])
    latex.write(snakemake.output.tex, text)
    # the cells of the three tables, each part headed by its header row
    sidecar.write_csv(snakemake.output.csv, ["table", "cells"],
                      [["characteristics", "quantity", "value"]]
                      + [["characteristics", a, b] for a, b in rows]
                      + [["solve"] + header] + [["solve"] + r for r in stats]
                      + [["measured"] + data_header] + [["measured"] + r for r in data_rows]
                      + ([["jumps"] + jump_header] + [["jumps"] + r for r in jump_rows]
                         if jump_rows else []))
