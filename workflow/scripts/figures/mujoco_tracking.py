"""Figure: reference vs MuJoCo joint angles of the key joints (largest motion), per controller."""
import matplotlib.pyplot as plt
import numpy as np

from wbto.analysis import plotting, sidecar
from wbto.analysis.io import actuated_joint_names, load_json, load_npz, log_of, logged

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    controllers = list(snakemake.params.controllers)
    runs = [(load_npz(n), load_json(j)) for n, j in zip(snakemake.input.npz, snakemake.input.json)]
    plotting.use_style()
    ref = runs[0][0]
    nu = ref["q_ref"].shape[1]
    plan = load_json(snakemake.input.solution)
    names = actuated_joint_names(plan, nu)
    keys = np.argsort(-np.ptp(ref["q_ref"], axis=0))[: min(int(snakemake.params.joints), nu)]
    keys = sorted(keys)
    fig, axes = plt.subplots(len(keys), 1, sharex=True, squeeze=False,
                             figsize=(plotting.TEXT_WIDTH_IN, 1.5 * len(keys) + 0.6))
    for ax, j in zip(axes[:, 0], keys):
        ax.plot(ref["t"], ref["q_ref"][:, j], label="reference", **plotting.REFERENCE_STYLE)
        for i, (name, (arrays, meta)) in enumerate(zip(controllers, runs)):
            ax.plot(arrays["t"], arrays["q_sim"][:, j], color=plotting.controller_color(i),
                    label=f"{name} (RMSE {np.sqrt(np.mean((arrays['q_sim'][:, j] - arrays['q_ref'][:, j]) ** 2)):.3f} rad)")
            if meta.get("fallen_at_s") is not None:
                ax.axvline(meta["fallen_at_s"], color=plotting.controller_color(i), linestyle=":")
        ax.set_ylabel(f"{names[j]} (rad)")
        ax.legend(loc="best")
    axes[-1, 0].set_xlabel("time (s)")
    meta = runs[0][1]
    fig.suptitle(f"{plotting.run_label(meta)}: MuJoCo joint tracking; "
                 "dotted: fall detected" + sidecar.plan_warning(plan))
    plotting.save(fig, snakemake.output.pdf, dpi=snakemake.params.dpi)
    sidecar.write(snakemake.output.json, {
        "figure": "mujoco_tracking", "plan": sidecar.plan_info(plan),
        "joints": [names[j] for j in keys],
        "reference": {names[j]: sidecar.extrema(ref["q_ref"][:, j]) for j in keys},
        "controllers": {name: {
            "upright": bool(m.get("upright")), "fallen_at_s": m.get("fallen_at_s"),
            "rmse_rad": {names[j]: float(np.sqrt(np.mean((a["q_sim"][:, j] - a["q_ref"][:, j]) ** 2)))
                         for j in keys}}
            for name, (a, m) in zip(controllers, runs)}})
