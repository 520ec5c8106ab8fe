# MP4 videos of the MuJoCo validations (wbto.simulation.video, docs/validation.md "Videos"):
# the simulated robot, the plan as a ghost and the floor forces, side view | tracking view.
# Rendered from the saved validation npz/json (never re-simulated) by MuJoCo's offscreen
# renderer on EGL; settings in configs/video.yaml. Not part of `all`: `make videos`.

# the settings of the configs folder, else the project's (a configs folder of a test or a
# profile that has no video.yaml)
VIDEO_CONFIG = (
    f"{CONFIGS}/video.yaml" if os.path.exists(f"{CONFIGS}/video.yaml") else "configs/video.yaml"
)


rule video:
    """One validation as an MP4 (H.264, reproducible bytes); fails without a GL context."""
    input:
        npz="data/validation/{robot}/{experiment}/{solver}/{controller}.npz",
        json="data/validation/{robot}/{experiment}/{solver}/{controller}.json",
        solution="data/solutions/{robot}/{experiment}/{solver}.json",
        robot=cfg_path("robots", "{robot}"),
        simulation=f"{CONFIGS}/simulation.yaml",
        video=VIDEO_CONFIG,
        code=["workflow/scripts/video.py", CODE_SIMULATE, CODE_RENDER],
    output:
        mp4="videos/{robot}/{experiment}/{solver}/{controller}.mp4",
    params:
        # the render time is kept out of the video (byte-identical rebuilds)
        timing="logs/timings/video/{robot}/{experiment}/{solver}/{controller}.json",
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/videos/{robot}/{experiment}/{solver}/{controller}.log",
    benchmark:
        "logs/benchmarks/videos/{robot}/{experiment}/{solver}/{controller}.tsv"
    resources:  # SLURM; sized in workflow/profiles/slurm/config.yaml
        runtime=60,  # min (largest run: about 25 min, a balancing video)
        mem_mb=2000,  # MB (peak RSS: EGL as fig_snapshots)
    threads: 1
    script:
        "../scripts/video.py"


localrules:
    videos,


rule videos:
    """Every validation of chapter 6 as a video: robot x experiment x controller on the
    solutions of `validation_solver` (the runs `chapter6` simulates)."""
    input:
        expand(
            "videos/{robot}/{experiment}/{solver}/{controller}.mp4",
            robot=ROBOTS,
            experiment=EXPERIMENTS,
            solver=VALIDATION_SOLVER,
            controller=CONTROLLERS,
        ),
