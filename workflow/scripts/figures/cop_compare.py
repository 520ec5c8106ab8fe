"""Figure (chapter 4): stability of the dynamic walk with the CoP region of the whole sole
(CoP100, walk_dynamic) and of half of it (CoP50, walk_dynamic_cop50), top views side by side.

Each panel: the sole rectangle at each footstep (solid) with its CoP region (the sole scaled by
the experiment's ``cop_fraction``, dashed), the CoM path, the CoP of each foot over the contact
knots and the ZMP of the contact wrenches (wbto.analysis.zmp.zmp), all in world coordinates. The
sole placements come from the saved sole positions and, for their rotation, from the saved states
with Pinocchio (the robot config is an input); impulse knots (touchdowns) are left out of the CoP
and ZMP paths (their wrenches are impulses). The sidecar holds per experiment the CoP extrema in
the sole frame, the contact knots whose CoP lies outside the sole / the CoP region and by how
much, and the ZMP's largest signed distance from the support polygon (convex hull of the soles in
contact; > 0 outside) and from the hull of the CoP regions. Reads the solution npz/json (and the
robot config for the sole rotations) only.
"""

import matplotlib.pyplot as plt
import numpy as np

from wbto.analysis import plotting, sidecar, zmp
from wbto.analysis.io import load_solution, log_of, logged

FEET = ("left", "right")
ZMP_COLOR = "tab:green"


def contact_runs(contact) -> list:
    """(first, last) knot of each maximal run of contact knots."""
    out, start = [], None
    for k, c in enumerate(list(contact) + [False]):
        if c and start is None:
            start = k
        elif not c and start is not None:
            out.append((start, k - 1))
            start = None
    return out


def outside_rectangle(cop, length: float, width: float) -> np.ndarray:
    """Per row of sole-frame CoPs (n, 2): the distance (m) outside the centred rectangle (0
    inside, NaN for NaN)."""
    cop = np.asarray(cop, float)
    d = np.maximum(np.abs(cop) - 0.5 * np.array([length, width]), 0.0)
    return np.linalg.norm(d, axis=1) if len(cop) else np.zeros(0)


def walk_stability(arrays: dict, sole: dict, fraction: float, rotations=None) -> dict:
    """World CoPs, ZMP, footsteps and the sidecar numbers of one saved walk. ``rotations``: dict
    foot -> (N+1, 3, 3) sole rotations (None: soles aligned with the world axes)."""
    length, width = float(sole["length"]), float(sole["width"])
    t = np.asarray(arrays["t"], float)
    kinds = arrays.get("knot_kind")
    n = len(arrays["in_contact_left"])
    running = np.array([kinds is None or str(kinds[k]) != "impulse" for k in range(n)], bool)
    contact = {f: np.asarray(arrays[f"in_contact_{f}"], bool) for f in FEET}
    pos = {f: np.asarray(arrays[f"foot_{f}"], float) for f in FEET}
    R = {f: (np.broadcast_to(np.eye(3), (n + 1, 3, 3)) if rotations is None
             else np.asarray(rotations[f], float)) for f in FEET}
    yaws = {f: zmp.yaw(R[f]) for f in FEET}
    wrenches = {f: np.asarray(arrays[f"wrench_{f}"], float) for f in FEET}
    active = {f: contact[f] & running for f in FEET}
    out = {"t": t[:n], "feet": {}, "footsteps": {}, "numbers": {}}
    numbers = {"contact_knots": int(np.sum(active["left"] | active["right"])),
               "impulse_knots_excluded": int(np.sum(~running)), "feet": {}}
    for f in FEET:
        world = zmp.cop_world(wrenches[f], pos[f][:n], R[f][:n])
        world[~active[f]] = np.nan
        local = np.asarray(arrays[f"cop_{f}"], float)[active[f]]
        ok = np.all(np.isfinite(local), axis=1)
        out_sole = outside_rectangle(local[ok], length, width)
        out_region = outside_rectangle(local[ok], fraction * length, fraction * width)
        out["feet"][f] = world
        out["footsteps"][f] = [(pos[f][a, :2], float(yaws[f][a])) for a, _ in
                               contact_runs(contact[f])]
        numbers["feet"][f] = {
            "contact_knots": int(active[f].sum()), "footsteps": len(out["footsteps"][f]),
            "cop_x_sole": sidecar.extrema(local[:, 0]), "cop_y_sole": sidecar.extrema(local[:, 1]),
            "cop_outside_sole_knots": int(np.sum(out_sole > 1e-9)),
            "cop_outside_sole_max_m": float(out_sole.max()) if len(out_sole) else 0.0,
            "cop_outside_region_knots": int(np.sum(out_region > 1e-9)),
            "cop_outside_region_max_m": float(out_region.max()) if len(out_region) else 0.0}
    p_zmp = zmp.zmp(wrenches, {f: pos[f][:n] for f in FEET}, {f: R[f][:n] for f in FEET},
                    contact=active)
    p_zmp[~running] = np.nan
    out["zmp"] = p_zmp
    yaw_n = {f: yaws[f][:n] for f in FEET}
    distances = {}
    for key, scale in (("support_polygon", 1.0), ("cop_regions", fraction)):
        polys = zmp.support_polygons(pos, active, scale * length, scale * width, yaw_n)
        d = np.array([zmp.polygon_distance(p, poly) for p, poly in zip(p_zmp, polys)])
        distances[key] = d
        finite = np.isfinite(d)
        worst = int(np.flatnonzero(finite)[np.argmax(d[finite])]) if finite.any() else None
        numbers[f"zmp_{key}"] = {
            "max_signed_distance_m": float(d[worst]) if worst is not None else None,
            "outside_knots": int(np.sum(d[finite] > 1e-9)),
            "worst_knot": worst, "worst_t_s": float(t[worst]) if worst is not None else None}
    out["zmp_distance"] = distances
    numbers["zmp_x"] = sidecar.extrema(p_zmp[:, 0])
    numbers["zmp_y"] = sidecar.extrema(p_zmp[:, 1])
    com = np.asarray(arrays["com"], float)
    numbers["com_y"] = sidecar.extrema(com[:, 1])
    numbers["zmp_com_offset_max_m"] = float(np.nanmax(np.linalg.norm(p_zmp - com[:n, :2],
                                                                      axis=1)))
    out["numbers"] = numbers
    return out


def draw_panel(ax, arrays: dict, walk: dict, sole: dict, fraction: float) -> None:
    length, width = float(sole["length"]), float(sole["width"])
    for f in FEET:
        color = plotting.FOOT_COLORS[f]
        for i, (centre, yaw_rad) in enumerate(walk["footsteps"][f]):
            plotting.sole_rectangle(ax, centre, length, width, yaw=yaw_rad, edgecolor=color,
                                    label=f"{f} sole" if i == 0 else None)
            if fraction < 1.0:
                plotting.sole_rectangle(ax, centre, fraction * length, fraction * width,
                                        yaw=yaw_rad, edgecolor=color, linestyle="--",
                                        linewidth=0.7,
                                        label=f"CoP region ({fraction:.0%})"
                                        if (i == 0 and f == "left") else None)
        cop = walk["feet"][f]
        ax.plot(cop[:, 0], cop[:, 1], linestyle="none", marker="o" if f == "left" else "s",
                markersize=1.8, color=color, alpha=0.7, label=f"CoP {f}")
    com = np.asarray(arrays["com"], float)
    ax.plot(com[:, 0], com[:, 1], color="k", label="CoM")
    ax.plot(*com[0, :2], "k^", markersize=4)
    p = walk["zmp"]
    ax.plot(p[:, 0], p[:, 1], color=ZMP_COLOR, linewidth=0.9, marker=".", markersize=2,
            label="ZMP")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def zmp_text(distance: dict) -> str:
    """'ZMP inside the support polygon (margin >= 31.4 mm)' or 'ZMP up to 2.1 mm outside ...'."""
    d = distance["max_signed_distance_m"]
    if d is None:
        return "no ZMP (no contact force)"
    if d <= 1e-9:
        return f"ZMP inside the support polygon (margin >= {-d * 1e3:.1f} mm)"
    return f"ZMP up to {d * 1e3:.1f} mm outside the support polygon"


def warning(meta: dict, width: int = 55) -> str:
    """The title line(s) of a plan that did not converge / achieve its task, wrapped."""
    return sidecar.plan_warning_wrapped(meta, width)


def cop_compare_figure(runs: list) -> tuple:
    """(figure, sidecar numbers) of runs [(label, arrays, meta, sole, fraction, rotations)]."""
    walks, lo, hi = [], np.full(2, np.inf), np.full(2, -np.inf)
    for label, arrays, meta, sole, fraction, rotations in runs:
        walk = walk_stability(arrays, sole, fraction, rotations)
        corners = [zmp.sole_corners(c, sole["length"], sole["width"], y)
                   for f in FEET for c, y in walk["footsteps"][f]]
        points = np.concatenate(corners + [np.asarray(arrays["com"], float)[:, :2]])
        lo, hi = np.minimum(lo, points.min(axis=0)), np.maximum(hi, points.max(axis=0))
        walks.append(walk)
    pad = 0.03
    lo, hi = lo - pad, hi + pad
    # figure height from the panels' (equal-aspect) data box, the title lines and the legend
    width = plotting.TEXT_WIDTH_IN * 1.2
    panel_w = (width - 0.6) / len(runs) - 0.15
    lines = max(warning(r[2]).count("\n") for r in runs) + 2
    height = panel_w * (hi[1] - lo[1]) / (hi[0] - lo[0]) + 0.14 * lines + 1.0
    fig, axes = plt.subplots(1, len(runs), squeeze=False, sharex=True, sharey=True,
                             figsize=(width, height))
    numbers = {"figure": "cop_compare", "experiments": {}}
    for ax, walk, (label, arrays, meta, sole, fraction, _) in zip(axes[0], walks, runs):
        draw_panel(ax, arrays, walk, sole, fraction)
        ax.set_title(f"{label}: {meta.get('experiment', '')}, CoP region {fraction:.0%} of the "
                     f"sole\n{zmp_text(walk['numbers']['zmp_support_polygon'])}"
                     + warning(meta))
        numbers["experiments"][label] = {"experiment": meta.get("experiment"),
                                         "plan": sidecar.plan_info(meta),
                                         "cop_fraction": fraction, "sole": sole,
                                         **walk["numbers"]}
    for ax in axes[0]:
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal", adjustable="box")
    for ax in axes[0][1:]:
        ax.set_ylabel("")
    handles, labels = axes[0, -1].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), frameon=False,
               markerscale=2.5)
    meta0 = runs[0][2]
    fig.suptitle(f"{plotting.run_label(meta0).rsplit(' ', 1)[0]}: CoP and ZMP of the dynamic "
                 f"walk, top view ({meta0.get('solver', '')}); impulse knots not shown")
    return fig, numbers


def main(smk) -> None:
    # imported here: the robot is loaded only for the sole rotations
    from wbto.config import load_config
    from wbto.robots import load_robot

    with logged(log_of(smk)):
        robot_cfg = load_config(smk.input.robot, "robot")
        robots, runs = {}, []
        plotting.use_style()
        for label, npz, js, fraction in zip(smk.params.labels, smk.input.npz, smk.input.json,
                                            smk.params.cop_fractions):
            arrays, meta = load_solution(npz, js)
            reduction = meta["robot"]["reduction"]
            if reduction not in robots:
                robots[reduction] = load_robot(robot_cfg, reduction)
            rotations = zmp.sole_rotations(robots[reduction], arrays["xs"])
            runs.append((label, arrays, meta, dict(smk.params.sole), float(fraction), rotations))
        fig, numbers = cop_compare_figure(runs)
        plotting.save(fig, smk.output.pdf, dpi=smk.params.dpi)
        sidecar.write(smk.output.json, numbers)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821 (injected by Snakemake)
