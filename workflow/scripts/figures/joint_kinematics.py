"""Figure (chapter 4): joint kinematics of the torso and legs during a walk: q, qd and qdd (rows)
of each joint group (columns: left leg, right leg, torso), position / velocity limits as dashed
lines in the joint's colour, the gait phases shaded and the touchdowns as vertical lines.

The joints shown are the actuated joints whose names match ``params.joints`` (a regex; the
workflow passes the union of the robot config's ``joint_groups``); ``params.groups`` (label ->
regex, the robot's ``joint_groups``) puts them into columns (joints of no group: "other"). qdd = (v_{k+1} - v_k) / dt over the running knots
(the integrator's acceleration; the impulse knots' velocity jumps excluded). The joint torques
are in the joint_torques figure. The sidecar holds per joint the extrema of q, qd, qdd, the
samples beyond the limits and the smallest distance to the position / velocity limits (negative:
beyond). Reads the solution npz/json only.
"""
import re

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Patch

from wbto.analysis import plotting, sidecar, zmp
from wbto.analysis.io import (actuated_joint_names, joint_positions, joint_velocities,
                              load_solution, log_of, logged)

DEFAULT_JOINTS = ".*"  # every actuated joint, in one column, for a robot without joint_groups
DEFAULT_GROUPS = {"joints": ".*"}
PHASE_COLORS = {"left": plotting.FOOT_COLORS["left"], "right": plotting.FOOT_COLORS["right"],
                "double": "0.5"}
PHASE_LABELS = {"left": "single support, left stance", "right": "single support, right stance",
                "double": "double support"}


def joint_groups(names, pattern: str, groups: dict) -> dict:
    """{group label: [joint index, ...]} of the joints matching ``pattern`` (ordered as
    ``groups``; joints of no group under "other"; empty groups dropped)."""
    out = {label: [] for label in groups}
    out["other"] = []
    for j, name in enumerate(names):
        if not re.fullmatch(pattern, name):
            continue
        label = next((g for g, rx in groups.items() if re.fullmatch(rx, name)), "other")
        out[label].append(j)
    return {g: idx for g, idx in out.items() if idx}


def short_name(name: str) -> str:
    return name[:-len("_joint")] if name.endswith("_joint") else name


def margin(values, lower, upper) -> float:
    """Smallest distance (rad, rad/s) of a series to its finite limits (negative: beyond)."""
    a = np.asarray(values, float)
    out = []
    if np.isfinite(lower):
        out.append(float(np.min(a - lower)))
    if np.isfinite(upper):
        out.append(float(np.min(upper - a)))
    return min(out) if out else None


def joint_kinematics_figure(arrays: dict, meta: dict, pattern: str = DEFAULT_JOINTS,
                            groups: dict | None = None) -> tuple:
    """(figure, sidecar numbers) of a saved walk."""
    groups = DEFAULT_GROUPS if groups is None else groups
    t = np.asarray(arrays["t"], float)
    kinds = arrays.get("knot_kind")
    q, v = joint_positions(arrays), joint_velocities(arrays)
    names = actuated_joint_names(meta, q.shape[1])
    columns = joint_groups(names, pattern, groups)
    if not columns:
        raise ValueError(f"no actuated joint matches {pattern!r}: {names}")
    tk, qdd = zmp.running_differences(t, v, kinds)
    phases = zmp.knot_phases(kinds, arrays["in_contact_left"], arrays["in_contact_right"])
    segments = zmp.phase_segments(t, phases)
    touchdowns = zmp.touchdown_times(t, kinds)
    lower, upper = np.asarray(arrays["q_lower"], float), np.asarray(arrays["q_upper"], float)
    vlim = np.asarray(arrays["v_limit"], float)
    ncols = len(columns)
    fig, axes = plt.subplots(3, ncols, sharex=True, squeeze=False,
                             figsize=(max(plotting.TEXT_WIDTH_IN, 2.3 * ncols),
                                      plotting.TEXT_WIDTH_IN * 0.9))
    joints = {}
    for c, (label, idx) in enumerate(columns.items()):
        ax_q, ax_v, ax_a = axes[:, c]
        for n, j in enumerate(idx):
            color = f"C{n % 10}"
            ax_q.plot(t, q[:, j], color=color, label=short_name(names[j]))
            ax_v.plot(t, v[:, j], color=color)
            ax_a.step(tk, qdd[:, j], where="post", color=color)
            for ax, lo, hi in ((ax_q, lower[j], upper[j]), (ax_v, -vlim[j], vlim[j])):
                for value in (lo, hi):
                    if np.isfinite(value):
                        ax.axhline(value, color=color, linestyle="--", linewidth=0.6, alpha=0.7)
            joints[names[j]] = {
                "group": label,
                "q": sidecar.extrema(q[:, j]), "qd": sidecar.extrema(v[:, j]),
                "qdd": sidecar.extrema(qdd[:, j]),
                "q_limit_margin": margin(q[:, j], lower[j], upper[j]),
                "qd_limit_margin": margin(v[:, j], -vlim[j], vlim[j]),
                "q_limit_crossings": sidecar.crossings(q[:, j], lower[j], upper[j]),
                "qd_limit_crossings": sidecar.crossings(v[:, j], -vlim[j], vlim[j])}
        ax_q.set_title(label)
        ax_q.legend(loc="upper right", ncols=2, fontsize=5.5, handlelength=1.2,
                    columnspacing=0.8, framealpha=0.8)
        ax_a.set_xlabel("time (s)")
        for ax in (ax_q, ax_v, ax_a):
            for phase, t0, t1 in segments:
                if phase in PHASE_COLORS:
                    ax.axvspan(t0, t1, color=PHASE_COLORS[phase],
                               alpha=0.12 if phase == "double" else 0.10, linewidth=0, zorder=0)
            for td in touchdowns:
                ax.axvline(td, color="k", linestyle=":", linewidth=0.8, zorder=1)
            ax.set_xlim(t[0], t[-1])
    axes[0, 0].set_ylabel("q (rad)")
    axes[1, 0].set_ylabel("qd (rad/s)")
    axes[2, 0].set_ylabel("qdd (rad/s$^2$)")
    handles = [Patch(color=PHASE_COLORS[p], alpha=0.3, linewidth=0, label=PHASE_LABELS[p])
               for p in PHASE_COLORS if any(s[0] == p for s in segments)]
    handles.append(plt.Line2D([], [], color="k", linestyle=":", linewidth=0.8, label="touchdown"))
    handles.append(plt.Line2D([], [], color="0.3", linestyle="--", linewidth=0.6,
                              label="limit (joint's colour)"))
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), frameon=False)
    fig.suptitle(f"{plotting.run_label(meta)}: torso and leg joints ({meta.get('solver', '')}); "
                 "qdd: (v[k+1] - v[k]) / dt over the running knots" + warning(meta))
    near = sorted(joints, key=lambda n: joints[n]["q_limit_margin"]
                  if joints[n]["q_limit_margin"] is not None else np.inf)
    numbers = {"figure": "joint_kinematics", "plan": sidecar.plan_info(meta),
               "knots": int(len(t)), "pattern": pattern,
               "groups": {g: [names[j] for j in idx] for g, idx in columns.items()},
               "joints": joints, "closest_to_position_limit": near[0],
               "q_limit_crossings": sum(j["q_limit_crossings"] for j in joints.values()),
               "qd_limit_crossings": sum(j["qd_limit_crossings"] for j in joints.values()),
               "qdd_absmax": max(j["qdd"]["absmax"] or 0.0 for j in joints.values())}
    return fig, numbers


def warning(meta: dict, width: int = 110) -> str:
    """The title line(s) of a plan that did not converge / achieve its task, wrapped."""
    return sidecar.plan_warning_wrapped(meta, width)


def main(smk) -> None:
    with logged(log_of(smk)):
        arrays, meta = load_solution(smk.input.npz, smk.input.json)
        plotting.use_style()
        fig, numbers = joint_kinematics_figure(arrays, meta, smk.params.joints,
                                               dict(smk.params.groups))
        plotting.save(fig, smk.output.pdf, dpi=smk.params.dpi)
        sidecar.write(smk.output.json, numbers)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821 (injected by Snakemake)
