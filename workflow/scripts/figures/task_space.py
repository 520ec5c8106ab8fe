"""Figure (chapter 4): task-space motion of a walk, the CoM (x, y, z) and both soles' position
and velocity (x, z) over time, with the gait phases shaded.

Phases from the saved contact flags and knot kinds (wbto.analysis.zmp.knot_phases): single
support on the left / right sole (the other one swings), double support; the touchdowns (impulse
knots) as vertical lines. Sole velocities are forward differences of the saved sole positions
over the running knots (the impulse knots' zero-duration intervals skipped). The sidecar holds
the extrema of every plotted series, the phase durations, the touchdown times, the swing apex
and the soles' largest speed while in contact (0 for a sole that does not slip). Reads the
solution npz/json only.
"""

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Patch

from wbto.analysis import plotting, sidecar, zmp
from wbto.analysis.io import load_solution, log_of, logged

FEET = ("left", "right")
PHASE_STYLE = {  # shading of the phases (knot_phases names)
    "left": {"color": plotting.FOOT_COLORS["left"], "alpha": 0.10,
             "label": "single support, left stance"},
    "right": {"color": plotting.FOOT_COLORS["right"], "alpha": 0.10,
              "label": "single support, right stance"},
    "double": {"color": "0.5", "alpha": 0.12, "label": "double support"},
    "flight": {"color": "0.9", "alpha": 0.0, "label": "flight"},
}
TOUCHDOWN_STYLE = {"color": "k", "linestyle": ":", "linewidth": 0.8}


def shade_phases(ax, segments, touchdowns) -> None:
    for phase, t0, t1 in segments:
        style = PHASE_STYLE.get(phase, PHASE_STYLE["flight"])
        ax.axvspan(t0, t1, color=style["color"], alpha=style["alpha"], linewidth=0, zorder=0)
    for t in touchdowns:
        ax.axvline(t, zorder=1, **TOUCHDOWN_STYLE)


def phase_handles(segments, touchdowns) -> list:
    present = [p for p in PHASE_STYLE if any(s[0] == p for s in segments) and
               PHASE_STYLE[p]["alpha"] > 0]
    handles = [Patch(color=PHASE_STYLE[p]["color"], alpha=2.5 * PHASE_STYLE[p]["alpha"],
                     label=PHASE_STYLE[p]["label"], linewidth=0) for p in present]
    if touchdowns:
        handles.append(plt.Line2D([], [], label="touchdown", **TOUCHDOWN_STYLE))
    return handles


def phase_durations(segments) -> dict:
    out = {}
    for phase, t0, t1 in segments:
        out[phase] = out.get(phase, 0.0) + (t1 - t0)
    return out


def task_space_figure(arrays: dict, meta: dict) -> tuple:
    """(figure, sidecar numbers) of a saved walk."""
    t = np.asarray(arrays["t"], float)
    kinds = arrays.get("knot_kind")
    contact = {f: np.asarray(arrays[f"in_contact_{f}"], bool) for f in FEET}
    phases = zmp.knot_phases(kinds, contact["left"], contact["right"])
    segments = zmp.phase_segments(t, phases)
    touchdowns = zmp.touchdown_times(t, kinds)
    com = np.asarray(arrays["com"], float)
    fig = plt.figure(figsize=(plotting.TEXT_WIDTH_IN * 1.3, plotting.TEXT_WIDTH_IN * 0.75))
    grid = fig.add_gridspec(6, 3)
    com_axes = [fig.add_subplot(grid[2 * i:2 * i + 2, 0]) for i in range(3)]
    pos_axes = [fig.add_subplot(grid[3 * i:3 * i + 3, 1], sharex=com_axes[0]) for i in range(2)]
    vel_axes = [fig.add_subplot(grid[3 * i:3 * i + 3, 2], sharex=com_axes[0]) for i in range(2)]
    for ax in com_axes[1:]:
        ax.sharex(com_axes[0])
    for i, (ax, axis) in enumerate(zip(com_axes, "xyz")):
        ax.plot(t, com[:, i], color="k", label="CoM")
        ax.set_ylabel(f"CoM {axis} (m)")
    numbers = {"com": {axis: sidecar.extrema(com[:, i]) for i, axis in enumerate("xyz")},
               "com_start": com[0], "com_end": com[-1], "feet": {}}
    for side in FEET:
        color = plotting.FOOT_COLORS[side]
        p = np.asarray(arrays[f"foot_{side}"], float)
        tk, v = zmp.running_differences(t, p, kinds)
        for ax, i, axis in ((pos_axes[0], 0, "x"), (pos_axes[1], 2, "z")):
            ax.plot(t, p[:, i], color=color, label=f"{side} sole")
        for ax, i in ((vel_axes[0], 0), (vel_axes[1], 2)):
            ax.step(tk, v[:, i], where="post", color=color, label=f"{side} sole")
        # running knots k with the sole in contact: the sole's velocity over [t_k, t_k+1]
        keep = np.array([k for k in range(len(t) - 1) if t[k + 1] - t[k] > 1e-12 and
                         (kinds is None or str(kinds[k]) != "impulse")])
        stance = contact[side][keep] if len(keep) else np.zeros(0, bool)
        speed = np.linalg.norm(v, axis=1)
        numbers["feet"][side] = {
            "x": sidecar.extrema(p[:, 0]), "z": sidecar.extrema(p[:, 2]),
            "vx": sidecar.extrema(v[:, 0]), "vz": sidecar.extrema(v[:, 2]),
            "apex_z": float(np.max(p[:, 2] - p[0, 2])),
            "stance_speed_max": float(speed[stance].max()) if stance.any() else None,
            "travel_x": float(p[-1, 0] - p[0, 0])}
    pos_axes[0].set_ylabel("sole x (m)")
    pos_axes[1].set_ylabel("sole z (m)")
    vel_axes[0].set_ylabel("sole vx (m/s)")
    vel_axes[1].set_ylabel("sole vz (m/s)")
    pos_axes[0].legend(loc="upper left")
    for ax in com_axes + pos_axes + vel_axes:
        shade_phases(ax, segments, touchdowns)
        ax.set_xlim(t[0], t[-1])
    for ax in (com_axes[-1], pos_axes[-1], vel_axes[-1]):
        ax.set_xlabel("time (s)")
    for ax in com_axes[:-1] + pos_axes[:-1] + vel_axes[:-1]:
        ax.tick_params(labelbottom=False)
    fig.legend(handles=phase_handles(segments, touchdowns), loc="outside lower center",
               ncols=4, frameon=False)
    fig.suptitle(f"{plotting.run_label(meta)}: CoM and soles ({meta.get('solver', '')}); "
                 "sole velocities: finite differences over the running knots"
                 + warning(meta))
    numbers = {"figure": "task_space", "plan": sidecar.plan_info(meta), "knots": int(len(t)),
               "duration_s": float(t[-1] - t[0]), "touchdown_s": touchdowns,
               "phase_durations_s": phase_durations(segments), **numbers}
    return fig, numbers


def warning(meta: dict, width: int = 120) -> str:
    """The title line(s) of a plan that did not converge / achieve its task, wrapped."""
    return sidecar.plan_warning_wrapped(meta, width)


def main(smk) -> None:
    with logged(log_of(smk)):
        arrays, meta = load_solution(smk.input.npz, smk.input.json)
        plotting.use_style()
        fig, numbers = task_space_figure(arrays, meta)
        plotting.save(fig, smk.output.pdf, dpi=smk.params.dpi)
        sidecar.write(smk.output.json, numbers)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821 (injected by Snakemake)
