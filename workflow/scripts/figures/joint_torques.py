"""Figure: torques of the actuated joints with the torque limits as dashed lines."""
import numpy as np

from wbto.analysis import plotting, sidecar
from wbto.analysis.io import actuated_joint_names, load_solution, log_of, logged

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    arrays, meta = load_solution(snakemake.input.npz, snakemake.input.json)
    plotting.use_style()
    t, us = arrays["t"][:-1], arrays["us"].astype(float).copy()
    impulse = np.asarray(arrays["knot_kind"]).astype(str) == "impulse"
    us[impulse] = np.nan  # no torque at impulse knots
    names = actuated_joint_names(meta, us.shape[1])
    fig, cells = plotting.joint_grid(len(names), ncols=4, rows_per_joint=1, height_per_row=1.1)
    for j, (ax,) in enumerate(cells):
        ax.step(t, us[:, j], where="post", color="C2")
        limit = arrays["tau_limit"][j]
        plotting.limit_lines(ax, -limit, limit)
        plotting.shade_flight(ax, arrays["t"], arrays["in_contact_left"],
                              arrays["in_contact_right"])
        ax.set_title(names[j])
        if j % 4 == 0:
            ax.set_ylabel("torque (N m)")
    fig.suptitle(f"{plotting.run_label(meta)}: joint torques "
                 f"({meta.get('solver', '')}); dashed: torque limits, grey: flight"
                 + sidecar.plan_warning(meta))
    plotting.save(fig, snakemake.output.pdf, dpi=snakemake.params.dpi)
    joints = {}
    for j, name in enumerate(names):
        limit = float(arrays["tau_limit"][j])
        finite = us[np.isfinite(us[:, j]), j]
        joints[name] = {**sidecar.extrema(us[:, j]), "limit": limit,
                        "limit_crossings": sidecar.crossings(finite, -limit, limit),
                        "knots_within_1pct_of_limit": int(np.sum(np.abs(finite)
                                                                 >= 0.99 * limit))}
    sidecar.write(snakemake.output.json, {
        "figure": "joint_torques", "plan": sidecar.plan_info(meta), "knots": int(len(t)),
        "impulse_knots": int(impulse.sum()), "joints": joints,
        "limit_crossings": sum(v["limit_crossings"] for v in joints.values()),
        "largest_torque_fraction": max((float(np.nanmax(np.abs(us[:, j])) / arrays["tau_limit"][j])
                                        for j in range(len(names))
                                        if np.isfinite(us[:, j]).any()), default=None)})
