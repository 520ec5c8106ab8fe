"""Snakemake entry: MP4 of one MuJoCo validation -> videos/{robot}/{experiment}/{solver}/
{controller}.mp4 (wbto.simulation.video; settings: configs/video.yaml).

Reads the saved validation npz/json, the solution JSON (robot reduction, obstacle boxes) and
the robot and simulation configs; never simulates. Progress goes to stderr (the log), the
render time to the timing file (``params.timing``, not to the video: byte-identical rebuilds).
Without a GL context the job fails with the one-line reason (in the log and on the terminal):
unlike a snapshot figure, a video that cannot be rendered is an error.
"""
import sys

from wbto.analysis.io import load_json, load_npz, log_of, logged
from wbto.config import load_config
from wbto.pipeline.io import portable_path, write_timing
from wbto.simulation import render, video
from wbto.simulation.mjcf import scene_boxes


def main(smk, render_video=video.render_video) -> dict:
    """Render the job's video; returns the statistics of :func:`video.render_video`
    (``render_video`` is replaceable in tests). Without GL: the one-line reason on stderr
    (the log, then the terminal) and ``SystemExit(1)``."""
    # imported here: the pipeline stage helpers load the robot like the simulate stage does
    from wbto.pipeline.simulate import plan_inputs

    failure = None
    with logged(log_of(smk)):
        meta, _, robot, sim_cfg, _ = plan_inputs(smk.input.solution, smk.input.robot,
                                                 smk.input.simulation)
        settings = load_config(smk.input.video, "video")
        info = load_json(smk.input.json)
        try:
            stats = render_video(robot, load_npz(smk.input.npz), settings, smk.output.mp4,
                                 sim_cfg=sim_cfg, boxes=scene_boxes(meta),
                                 title=video.title_of(info))
        except render.RenderUnavailable as exc:
            failure = f"wbto: {exc}"
            print(failure, file=sys.stderr, flush=True)
        else:
            write_timing(smk.params.timing, {"output": portable_path(smk.output.mp4), **stats})
    if failure is not None:
        if log_of(smk) is not None:  # the line above went to the log: say it on the terminal
            print(failure, file=sys.stderr, flush=True)
        raise SystemExit(1)
    return stats


if "snakemake" in globals():
    main(snakemake)  # noqa: F821 (injected by Snakemake)
