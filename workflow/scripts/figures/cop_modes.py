"""Figure (chapter 3): the CoP of each foot against its CoP rectangle, for each solver mode.

Top row: the CoP (x, y) of the left and the right foot in its sole frame at every knot in
contact, one marker per mode, with the sole rectangle and the CoP region (the sole scaled by the
experiment's `cop_fraction`, from the problem JSON). Bottom row: the CoP coordinates over time
divided by the half-lengths X, Y of the CoP region (inside the region: both within [-1, 1]).
Reads the problem JSON and the solution npz/json of each mode only.
"""
import matplotlib.pyplot as plt
import numpy as np

from wbto.analysis import plotting, sidecar
from wbto.analysis.io import load_json, load_solution, log_of, logged

MODE_STYLE = {"penalty": {"marker": "o", "s": 14, "facecolors": "none", "linewidths": 0.7},
              "constrained": {"marker": "x", "s": 8, "linewidths": 0.6}}
MODE_COLOR = {"penalty": "C0", "constrained": "C3"}

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    problem = load_json(snakemake.input.problem)
    sole = problem["robot"]["config"]["sole"]
    fraction = float(problem.get("experiment_config", {}).get("cop_fraction", 1.0))
    half_x, half_y = 0.5 * fraction * sole["length"], 0.5 * fraction * sole["width"]
    modes = list(snakemake.params.solvers)
    runs = {m: load_solution(npz, js)
            for m, npz, js in zip(modes, snakemake.input.npz, snakemake.input.json)}

    plotting.use_style()
    fig, axes = plt.subplots(2, 2, figsize=(plotting.TEXT_WIDTH_IN, 5.0),
                             gridspec_kw={"height_ratios": [1.0, 1.0]})
    numbers = {m: {"plan": sidecar.plan_info(meta),
                   "cop_distance_m": (meta.get("max_violation") or {}).get("cop_distance")}
               for m, (_, meta) in runs.items()}
    for col, side in enumerate(("left", "right")):
        ax, ax_t = axes[0, col], axes[1, col]
        plotting.sole_rectangle(ax, (0.0, 0.0), sole["length"], sole["width"], edgecolor="0.4",
                                label="sole")
        if fraction < 1.0:
            plotting.sole_rectangle(ax, (0.0, 0.0), 2 * half_x, 2 * half_y, edgecolor="k",
                                    linestyle="--", label=f"CoP region ({fraction:.0%})")
        for i, (mode, (arrays, meta)) in enumerate(runs.items()):
            contact = np.asarray(arrays[f"in_contact_{side}"], bool)
            cop = np.asarray(arrays[f"cop_{side}"], float).copy()
            cop[~contact] = np.nan
            t = np.asarray(arrays["t"])[:len(cop)]
            ratio = np.abs(cop) / np.array([half_x, half_y])
            numbers[mode][side] = {
                "contact_knots": int(contact.sum()),
                "px_over_X": sidecar.extrema(cop[:, 0] / half_x),
                "py_over_Y": sidecar.extrema(cop[:, 1] / half_y),
                "outside_region": int(np.sum(np.nanmax(ratio, axis=1) > 1.0 + 1e-9))}
            dist = (meta.get("max_violation") or {}).get("cop_distance")
            label = f"CoP, {mode}" + (f" (max. distance outside the region {dist:.1e} m)"
                                      if dist is not None else "")
            style = dict(MODE_STYLE.get(mode, {"marker": ".", "s": 8}))
            color = MODE_COLOR.get(mode, f"C{i}")
            if style.get("facecolors") == "none":
                style["edgecolors"] = color
            else:
                style["color"] = color
            ax.scatter(cop[:, 0], cop[:, 1], label=label, zorder=3 + i, **style)
            width = 2.2 if i == 0 else 0.9  # the first mode below, wider: visible if equal
            alpha = 0.5 if i == 0 else 1.0
            ax_t.plot(t, cop[:, 0] / half_x, color=color, linestyle="-", linewidth=width,
                      alpha=alpha, label=f"{mode}: $p_x / X$")
            ax_t.plot(t, cop[:, 1] / half_y, color=color, linestyle=":", linewidth=width,
                      alpha=alpha, label=f"{mode}: $p_y / Y$")
        ax.set_xlim(-0.65 * sole["length"], 0.65 * sole["length"])
        ax.set_ylim(-0.8 * sole["width"], 0.8 * sole["width"])
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("$p_x$ (m), sole frame")
        ax.set_ylabel("$p_y$ (m)")
        ax.set_title(f"{side} foot: CoP at the knots in contact")
        plotting.limit_lines(ax_t, -1.0, 1.0, label="region bound")
        first = next(iter(runs.values()))[0]
        plotting.shade_flight(ax_t, first["t"], first["in_contact_left"],
                              first["in_contact_right"])
        ax_t.set_ylim(-1.3, 1.3)
        ax_t.set_xlabel("time (s)")
        ax_t.set_ylabel("CoP / half-length")
        ax_t.set_title(f"{side} foot: CoP coordinates over time (grey: flight)")
    handles, labels = [], []
    for ax in (axes[0, 0], axes[1, 0]):
        h, lab = ax.get_legend_handles_labels()
        handles, labels = handles + h, labels + lab
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=6)
    meta0 = next(iter(runs.values()))[1]
    warnings = "".join(sidecar.plan_warning(meta, mode) for mode, (_, meta) in runs.items())
    fig.suptitle(f"{plotting.run_label(meta0)}: CoP per mode, CoP region $X = {half_x:.3f}$ m, "
                 f"$Y = {half_y:.3f}$ m" + warnings, fontsize=8)
    plotting.save(fig, snakemake.output.pdf, dpi=snakemake.params.dpi)
    sidecar.write(snakemake.output.json, {"figure": "cop_modes", "cop_fraction": fraction,
                                          "X_m": half_x, "Y_m": half_y, "modes": numbers})
