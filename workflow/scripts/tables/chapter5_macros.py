"""LaTeX macros (chapter 5): the jump numbers that the thesis text quotes, from the solution JSONs.

Each value is defined as ``\\csname wbto@{robot}@{experiment}@{solver}@{key}\\endcsname`` and
printed by ``\\wbto{robot}{experiment}{solver}{key}`` (thesis.tex; '--' when not built). Reads the
solution and physics-check JSONs only.
"""
from pathlib import Path

from wbto.analysis import latex, sidecar
from wbto.analysis.io import load_json, log_of, logged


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


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    checks = {Path(p).parts[-3:]: load_json(p) for p in snakemake.input.checks}
    lines, cells = [], []
    for path in snakemake.input.solutions:
        p = Path(path)
        robot, experiment, solver = p.parts[-3], p.parts[-2], p.stem
        meta = load_json(p)
        check = checks.get((robot, experiment, f"{solver}.json"), {})
        for key, value in values(meta, check).items():
            cells.append([robot, experiment, solver, key, value])
            lines.append(f"\\expandafter\\def\\csname wbto@{robot}@{experiment}@{solver}@{key}"
                         f"\\endcsname{{{value}}}")
    latex.write(snakemake.output.tex, "\n".join(lines))
    sidecar.write_csv(snakemake.output.csv, ["robot", "experiment", "solver", "key", "value"],
                      cells)
