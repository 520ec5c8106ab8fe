"""Figure: deviation of the uncontrolled floating base (x, y, z) from the plan, per controller."""
import matplotlib.pyplot as plt

from wbto.analysis import plotting, sidecar
from wbto.analysis.io import load_json, load_npz, log_of, logged

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    controllers = list(snakemake.params.controllers)
    runs = [(load_npz(n), load_json(j)) for n, j in zip(snakemake.input.npz, snakemake.input.json)]
    plotting.use_style()
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(plotting.TEXT_WIDTH_IN, 4.5))
    for i, (name, (arrays, meta)) in enumerate(zip(controllers, runs)):
        upright = "upright" if meta.get("upright") else "fell"
        for k, ax in enumerate(axes):
            ax.plot(arrays["t"], arrays["base_deviation"][:, k], color=plotting.controller_color(i),
                    label=f"{name} ({upright})" if k == 0 else None)
            if meta.get("fallen_at_s") is not None:
                ax.axvline(meta["fallen_at_s"], color=plotting.controller_color(i), linestyle=":")
    for ax, axis in zip(axes, "xyz"):
        ax.axhline(0.0, **plotting.LIMIT_STYLE)
        ax.set_ylabel(f"$\\Delta {axis}$ (m)")
    axes[0].legend(loc="best")
    axes[-1].set_xlabel("time (s)")
    meta = runs[0][1]
    plan = load_json(snakemake.input.solution)
    fig.suptitle(f"{plotting.run_label(meta)}: floating-base deviation "
                 "(simulated - planned)" + sidecar.plan_warning(plan))
    plotting.save(fig, snakemake.output.pdf, dpi=snakemake.params.dpi)
    sidecar.write(snakemake.output.json, {
        "figure": "base_motion", "plan": sidecar.plan_info(plan),
        "controllers": {name: {
            "upright": bool(m.get("upright")), "fallen_at_s": m.get("fallen_at_s"),
            **{axis: sidecar.extrema(a["base_deviation"][:, k]) for k, axis in enumerate("xyz")}}
            for name, (a, m) in zip(controllers, runs)}})
