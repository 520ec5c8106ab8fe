"""Figure (chapters 4, 5): motion snapshots, rendered frames of the robot along a plan.

``frames`` knots evenly spaced over the motion (the touchdown knot replacing the nearest one),
rendered offscreen by MuJoCo (EGL) with one fixed side camera that frames the robot in every
frame (wbto.simulation.render), side by side with their time. The sidecar holds the knot, time,
phase and base (x, y, z) of each frame, the camera and whether the frames were rendered.
Obstacle boxes of the solution JSON (``scene.boxes``) are drawn and framed by the camera (and
listed in the sidecar, ``boxes``).
Without a GL context the figure says so in one line of text, the sidecar has
``"rendered": false`` and the reason goes to the log and the terminal: the pipeline goes on.
Reads the solution npz/json and the robot and simulation configs only.
"""
import sys
import textwrap

import matplotlib.pyplot as plt

from wbto.analysis import plotting, sidecar
from wbto.analysis.io import load_npz, log_of, logged
from wbto.simulation import render
from wbto.simulation.mjcf import scene_boxes


def frame_phase(arrays: dict, knot: int) -> str:
    """'touchdown' (impulse knot), 'flight' (no foot in contact) or 'contact'."""
    kinds = arrays.get("knot_kind")
    if kinds is not None and knot < len(kinds) and str(kinds[knot]) == "impulse":
        return "touchdown"
    left, right = arrays.get("in_contact_left"), arrays.get("in_contact_right")
    if left is None or right is None or len(left) == 0:
        return "contact"
    k = min(knot, len(left) - 1)
    return "contact" if (bool(left[k]) or bool(right[k])) else "flight"


def compose(images, labels, title: str, reason: str | None = None):
    """The strip: one image per frame side by side with its label below, or (``images`` None)
    one line of text saying why there are no frames."""
    if images is None:
        fig = plt.figure(figsize=(plotting.TEXT_WIDTH_IN, 1.2))
        fig.suptitle(title)
        text = "Motion snapshots not rendered: " + (reason or "rendering unavailable")
        fig.text(0.5, 0.4, "\n".join(textwrap.wrap(text, 110)), ha="center", va="center",
                 fontsize=7)
        return fig
    n = len(images)
    height, width = images[0].shape[:2]
    frame_w = plotting.TEXT_WIDTH_IN / n
    fig, axes = plt.subplots(1, n, squeeze=False,
                             figsize=(plotting.TEXT_WIDTH_IN, frame_w * height / width + 0.75))
    for ax, image, label in zip(axes[0], images, labels):
        ax.imshow(image, interpolation="none")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.grid(False)
        ax.set_xlabel(label)
        for spine in ax.spines.values():
            spine.set_edgecolor("0.6")
            spine.set_linewidth(0.5)
    fig.get_layout_engine().set(w_pad=0.01, wspace=0.0)
    fig.suptitle(title)
    return fig


def snapshot_figure(robot, arrays: dict, meta: dict, sim_cfg: dict, frames: int = 6,
                    height: int = 480, width=None, render_plan=render.render_plan) -> tuple:
    """(figure, sidecar numbers) of a plan; ``render_plan`` is :func:`render.render_plan`
    (replaceable in tests). A :class:`render.RenderUnavailable` gives the text-only figure."""
    reason = None
    boxes = scene_boxes(meta)
    scene = {"boxes": boxes} if boxes else {}  # no obstacles: the call of before
    try:
        shots = render_plan(robot, arrays, frames, height, width, sim_cfg, **scene)
    except render.RenderUnavailable as exc:
        reason = str(exc)
        print(f"wbto: {reason}", file=sys.stderr, flush=True)
        if sys.stderr is not sys.__stderr__:  # the log: say it on the terminal too
            print(f"wbto: {reason}", file=sys.__stderr__, flush=True)
        shots = render_plan(robot, arrays, frames, height, width, sim_cfg, render=False,
                            **scene)
    else:
        print(f"[snapshots] {len(shots.knots)} frames of {shots.camera.width}x"
              f"{shots.camera.height} px, {shots.seconds_per_frame:.2f} s per frame",
              file=sys.stderr)
    phases = [frame_phase(arrays, k) for k in shots.knots]
    labels = [f"t = {t:.2f} s" + (f"\n{p}" if p != "contact" else "\n")
              for t, p in zip(shots.times, phases)]
    title = (f"{plotting.run_label(meta)}: motion snapshots ({meta.get('solver', '')}), "
             "fixed side camera" + sidecar.plan_warning(meta))
    fig = compose(shots.images, labels, title, reason)
    numbers = {
        "figure": "snapshots", "plan": sidecar.plan_info(meta), "rendered": reason is None,
        "camera": shots.camera.as_dict(),
        "frames": [{"knot": int(k), "t_s": float(t), "phase": p,
                    "base_xyz_m": [float(x) for x in b]}
                   for k, t, p, b in zip(shots.knots, shots.times, phases, shots.base)]}
    if boxes:
        numbers["boxes"] = boxes
    return fig, numbers


def main(smk) -> None:
    # imported here: the pipeline stage helpers load the robot like the simulate stage does
    from wbto.pipeline.simulate import plan_inputs

    with logged(log_of(smk)):
        meta, _, robot, sim_cfg, _ = plan_inputs(smk.input.json, smk.input.robot,
                                                 smk.input.simulation)
        arrays = load_npz(smk.input.npz)
        plotting.use_style()
        fig, numbers = snapshot_figure(robot, arrays, meta, sim_cfg, int(smk.params.frames),
                                       int(smk.params.height), smk.params.width)
        plotting.save(fig, smk.output.pdf, dpi=smk.params.dpi)
        sidecar.write(smk.output.json, numbers)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821 (injected by Snakemake)
