"""Table (chapter 6): how demanding each motion is and how each controller executes it.

Reads the problem descriptions and solutions (wbto.analysis.difficulty: contacts, base motion,
swing-foot height, steps, impacts, peak force, flight), the validation JSONs (upright or the
fall time) and the push studies (the largest survived push during the final hold, and for the
motions with steps during a double support, as fractions of the weight). No run times.
"""


from wbto.analysis import latex, sidecar
from wbto.analysis.difficulty import motion_difficulty, survived_push
from wbto.analysis.io import load_json, load_npz, log_of, logged


def push_text(study: dict, at: str) -> str:
    value, case = survived_push(study, at)
    if value is None:
        return ""
    if case == "falls_unpushed":
        return "0"
    return ("$\\geq$" if case == "survives_upper" else "") + latex.num(value, 2)


def result_text(validation: dict, study: dict | None) -> str:
    if not validation.get("upright"):
        fallen = validation.get("fallen_at_s")
        return "falls" if fallen is None else f"falls {float(fallen):.1f}\\,s"
    if study is None:
        return "up"
    pushes = [push_text(study, "hold"), push_text(study, "double_support")]
    return "up (" + " / ".join(p for p in pushes if p) + ")"


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    p = snakemake.params
    controllers, pushed = list(p.controllers), set(p.push_controllers)
    header = ["robot", "motion", "feet", "CoM travel / range (m)", "swing (m)", "steps",
              "impacts", "peak force (BW)", "flight (s)"] + [latex.escape(c) for c in controllers]
    rows = []
    for robot in p.robots:
        for experiment in p.experiments:
            desc = load_json(f"data/problems/{robot}/{experiment}.json")
            base = f"data/solutions/{robot}/{experiment}/{p.solver}"
            meta = load_json(base + ".json")
            arrays = load_npz(base + ".npz")
            weight = float(meta["physics_check"]["weight_N"])
            d = motion_difficulty(desc, arrays, weight)
            feet = (str(d["contacts_max"]) if d["contacts_min"] == d["contacts_max"]
                    else f"{d['contacts_min']}--{d['contacts_max']}")
            kind = d["step_kind"][:-1] if d["steps"] == 1 else d["step_kind"]
            steps = f"{d['steps']} {kind}" if d["steps"] else "--"
            flight = (f"{d['flight_phases']} x {d['flight_time_s']:.2f}"
                      if d["flight_phases"] else "--")
            row = [latex.escape(robot), latex.escape(experiment), feet,
                   f"{d['com_travel_m']:.2f} / {d['com_vertical_range_m']:.2f}",
                   f"{d['swing_height_m']:.2f}", steps, str(d["impacts"]),
                   f"{d['peak_force_bw']:.1f}", flight]
            for c in controllers:
                val = load_json(f"data/validation/{robot}/{experiment}/{p.solver}/{c}.json")
                study = (load_json(f"data/pushes/{robot}/{experiment}/{p.solver}/{c}.json")
                         if c in pushed else None)
                row.append(result_text(val, study))
            rows.append(row)
    text = "\n".join([
        "\\begin{table}[htbp]", "\\centering", "\\scriptsize",
        "\\resizebox{\\textwidth}{!}{%",
        latex.tabular("ll" + "l" * 7 + "l" * len(controllers), header, rows) + "}",
        f"\\caption{{Difficulty of the motions (solver mode \\texttt{{{latex.escape(p.solver)}}}, "
        "from the saved plans) and their execution in MuJoCo per controller. \\emph{feet}: feet "
        "in contact; CoM travel: horizontal CoM displacement, range: vertical CoM range; "
        "\\emph{swing}: highest sole above the ground while lifted; \\emph{impacts}: touchdown "
        "impulses; peak force: summed vertical sole force over the weight; \\emph{flight}: "
        "flight phases x their total time (s). Per controller: \\emph{up} or the time of the "
        "fall; in brackets the largest lateral push (fraction of the weight, 0.1\\,s) survived "
        "in the final hold and, for motions with steps, in a double support.}",
        "\\label{tab:difficulty}", "\\end{table}"])
    latex.write(snakemake.output.tex, text)
    sidecar.write_csv(snakemake.output.csv, [h.replace("\\", "") for h in header], rows)
