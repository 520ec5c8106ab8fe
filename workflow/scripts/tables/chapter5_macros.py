"""LaTeX macros (chapter 5): the jump numbers that the thesis text quotes, from the solution JSONs.

Each value is defined as ``\\csname wbto@{robot}@{experiment}@{solver}@{key}\\endcsname`` and
printed by ``\\wbto{robot}{experiment}{solver}{key}`` (thesis.tex; '--' when not built); the
settings of each problem under the solver ``problem``; the sweep points of the limit study under
their point name (``\\wbto{rh5}{jump_vertical@height=0.3}{penalty}{velocityjoints}``). Reads
the problem, solution and physics-check JSONs only.
"""
import math
from pathlib import Path

from wbto.analysis import latex, sidecar
from wbto.analysis.io import load_json, log_of, logged
from wbto.analysis.limits import verdict
from wbto.analysis.solution import AT_TORQUE_LIMIT


def fixed(value, digits):
    return "--" if value is None else f"{value:.{digits}f}"


def values(meta: dict, check: dict) -> dict:
    jump = meta.get("jump") or {}
    touch = [ft for td in meta.get("touchdown") or [] for ft in td["feet"].values()]
    final = meta.get("final_state") or {}
    limit = jump.get("time_at_torque_limit_ms") or {}
    worst_limit = max(limit.items(), key=lambda kv: kv[1]) if limit else None
    excess = jump.get("largest_velocity_excess")
    return {
        "status": latex.escape(meta.get("status", "--")),
        "iterations": str(meta.get("iterations", "--")),
        "flighttime": fixed(jump.get("flight_time_s"), 2),
        "apexcm": fixed(100 * jump["apex_height_m"] if "apex_height_m" in jump else None, 1),
        "landingmm": latex.num(1e3 * jump["landing_error_m"]
                               if jump.get("landing_error_m") is not None else None, 2,
                               sci_below=1e-2),
        "touchdownheightmm": latex.num(1e3 * max(abs(f["height_m"]) for f in touch)
                                       if touch else None, 2, sci_below=1e-2),
        "peakgrf": fixed(jump.get("peak_vertical_grf_n"), 0),
        "peakgrfbw": fixed(jump.get("peak_vertical_grf_bw"), 1),
        "torquelimitjoints": str(len(limit)),
        "torquelimitworst": latex.escape(worst_limit[0]) if worst_limit else "none",
        "torquelimitworstms": fixed(worst_limit[1], 0) if worst_limit else "0",
        "velocityjoints": str(len(jump.get("velocity_limit_exceeded") or {})),
        "velocityworst": latex.escape(excess[0]) if excess else "none",
        "velocityworstexcess": fixed(excess[1], 2) if excess else "0",
        "finalvelocity": latex.num(final.get("max_abs_velocity"), 2),
        "physicsresidual": latex.num(check.get("max_relative"), 2),
    }


def power(weight) -> str:
    """A weight as LaTeX math, e.g. ``10^{6}`` (``a \\cdot 10^{b}`` when not a power of ten)."""
    exponent = math.floor(math.log10(weight))
    mantissa = weight / 10 ** exponent
    return (f"10^{{{exponent}}}" if abs(mantissa - 1.0) < 1e-9
            else f"{mantissa:g} \\cdot 10^{{{exponent}}}")


def problem_values(desc: dict) -> dict:
    """Settings of a jump problem that the text quotes, from its description: time step, knots of
    its phases (of the first jump of a sequence), height, length, number of jumps, the weights
    of the flight and touchdown terms, and the boxes and reference clearance of the obstacles."""
    exp = desc["experiment_config"]
    segments = desc.get("segments") or []
    end = segments[0]["first_knot"] + segments[0]["knots"] if segments else len(desc["knots"])
    knots = {}
    for phase in desc["phases"]:
        if phase["first_knot"] < end and not phase["impulse"]:
            name = phase["name"].split("_", 1)[1] if segments else phase["name"]
            # knots of dt: a phase's knots split into shorter ones (contact_refinement) count
            # by their time
            first = phase["first_knot"]
            seconds = sum(k["dt"] for k in desc["knots"][first:first + phase["knots"]])
            knots[name] = int(round(seconds / desc["dt"]))
    w = exp["weights"]
    out = {"dt": f"{desc['dt']:g}", "count": str(max(len(segments), 1)),
           "heightm": f"{exp['jump']['height']:.2f}", "heightcm": f"{100 * exp['jump']['height']:.0f}",
           "lengthm": f"{exp['jump']['length']:.2f}",
           "foottracking": power(w["foot_tracking"]),
           "touchdownplacement": power(w["touchdown_placement"]),
           "knotsperjump": str(end), "knots": str(len(desc["knots"]))}
    refine = exp.get("contact_refinement") or {}
    out["refineknots"] = str(refine.get("knots", 0))
    out["refinesplit"] = str(refine.get("split", 1))
    out["refinems"] = f"{1e3 * desc['dt'] / refine.get('split', 1):g}"
    out["baumgartealpha"] = f"{exp['baumgarte']['alpha']:g}"
    # the gains the penalty solve steps through first (baumgarte.continuation), e.g. "400, 1000"
    out["baumgartecontinuation"] = ", ".join(f"{a:g}" for a in
                                             exp["baumgarte"].get("continuation") or []) or "none"
    for name, n in knots.items():
        out[f"{name}knots"] = str(n)
        out[f"{name}s"] = f"{n * desc['dt']:.2f}"
    boxes = (desc.get("scene") or {}).get("boxes") or []
    if boxes:
        out["boxes"] = str(len(boxes))
        out["boxsize"] = " \\times ".join(f"{v:.2f}" for v in boxes[0]["size"])
        clear = desc["task"]["reference_clearance"]
        out["referenceclearancecm"] = f"{100 * clear['min_distance_m']:.1f}"
        out["requiredclearancecm"] = f"{100 * clear['required_m']:.0f}"
    return out


def sequence_values(meta: dict, check: dict) -> dict:
    """Per plan of a sequence: the jumps that converged, the lowest and highest apex (cm), the
    largest deviation of a jump's displacement from its length (mm) and, with obstacles, the
    smallest distance of the feet and shanks to a box (cm) from the physics check."""
    jump = meta.get("jump") or {}
    jumps = jump.get("jumps") or []
    if not jumps:
        return {}
    length = float(jump["planned"]["length_m"])
    apex = [j["apex_height_m"] for j in jumps if j.get("apex_height_m") is not None]
    disp = [abs(j["landing_displacement_m"] - length) for j in jumps
            if j.get("landing_displacement_m") is not None]
    out = {"jumpsconverged": str(sum(s["status"] == "converged"
                                     for s in meta.get("sequence") or [])),
           "apexmincm": fixed(100 * min(apex) if apex else None, 1),
           "apexmaxcm": fixed(100 * max(apex) if apex else None, 1),
           "displacementerrormm": latex.num(1e3 * max(disp) if disp else None, 2,
                                            sci_below=1e-2)}
    obstacles = check.get("obstacles")
    if obstacles:
        out["clearancecm"] = fixed(100 * obstacles["min_distance_m"], 1)
        out["clearancepassed"] = "yes" if obstacles["passed"] else "no"
    return out


def sweep_summaries(plans) -> dict:
    """Per (robot, swept experiment, solver) of the limit study, from the sweep points' solution
    JSONs (``plans``: [(robot, solver, meta)]): the number of points, of points whose plan
    converged, met its task and stays within every joint limit (``limit_excess``: no joint beyond
    its position, velocity or torque limit), and the values of the largest point (its swept value
    ``value``, in cm, and the plan numbers of :func:`values`), so that the text can quote the
    grid's end without naming it."""
    groups = {}
    for robot, solver, meta in plans:
        sweep = meta.get("sweep") or {}
        if sweep:
            groups.setdefault((robot, sweep["experiment"], solver), []).append(meta)
    out = {}
    for (robot, experiment, solver), metas in groups.items():
        within = [m for m in metas if m.get("status") == "converged"
                  and m.get("task_achieved") is not False
                  and all(int((m.get("limit_excess") or {}).get(k, {}).get("joints", 1)) == 0
                          for k in ("joint_position", "joint_velocity", "torque"))]
        largest = max(metas, key=lambda m: float(m["sweep"]["value"]))
        out[(robot, f"{experiment}@largest", solver)] = {
            **values(largest, {}), "valuecm": f"{100 * float(largest['sweep']['value']):.0f}",
            "points": str(len(metas)), "pointswithin": str(len(within))}
    return out


def boundary_values(boundary: dict) -> dict:
    """The feasibility boundary of a swept jump (``data/sweeps/{robot}/{experiment}_boundary
    .json``, mode constrained): its case (``bracketed``, ``above_grid``, ``below_grid``,
    ``undecided``), the largest feasible and smallest infeasible value found (cm), the width of
    the final interval (cm), whether it reached the tolerance, the grid points and how many of
    them are feasible, and the number of bisection solves."""
    cm = lambda v: "--" if v is None else f"{100 * float(v):.1f}"
    grid = boundary.get("grid") or []
    width = boundary.get("interval_width")
    return {"case": latex.escape(str(boundary.get("case", "--")).replace("_", " ")),
            "largestcm": cm(boundary.get("largest_feasible")),
            "smallestinfeasiblecm": cm(boundary.get("smallest_infeasible")),
            "widthcm": "--" if width is None else f"{100 * float(width):.1f}",
            "tolerancecm": cm(boundary.get("tolerance")),
            "resolved": "yes" if boundary.get("resolved") else "no",
            "gridpoints": str(len(grid)),
            "gridfeasible": str(sum(p.get("verdict") == "feasible" for p in grid)),
            "bisections": str(len(boundary.get("bisection") or [])),
            "searches": str(sum(s.get("kind") == "search"
                                for s in boundary.get("bisection") or [])),
            "result": boundary_result(boundary)}


def boundary_result(boundary: dict) -> str:
    """The boundary in words (cm): the largest feasible value and the smallest infeasible one
    above it, or that no value is feasible down to the smallest infeasible one, or a lower
    bound, or undecided."""
    cm = lambda v: f"{100 * float(v):.1f}\,cm"
    lo, hi = boundary.get("largest_feasible"), boundary.get("smallest_infeasible")
    if lo is not None and hi is not None:
        return f"{cm(lo)} (infeasible from {cm(hi)})"
    if hi is not None and boundary.get("resolved"):
        return f"none (infeasible down to {cm(hi)})"
    if lo is not None:
        return f"at least {cm(lo)} (undecided above)"
    return "undecided"


def rule_values(params) -> dict:
    """Settings that the text quotes: of the limit rule (params of ``table_limits``) and of the
    jump reports (:data:`wbto.analysis.solution.AT_TORQUE_LIMIT`)."""
    return {"reservems": f"{float(params.reserve_ms):.0f}",
            "atlimitpercent": f"{100 * (1 - float(params.at_limit_fraction)):.0f}",
            "reportatlimitpercent": f"{100 * (1 - AT_TORQUE_LIMIT):.0f}"}


def main(smk) -> None:
    checks = {Path(p).parts[-3:]: load_json(p) for p in smk.input.checks}
    lines, cells = [], []
    plans = []
    for path in [*smk.input.solutions, *smk.input.get("sweep", [])]:
        p = Path(path)
        robot, experiment, solver = p.parts[-3], p.parts[-2], p.stem
        meta = load_json(p)
        plans.append((robot, solver, meta))
        check = checks.get((robot, experiment, f"{solver}.json"), {})
        # a constrained sweep point's verdict (the limit study: its limits are hard rows)
        extra = ({"verdict": verdict(meta)["verdict"]}
                 if solver == "constrained" and meta.get("sweep") else {})
        latex.define(lines, cells, robot, experiment, solver,
               {**values(meta, check), **sequence_values(meta, check), **extra})
    for (robot, experiment, solver), table in sorted(sweep_summaries(plans).items()):
        latex.define(lines, cells, robot, experiment, solver, table)
    for path in smk.input.problems:
        p = Path(path)
        latex.define(lines, cells, p.parent.name, p.stem, "problem", problem_values(load_json(p)))
    for path in smk.input.get("boundaries", []):
        boundary = load_json(path)
        latex.define(lines, cells, boundary["robot"], boundary["experiment"], "boundary",
               boundary_values(boundary))
    latex.define(lines, cells, "all", "limits", "rule", rule_values(smk.params))
    latex.write(smk.output.tex, "\n".join(lines))
    sidecar.write_csv(smk.output.csv, ["robot", "experiment", "solver", "key", "value"], cells)


if "snakemake" in globals():
    with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
        main(snakemake)  # noqa: F821
