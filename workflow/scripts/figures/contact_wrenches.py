"""Figure: contact wrench (Fx, Fy, Fz, Tx, Ty, Tz) of both feet in their sole frames."""
import matplotlib.pyplot as plt
import numpy as np

from wbto.analysis import plotting, sidecar
from wbto.analysis.io import load_solution, log_of, logged

LABELS = ["$F_x$ (N)", "$F_y$ (N)", "$F_z$ (N)", "$T_x$ (N m)", "$T_y$ (N m)", "$T_z$ (N m)"]

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    arrays, meta = load_solution(snakemake.input.npz, snakemake.input.json)
    plotting.use_style()
    t = arrays["t"][:-1]
    impulse = np.asarray(arrays["knot_kind"]).astype(str) == "impulse"
    fig, axes = plt.subplots(6, 1, sharex=True, figsize=(plotting.TEXT_WIDTH_IN, 7.5))
    numbers = {}
    for side in ("left", "right"):
        w = arrays[f"wrench_{side}"].astype(float).copy()
        w[~np.asarray(arrays[f"in_contact_{side}"], bool)] = np.nan
        w[impulse] = np.nan  # impulses (N s) are not forces: marked by a vertical line
        numbers[side] = {"contact_knots": int(np.sum(arrays[f"in_contact_{side}"])),
                         **{c: sidecar.extrema(w[:, i])
                            for i, c in enumerate(["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"])}}
        for i, ax in enumerate(axes):
            ax.step(t, w[:, i], where="post", color=plotting.FOOT_COLORS[side],
                    label=f"{side} foot" if i == 0 else None)
    for ax, label in zip(axes, LABELS):
        ax.set_ylabel(label)
        for k in np.flatnonzero(impulse):
            ax.axvline(t[k], color="k", linestyle=":", linewidth=0.8)
        plotting.shade_flight(ax, arrays["t"], arrays["in_contact_left"],
                              arrays["in_contact_right"])
    axes[0].legend(loc="upper right", ncol=2)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"{plotting.run_label(meta)}: contact wrenches in the "
                 f"sole frames ({meta.get('solver', '')}); dotted: touchdown impulse"
                 + sidecar.plan_warning(meta))
    plotting.save(fig, snakemake.output.pdf, dpi=snakemake.params.dpi)
    flight = ~(np.asarray(arrays["in_contact_left"], bool)
               | np.asarray(arrays["in_contact_right"], bool))
    sidecar.write(snakemake.output.json, {
        "figure": "contact_wrenches", "plan": sidecar.plan_info(meta), "knots": int(len(t)),
        "impulse_knots": int(impulse.sum()), "flight_knots": int(flight.sum()),
        "touchdown_times_s": [float(t[k]) for k in np.flatnonzero(impulse)], "feet": numbers})
