"""LaTeX macros (chapter 6): the numbers that the validation chapter quotes, from the data.

Printed by ``\\wbto{robot}{experiment}{solver}{key}`` (thesis.tex) with these slots:
- ``\\wbto{all}{simulation}{settings}{key}``: the simulation settings the runs were made with
  (rate, hold, fall thresholds; from the validation JSONs, which record them);
- ``\\wbto{all}{pushes}{settings}{key}``: the push study's push (duration, delay, bisection
  tolerance; from the push JSONs);
- ``\\wbto{all}{all}{<controller>}{key}``: per controller over every run: runs, upright runs,
  median joint RMSE over the plan, median final base drift of the upright runs, median largest
  survived push during the hold;
- ``\\wbto{all}{<formulation>}{<controller>}{key}`` (``thesis``, ``executable``): per controller
  over the runs of the motions built in both formulations (``params.pairs``, the (executable,
  thesis) pairs of the formulations table): runs and upright runs of each formulation;
  ``\\wbto{all}{formulations}{settings}{pairs}``: the number of those pairs;
- ``\\wbto{<robot>}{<experiment>}{<controller>}{key}``: per run: upright (yes / fell at t s),
  joint RMSE, drift, largest survived push per situation.
Reads the validation and push-study JSONs only.
"""
from pathlib import Path
from statistics import median

from wbto.analysis import latex, sidecar
from wbto.analysis.difficulty import plan_rmse, survived_push
from wbto.analysis.io import load_json, log_of, logged


def fixed(value, digits) -> str:
    return "--" if value is None else f"{value:.{digits}f}"


def distinct(values) -> str:
    """The one value of a setting shared by every run ('--' when the runs differ or none)."""
    values = {v for v in values if v is not None}
    return f"{values.pop():g}" if len(values) == 1 else "--"


def push_text(study: dict, at: str) -> str:
    """The largest survived push of one situation ('--': not applicable or not studied; a '+'
    when the robot survived the largest push tried)."""
    value, case = survived_push(study, at)
    if value is None:
        return "--"
    return fixed(value, 2) + ("+" if case == "survives_upper" else "")


def run_values(meta: dict, push: dict | None) -> dict:
    fallen = meta.get("fallen_at_s")
    out = {"upright": "yes" if meta.get("upright") else
           ("no" if fallen is None else f"fell at {float(fallen):.2f}\\,s"),
           "rmse": fixed(plan_rmse(meta), 3), "driftmm": fixed(
               1e3 * meta["final_base_drift_m"] if meta.get("upright") else None, 1)}
    for at in ("hold", "double_support"):
        out[f"push{at.replace('_', '')}"] = push_text(push, at)
    return out


def controller_values(runs: list) -> dict:
    """Summary over the (validation, push) pairs of one controller."""
    upright = [m for m, _ in runs if m.get("upright")]
    rmse = [plan_rmse(m) for m, _ in runs if plan_rmse(m) is not None]
    drift = [m["final_base_drift_m"] for m in upright if m.get("final_base_drift_m") is not None]
    pushes = [survived_push(p, "hold")[0] for _, p in runs if p is not None]
    pushes = [v for v in pushes if v is not None]
    return {"runs": str(len(runs)), "upright": str(len(upright)),
            "fallen": str(len(runs) - len(upright)),
            "medianrmse": fixed(median(rmse) if rmse else None, 3),
            "mediandriftmm": fixed(1e3 * median(drift) if drift else None, 1),
            "medianpushhold": fixed(median(pushes) if pushes else None, 2),
            "pushruns": str(len(pushes))}


FORMULATIONS = ("thesis", "executable")


def formulation_values(runs: list) -> dict:
    """Runs and upright runs among the validations ``runs`` of one formulation and controller."""
    return {"runs": str(len(runs)), "upright": str(sum(bool(m.get("upright")) for m in runs))}


def main(smk) -> None:
    pushes = {Path(p).parts[-4:]: load_json(p) for p in smk.input.get("pushes", [])}
    lines, cells = [], []
    by_controller = {name: [] for name in smk.params.controllers}
    pairs = [tuple(pair) for pair in (getattr(smk.params, "pairs", None) or [])]
    formulation_of = {e: f for pair in pairs for e, f in zip(pair, ("executable", "thesis"))}
    by_formulation = {(f, c): [] for f in FORMULATIONS for c in smk.params.controllers}
    settings = {"rate": [], "hold": [], "height": [], "tilt": []}
    for path in smk.input.validations:
        p = Path(path)
        robot, experiment, controller = p.parts[-4], p.parts[-3], p.stem
        meta = load_json(p)
        push = pushes.get(p.parts[-4:-1] + (f"{controller}.json",))
        by_controller.setdefault(controller, []).append((meta, push))
        if experiment in formulation_of:
            by_formulation.setdefault((formulation_of[experiment], controller), []).append(meta)
        latex.define(lines, cells, robot, experiment, controller, run_values(meta, push))
        fall = meta.get("fall_thresholds") or {}
        settings["rate"].append(round(1e-3 / meta["sim_dt"], 6) if meta.get("sim_dt") else None)
        settings["hold"].append(meta.get("hold_s"))
        settings["height"].append(round(100 * fall["min_base_height_fraction"], 6)
                                  if "min_base_height_fraction" in fall else None)
        settings["tilt"].append(round(fall["max_tilt_deg"], 6) if "max_tilt_deg" in fall
                                else None)
    for controller, runs in by_controller.items():
        latex.define(lines, cells, "all", "all", controller, controller_values(runs))
    for (formulation, controller), runs in by_formulation.items():
        latex.define(lines, cells, "all", formulation, controller, formulation_values(runs))
    latex.define(lines, cells, "all", "formulations", "settings", {"pairs": str(len(pairs))})
    latex.define(lines, cells, "all", "simulation", "settings", {
        "ratekhz": distinct(settings["rate"]), "holds": distinct(settings["hold"]),
        "fallheightpercent": distinct(settings["height"]),
        "falltiltdeg": distinct(settings["tilt"]),
        "runs": str(len(smk.input.validations))})
    study = list(pushes.values())
    first = [(m.get("results") or {}).get(at, {}).get("push") or {}
             for m in study for at in ("hold", "double_support")]
    latex.define(lines, cells, "all", "pushes", "settings", {
        "durations": distinct(p.get("duration_s") for p in first),
        "delays": distinct(p.get("delay_s") for p in first),
        "tolerance": distinct(m.get("tolerance") for m in study),
        "upper": distinct(m.get("upper") for m in study),
        "studies": str(len(study))})
    latex.write(smk.output.tex, "\n".join(lines))
    sidecar.write_csv(smk.output.csv, ["robot", "experiment", "solver", "key", "value"], cells)


if "snakemake" in globals():
    with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
        main(snakemake)  # noqa: F821
