"""LaTeX macros (chapter 4): every number that the walking chapter quotes, from the data.

Each value is a ``\\newcommand`` named ``\\walk<Robot><Walk><Mode><Key>`` (results of a plan,
e.g. ``\\walkRhfiveDynamicPenaltyIterations``), ``\\walk<Walk><Key>`` (settings of a walk config,
e.g. ``\\walkStaticStepLength``), ``\\walk<Robot><Key>`` (robot config, e.g. ``\\walkTalosMu``)
or ``\\walkLinear<Key>`` (the measurement of the thesis's linear swing profile, given by the rule's
params: it is not a target of the pipeline). Names hold letters only (digits spelt out: rh5 ->
Rhfive, cop50 -> Copfifty; the prefix ``walk`` of the experiment ids is dropped), so they cannot
clash with chapter 5's ``\\wbto{...}`` values. The chapter prints them with
``\\walkv{RhfiveDynamicPenaltyIterations}`` ('--' when not built).

Reads the solution JSONs (results), the solution npz files (touchdown impulses and sole speed of
the landing foot), the experiment configs and the robot configs. No run times.
"""
import re
from pathlib import Path

import numpy as np

from wbto.analysis import latex, sidecar
from wbto.analysis.io import (load_experiment_config, load_json, load_npz, load_robot_config,
                             log_of, logged)

ONES = ["zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
        "eleven", "twelve", "thirteen", "fourteen", "fifteen", "sixteen", "seventeen",
        "eighteen", "nineteen"]
TENS = ["", "", "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety"]
ORDINAL = ["One", "Two", "Three", "Four", "Five", "Six", "Seven", "Eight", "Nine", "Ten"]
#: friction rows (N, N s) up to this are met (friction_worst)
FRICTION_TOLERANCE = 1e-9
#: a valid macro name of this file
NAME = re.compile(r"^walk[A-Za-z]+$")


def number_word(n: int) -> str:
    if n < 20:
        return ONES[n]
    if n < 100:
        return TENS[n // 10] + (ONES[n % 10] if n % 10 else "")
    return "".join(ONES[int(d)] for d in str(n))


def camel(text: str) -> str:
    """'walk_dynamic_cop50' -> 'DynamicCopfifty', 'rh5' -> 'Rhfive' (letters only)."""
    parts = [p for p in re.split(r"[^A-Za-z0-9]+", str(text)) if p]
    if len(parts) > 1 and parts[0].lower() == "walk":
        parts = parts[1:]
    out = []
    for part in parts:
        word = re.sub(r"\d+", lambda m: number_word(int(m.group())), part)
        out.append(word[:1].upper() + word[1:].lower())
    return "".join(out)


def fixed(value, digits: int) -> str:
    """Fixed digits; a negative value with a math minus ('$-$0.14': the text quotes it)."""
    if value is None:
        return "--"
    text = f"{float(value):.{digits}f}"
    return "$-$" + text[1:] if text.startswith("-") else text


sig = latex.sig      # three significant digits (scientific below 1e-3)
power = latex.power  # a weight as $10^{k}$ (or $a \times 10^{k}$)


def touchdown_impulses(arrays: dict, meta: dict) -> dict:
    """At the touchdowns (impulse knots): of the landing sole, the touchdown with the largest
    ratio of tangential to normal impulse (N s) and the horizontal speed of the sole over the
    knot before it (m/s, from the saved sole positions); of the other sole, the smallest normal
    impulse (N s; negative: the ground would pull it)."""
    out = {}
    steps = (meta.get("walk") or {}).get("steps") or []
    t = np.asarray(arrays["t"], float)
    worst, stance_min, speed_max = None, None, None
    for step in steps:
        k, foot = int(step["touchdown_knot"]), step["foot"]
        w = np.asarray(arrays[f"wrench_{foot}"])[k]
        tangential, normal = float(np.hypot(w[0], w[1])), float(w[2])
        ratio = tangential / normal if normal > 1e-12 else float("inf")
        p = np.asarray(arrays[f"foot_{foot}"])
        dt = float(t[k] - t[k - 1]) if k > 0 else 0.0
        speed = float(np.linalg.norm(p[k, :2] - p[k - 1, :2]) / dt) if dt > 0 else 0.0
        speed_max = speed if speed_max is None else max(speed_max, speed)
        if worst is None or ratio > worst[0]:
            worst = (ratio, tangential, normal)
        for other in (f for f in ("left", "right") if f != foot and f"wrench_{f}" in arrays):
            fz = float(np.asarray(arrays[f"wrench_{other}"])[k][2])
            stance_min = fz if stance_min is None else min(stance_min, fz)
    if worst is not None:
        out = {"TouchdownTangential": fixed(worst[1], 2), "TouchdownNormal": fixed(worst[2], 2),
               "TouchdownRatio": fixed(worst[0], 2), "TouchdownSpeed": fixed(speed_max, 3)}
    if stance_min is not None:
        out["StanceImpulse"] = fixed(stance_min, 2)
    return out


def running_cop_distance(arrays: dict, half: tuple) -> float:
    """Largest distance (m) of a sole's CoP outside its rectangle (half-lengths ``half``) over
    the running knots (forces; the impulse knots, where the normal impulse of the standing sole
    can be almost zero and its CoP ill-defined, are left out)."""
    running = np.asarray(arrays["knot_kind"]) != "impulse"
    worst = 0.0
    for foot in ("left", "right"):
        if f"wrench_{foot}" not in arrays:
            continue
        w = np.asarray(arrays[f"wrench_{foot}"])
        rows = running & np.asarray(arrays[f"in_contact_{foot}"], bool) & (w[:, 2] > 1e-9)
        if rows.any():
            fz = w[rows, 2]
            px, py = -w[rows, 4] / fz, w[rows, 3] / fz
            worst = max(worst, float(np.max(np.maximum(np.abs(px) - half[0],
                                                       np.abs(py) - half[1]))))
    return max(worst, 0.0)


def cop_usage(arrays: dict, half: tuple) -> tuple:
    """(forward, lateral): the largest |CoP| of a sole over the running knots in contact, as a
    fraction of the sole's half-length and half-width ``half`` (1 = the sole's edge)."""
    running = np.asarray(arrays["knot_kind"]) != "impulse"
    fwd = lat = 0.0
    for foot in ("left", "right"):
        if f"wrench_{foot}" not in arrays:
            continue
        w = np.asarray(arrays[f"wrench_{foot}"])
        rows = running & np.asarray(arrays[f"in_contact_{foot}"], bool) & (w[:, 2] > 1e-9)
        if rows.any():
            fz = w[rows, 2]
            fwd = max(fwd, float(np.max(np.abs(w[rows, 4] / fz))) / half[0])
            lat = max(lat, float(np.max(np.abs(w[rows, 3] / fz))) / half[1])
    return fwd, lat


def friction_worst(arrays: dict, mu: float, steps: list) -> str | None:
    """Where the largest row of the friction pyramid and unilaterality (``f_min`` 0) lies:
    'a running knot', or 'a touchdown, on the landing sole' / '..., on the standing sole'."""
    kinds = np.asarray(arrays["knot_kind"])
    landing = {int(s["touchdown_knot"]): s["foot"] for s in steps}
    worst = None
    for foot in ("left", "right"):
        if f"wrench_{foot}" not in arrays:
            continue
        w = np.asarray(arrays[f"wrench_{foot}"])
        for k in np.flatnonzero(np.asarray(arrays[f"in_contact_{foot}"], bool)):
            fx, fy, fz = w[k, :3]
            row = max(abs(fx) - mu * fz, abs(fy) - mu * fz, -fz)
            if worst is None or row > worst[0]:
                worst = (row, int(k), foot)
    if worst is None or worst[0] <= FRICTION_TOLERANCE:
        return None
    _, k, foot = worst
    if kinds[k] != "impulse":
        return "a running knot"
    return "a touchdown, on the " + ("landing" if landing.get(k) == foot else "standing") + \
        " sole"


def plan_values(meta: dict, arrays: dict | None = None) -> dict:
    """{Key: text} of one plan (solution JSON, optionally its arrays)."""
    walk = meta.get("walk") or {}
    viol = meta.get("max_violation") or {}
    warm = meta.get("warm_start") or {}
    status = str(meta.get("status", "--"))
    out = {
        "Status": latex.escape(status.replace("_", " ")),
        "Task": {True: "met", False: "not met"}.get(meta.get("task_achieved"), "--"),
        "Iterations": str(meta.get("iterations", "--")),
        "Cost": fixed(meta.get("cost"), 0),
        "SingleSupport": fixed(walk.get("single_support_s"), 2),
        "DoubleSupport": fixed(walk.get("double_support_s"), 2),
        "TotalTime": fixed(walk.get("total_time_s"), 2),
        "ComTravel": fixed(walk.get("com_travel_m"), 3),
        "ComSpeed": fixed(walk.get("average_forward_com_speed_mps"), 3),
        "LateralCm": fixed(100 * walk["max_lateral_com_excursion_m"]
                           if walk.get("max_lateral_com_excursion_m") is not None else None, 1),
        "PeakGrf": fixed(walk.get("peak_vertical_grf_n"), 0),
        "PeakGrfBw": fixed(walk.get("peak_vertical_grf_bw"), 2),
        "TouchdownHeightMm": latex.num(1e3 * walk["touchdown_height_max_m"]
                                       if walk.get("touchdown_height_max_m") is not None
                                       else None, 2, sci_below=1e-2),
        "TouchdownErrorMm": latex.num(1e3 * walk["touchdown_placement_error_max_m"]
                                      if walk.get("touchdown_placement_error_max_m") is not None
                                      else None, 2, sci_below=1e-2),
        "PlannedTravel": fixed(((walk.get("planned") or {}).get("travel_m") or [None])[0], 2),
        "FinalVelocity": sig((meta.get("final_state") or {}).get("max_abs_velocity")),
    }
    for i, step in enumerate((walk.get("steps") or [])[:len(ORDINAL)]):
        out[f"Step{ORDINAL[i]}Length"] = fixed(step.get("length_m"), 3)
        out[f"Step{ORDINAL[i]}ApexCm"] = fixed(100 * step["apex_m"]
                                               if step.get("apex_m") is not None else None, 1)
    for kind, value in sorted(viol.items()):
        scale, suffix = (1e3, "Mm") if kind == "cop_distance" else (1.0, "")
        out[f"Viol{camel(kind)}{suffix}"] = sig(None if value is None else scale * value)
    if warm:
        out["WarmIterations"] = str(warm.get("iterations", "--"))
        attempts = warm.get("attempts") or []
        out["Attempts"] = str(max(len(attempts), 1))
        if attempts:
            out["FirstAttemptStatus"] = latex.escape(str(attempts[0].get("status", "--"))
                                                     .replace("_", " "))
            out["FirstAttemptIterations"] = str(attempts[0].get("iterations", "--"))
        al = warm.get("al_phase") or {}
        out["AlStatus"] = latex.escape(str(al.get("status", "none")).replace("_", " "))
        if al.get("max_violation") is not None:
            out["AlViolation"] = sig(al["max_violation"])
    if arrays is not None:
        out.update(touchdown_impulses(arrays, meta))
        if "com" in arrays:  # the CoM height is not tracked: its largest rise above the start
            z = np.asarray(arrays["com"], float)[:, 2]
            out["ComRiseCm"] = fixed(100 * float(z.max() - z[0]), 1)
    return out


def config_values(exp: dict) -> dict:
    """{Key: text} of a walk config (what the walk asks)."""
    walk, w, dt = exp["walk"], exp["weights"], float(exp["dt"])
    timing = walk["timing"]
    steps = walk["footsteps"]
    cop = float(exp.get("cop_fraction", 1.0))
    out = {
        "Dt": f"{dt:g}",
        "Steps": str(len(steps)),
        "StepLength": f"{float(steps[0].get('forward', 0.0)):.2f}",
        "StepHeightCm": f"{100 * float(walk['step_height']):.0f}",
        "CopPercent": f"{100 * cop:.0f}",
        "ImpulseCopPercent": f"{100 * float(exp.get('impulse_cop_fraction', cop)):.0f}",
        "BaumgarteAlpha": f"{float(exp['baumgarte']['alpha']):g}",
        "BaumgarteBeta": f"{float(exp['baumgarte']['beta']):g}",
        "Restitution": f"{float(exp.get('restitution', 0.0)):g}",
        "TrackingWeight": power(w["foot_tracking"]),
        "TouchdownWeight": power(w["touchdown_placement"]),
        "RestWeight": power(w["terminal_velocity"]),
        "FrictionWeight": power(w["friction_penalty"]),
        "JointLimitWeight": power(w["joint_limit_penalty"]),
        "PostureWeight": power(w["posture"]),
        "TorqueWeight": power(w["torque"]),
    }
    if "cop_penalty" in w:
        out["CopWeight"] = power(w["cop_penalty"])
    if "com" in w:
        out["ComWeight"] = power(w["com"])
    for key in ("initial", "single_support", "double_support", "final", "standing"):
        out[camel(key)] = f"{float(timing[key]):.2f}"
        out[camel(key) + "Knots"] = str(int(round(float(timing[key]) / dt)))
    if len(steps) > 1:
        out["LaterStepLength"] = f"{float(steps[-1].get('forward', 0.0)):.2f}"
    single, double = float(timing["single_support"]), float(timing["double_support"])
    out["StepDuration"] = f"{single + double:.2f}"
    out["SwingSpeed"] = f"{float(steps[0].get('forward', 0.0)) / single:.2f}"
    return out


def robot_values(cfg: dict) -> dict:
    sole = cfg.get("sole") or {}
    out = {"Mu": f"{float(cfg.get('friction_coefficient', 0.0)):g}"}
    if sole:
        out["SoleLength"] = f"{float(sole['length']):.2f}"
        out["SoleWidth"] = f"{float(sole['width']):.2f}"
    return out


#: keys of the linear-profile measurement (rule params) -> (macro key, format)
LINEAR_KEYS = {
    "touchdown_speed_mps": ("TouchdownSpeed", "2"),          # largest horizontal sole speed
    "vertical_speed_mps": ("VerticalSpeed", "2"),            # downward speed, same touchdown
    "tangential_impulse_ns": ("TouchdownTangential", "2"),   # touchdown with the largest ratio
    "normal_impulse_ns": ("TouchdownNormal", "2"),
    "touchdown_ratio": ("TouchdownRatio", "2"),
    "penalty_friction_violation": ("PenaltyViolFriction", "sig"),
    "penalty_iterations": ("PenaltyIterations", "int"),
    "constrained_status": ("ConstrainedStatus", "text"),
    "constrained_iterations": ("ConstrainedIterations", "int"),
    "constrained_attempts": ("ConstrainedAttempts", "int"),
    "constrained_touchdown_ratio": ("ConstrainedTouchdownRatio", "2"),
}


def linear_values(measured: dict) -> dict:
    """The one-off measurement with the thesis's linear swing profile (rule params; keys of
    LINEAR_KEYS, in the definitions of :func:`touchdown_impulses`)."""
    out = {}
    for key, (name, form) in LINEAR_KEYS.items():
        value = measured.get(key)
        if value is None:
            continue
        out["Linear" + name] = (fixed(value, int(form)) if form.isdigit() else
                                sig(value) if form == "sig" else
                                str(int(value)) if form == "int" else latex.escape(value))
    if measured.get("robot"):
        out["LinearRobot"] = "RH5" if measured["robot"] == "rh5" else latex.escape(
            str(measured["robot"]).capitalize())
    return out


def macros(plans: dict, configs: dict, robots: dict, linear: dict | None = None) -> list:
    """[(name, robot, experiment, solver, key, value)] of every macro, sorted by name.
    ``plans``: {(robot, experiment, solver): (meta, arrays or None)}; ``configs``:
    {experiment: config}; ``robots``: {robot: config}."""
    out = []
    for (robot, experiment, solver), (meta, arrays) in plans.items():
        values = plan_values(meta, arrays)
        exp, sole = configs.get(experiment) or {}, (robots.get(robot) or {}).get("sole")
        if arrays is not None and sole and "knot_kind" in arrays:
            half = (0.5 * float(sole["length"]), 0.5 * float(sole["width"]))
            fwd, lat = cop_usage(arrays, half)
            values["CopForwardPercent"] = fixed(100 * fwd, 0)
            values["CopLateralPercent"] = fixed(100 * lat, 0)
            if "cop" in exp.get("stability", []):
                c = float(exp.get("cop_fraction", 1.0))
                dist = running_cop_distance(arrays, (c * half[0], c * half[1]))
                values["CopDistanceRunningMm"] = sig(1e3 * dist)
        mu = (robots.get(robot) or {}).get("friction_coefficient")
        if arrays is not None and mu is not None and "knot_kind" in arrays:
            where = friction_worst(arrays, float(mu), (meta.get("walk") or {}).get("steps") or [])
            values["FrictionWorstAt"] = where or "no knot (no violation)"
        for key, value in values.items():
            out.append((f"walk{camel(robot)}{camel(experiment)}{camel(solver)}{key}",
                        robot, experiment, solver, key, value))
    for experiment, cfg in configs.items():
        for key, value in config_values(cfg).items():
            out.append((f"walk{camel(experiment)}{key}", "", experiment, "", key, value))
    for robot, cfg in robots.items():
        for key, value in robot_values(cfg).items():
            out.append((f"walk{camel(robot)}{key}", robot, "", "", key, value))
    for key, value in linear_values(linear or {}).items():
        out.append((f"walk{key}", (linear or {}).get("robot", ""),
                    (linear or {}).get("experiment", ""), "", key, value))
    names = [m[0] for m in out]
    bad = [n for n in names if not NAME.match(n)]
    dup = sorted({n for n in names if names.count(n) > 1})
    if bad or dup:
        raise ValueError(f"macro names: invalid {bad}, defined twice {dup}")
    return sorted(out)


def macros_tex(rows: list) -> str:
    return "\n".join(f"\\newcommand{{\\{name}}}{{{value}}}" for name, *_, value in rows)


def main(smk) -> None:
    with logged(log_of(smk)):
        plans = {}
        for json_path, npz_path in zip(smk.input.solutions, smk.input.arrays):
            p = Path(json_path)
            plans[(p.parent.parent.name, p.parent.name, p.stem)] = (load_json(p),
                                                                    load_npz(npz_path))
        configs = {name: load_experiment_config(path)
                   for name, path in zip(smk.params.experiments, smk.input.experiments)}
        robots = {Path(p).stem: load_robot_config(p) for p in smk.input.robots}
        rows = macros(plans, configs, robots, dict(smk.params.linear_profile))
        latex.write(smk.output.tex, macros_tex(rows))
        sidecar.write_csv(smk.output.csv, ["macro", "robot", "experiment", "solver", "key",
                                           "value"], rows)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821 (injected by Snakemake)
