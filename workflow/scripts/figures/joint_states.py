"""Figure: q and qd of the actuated joints, limits as dashed lines."""
from wbto.analysis import plotting, sidecar
from wbto.analysis.io import (actuated_joint_names, joint_positions, joint_velocities, load_solution,
                              log_of, logged)

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    arrays, meta = load_solution(snakemake.input.npz, snakemake.input.json)
    plotting.use_style()
    t = arrays["t"]
    q, v = joint_positions(arrays), joint_velocities(arrays)
    names = actuated_joint_names(meta, q.shape[1])
    fig, cells = plotting.joint_grid(len(names), ncols=4, rows_per_joint=2, height_per_row=0.8)
    for j, (ax_q, ax_v) in enumerate(cells):
        ax_q.plot(t, q[:, j], color="C0")
        plotting.limit_lines(ax_q, arrays["q_lower"][j], arrays["q_upper"][j])
        ax_q.set_title(names[j])
        ax_v.plot(t, v[:, j], color="C1")
        plotting.limit_lines(ax_v, -arrays["v_limit"][j], arrays["v_limit"][j])
        for ax in (ax_q, ax_v):
            plotting.shade_flight(ax, t, arrays["in_contact_left"], arrays["in_contact_right"])
        if j % 4 == 0:
            ax_q.set_ylabel("q (rad)")
            ax_v.set_ylabel("qd (rad/s)")
    fig.suptitle(f"{plotting.run_label(meta)}: joint angles and "
                 f"velocities ({meta.get('solver', '')}); dashed: limits, grey: flight"
                 + sidecar.plan_warning(meta))
    plotting.save(fig, snakemake.output.pdf, dpi=snakemake.params.dpi)
    joints = {}
    for j, name in enumerate(names):
        joints[name] = {
            "q": sidecar.extrema(q[:, j]), "qd": sidecar.extrema(v[:, j]),
            "q_limit_crossings": sidecar.crossings(q[:, j], arrays["q_lower"][j],
                                                   arrays["q_upper"][j]),
            "qd_limit_crossings": sidecar.crossings(v[:, j], -arrays["v_limit"][j],
                                                    arrays["v_limit"][j])}
    sidecar.write(snakemake.output.json, {
        "figure": "joint_states", "plan": sidecar.plan_info(meta), "knots": int(len(t)),
        "duration_s": float(t[-1] - t[0]), "joints": joints,
        "q_limit_crossings": sum(v["q_limit_crossings"] for v in joints.values()),
        "qd_limit_crossings": sum(v["qd_limit_crossings"] for v in joints.values())})
