"""Figure: top view of the soles (at the contact positions), the CoM path and each foot's CoP.

The CoP is saved in the sole frame; it is drawn in world coordinates as foot position + CoP,
with the sole frames aligned with the world axes (flat ground, feet facing forward).
"""
import matplotlib.pyplot as plt
import numpy as np

from wbto.analysis import plotting, sidecar
from wbto.analysis.io import load_solution, log_of, logged


def contact_positions(feet, contact, tol=1e-3):
    """Distinct (x, y) positions of a foot while in contact."""
    points = []
    for p in feet[:len(contact)][np.asarray(contact, bool)]:
        if not any(np.linalg.norm(p[:2] - q) < tol for q in points):
            points.append(p[:2].copy())
    return points


with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    arrays, meta = load_solution(snakemake.input.npz, snakemake.input.json)
    sole = snakemake.params.sole
    fraction = float(snakemake.params.cop_fraction)
    plotting.use_style()
    fig, ax = plt.subplots(figsize=(plotting.TEXT_WIDTH_IN * 0.8, plotting.TEXT_WIDTH_IN * 0.7))
    numbers = {}
    for side in ("left", "right"):
        color = plotting.FOOT_COLORS[side]
        contact = np.asarray(arrays[f"in_contact_{side}"], bool)
        feet = arrays[f"foot_{side}"]
        for i, centre in enumerate(contact_positions(feet, contact)):
            plotting.sole_rectangle(ax, centre, sole["length"], sole["width"], edgecolor=color,
                                    label=f"{side} sole" if i == 0 else None)
            if fraction < 1.0:
                plotting.sole_rectangle(ax, centre, fraction * sole["length"],
                                        fraction * sole["width"], edgecolor=color,
                                        linestyle="--", linewidth=0.7)
        cop = arrays[f"cop_{side}"]
        world = feet[:len(cop), :2] + cop
        world[~contact] = np.nan
        rel = np.asarray(cop, float)[contact]
        numbers[side] = {
            "sole_positions": len(contact_positions(feet, contact)),
            "contact_knots": int(contact.sum()),
            "cop_x": sidecar.extrema(world[:, 0]), "cop_y": sidecar.extrema(world[:, 1]),
            "cop_outside_region": int(np.sum((np.abs(rel[:, 0]) > 0.5 * fraction * sole["length"]
                                              + 1e-9)
                                             | (np.abs(rel[:, 1]) > 0.5 * fraction * sole["width"]
                                                + 1e-9)))}
        sc = ax.scatter(world[:, 0], world[:, 1], c=arrays["t"][:len(cop)], cmap="viridis",
                        s=6, marker="o" if side == "left" else "s", linewidths=0,
                        label=f"CoP {side}")
    ax.plot(arrays["com"][:, 0], arrays["com"][:, 1], color="k", label="CoM")
    ax.plot(*arrays["com"][0, :2], "k^", markersize=4)
    fig.colorbar(sc, ax=ax, label="time (s)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best")
    ax.set_title(f"{plotting.run_label(meta)}: stability, top view "
                 f"({meta.get('solver', '')})" + sidecar.plan_warning(meta))
    plotting.save(fig, snakemake.output.pdf, dpi=snakemake.params.dpi)
    com = np.asarray(arrays["com"], float)
    sidecar.write(snakemake.output.json, {
        "figure": "stability", "plan": sidecar.plan_info(meta), "feet": numbers,
        "com_start": com[0], "com_end": com[-1],
        "com_x": sidecar.extrema(com[:, 0]), "com_y": sidecar.extrema(com[:, 1]),
        "com_z": sidecar.extrema(com[:, 2])})
