"""Figure (chapter 3): admissible CoP region of a sole and the friction pyramid of the robot.

Reads the robot config only: sole rectangle (length x width) and friction coefficient.
"""
import matplotlib.pyplot as plt
import numpy as np

from wbto.analysis import plotting, sidecar
from wbto.analysis.io import load_robot_config, log_of, logged

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    robot = load_robot_config(snakemake.input.robot)
    length, width = robot["sole"]["length"], robot["sole"]["width"]
    mu = float(robot["friction_coefficient"])
    plotting.use_style()
    fig, (ax_cop, ax_fr) = plt.subplots(1, 2, figsize=(plotting.TEXT_WIDTH_IN, 2.8))
    for i, fraction in enumerate(sorted(snakemake.params.fractions, reverse=True)):
        plotting.sole_rectangle(ax_cop, (0.0, 0.0), fraction * length, fraction * width,
                                edgecolor=f"C{i}", linestyle="-" if i == 0 else "--",
                                label=f"CoP region {fraction:.0%}: $|p_x| \\leq {fraction * length / 2:.3f}$, "
                                      f"$|p_y| \\leq {fraction * width / 2:.3f}$ m")
    ax_cop.plot(0, 0, "k+")
    ax_cop.set_xlim(-0.75 * length, 0.75 * length)
    ax_cop.set_ylim(-1.2 * width, 1.5 * width)
    ax_cop.set_aspect("equal")
    ax_cop.set_xlabel("$p_x$ (m), sole frame")
    ax_cop.set_ylabel("$p_y$ (m)")
    ax_cop.legend(loc="upper center", fontsize=6)
    ax_cop.set_title(f"{robot['name']}: sole {length:.2f} m x {width:.2f} m")
    square = np.array([[mu, mu], [-mu, mu], [-mu, -mu], [mu, -mu], [mu, mu]])
    ax_fr.fill(square[:, 0], square[:, 1], color="C0", alpha=0.25,
               label="pyramid $|f_x|, |f_y| \\leq \\mu f_z$")
    angle = np.linspace(0, 2 * np.pi, 200)
    ax_fr.plot(mu * np.cos(angle), mu * np.sin(angle), "k--", label="Coulomb cone")
    ax_fr.set_aspect("equal")
    ax_fr.set_xlim(-1.4 * mu, 1.4 * mu)
    ax_fr.set_ylim(-1.4 * mu, 1.8 * mu)
    ax_fr.set_xlabel("$f_x / f_z$")
    ax_fr.set_ylabel("$f_y / f_z$")
    ax_fr.legend(loc="upper center", fontsize=6)
    ax_fr.set_title(f"friction, $\\mu = {mu}$")
    plotting.save(fig, snakemake.output.pdf, dpi=snakemake.params.dpi)
    sidecar.write(snakemake.output.json, {
        "figure": "cop_region", "robot": robot["name"], "sole_length_m": length,
        "sole_width_m": width, "friction_coefficient": mu,
        "regions": {f"{fraction:g}": {"X_m": fraction * length / 2, "Y_m": fraction * width / 2}
                    for fraction in snakemake.params.fractions}})
