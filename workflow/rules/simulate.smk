rule simulate:
    """Track one solution in MuJoCo with one controller."""
    input:
        npz="data/solutions/{robot}/{experiment}/{solver}.npz",
        json="data/solutions/{robot}/{experiment}/{solver}.json",
        robot=cfg_path("robots", "{robot}"),
        controller=cfg_path("controllers", "{controller}"),
        simulation=f"{CONFIGS}/simulation.yaml",
        code=CODE_SIMULATE,
    output:
        npz="data/validation/{robot}/{experiment}/{solver}/{controller}.npz",
        json="data/validation/{robot}/{experiment}/{solver}/{controller}.json",
    params:
        # run times are kept out of the results (byte-identical rebuilds): docs/data-format.md
        timing="logs/timings/simulate/{robot}/{experiment}/{solver}/{controller}.json",
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/simulate/{robot}/{experiment}/{solver}/{controller}.log",
    benchmark:
        "logs/benchmarks/simulate/{robot}/{experiment}/{solver}/{controller}.tsv"
    resources:  # SLURM; sized in workflow/profiles/slurm/config.yaml
        runtime=10,  # min (largest run: about 25 s, the balancing)
        mem_mb=1500,  # MB (peak RSS: 476 MB)
    threads: 1
    script:
        "../scripts/simulate.py"


rule push_study:
    """Chapter 6: the largest push one controller survives on one plan (bisection, config.yaml
    push_study; wbto.pipeline.push)."""
    input:
        npz="data/solutions/{robot}/{experiment}/{solver}.npz",
        json="data/solutions/{robot}/{experiment}/{solver}.json",
        robot=cfg_path("robots", "{robot}"),
        controller=cfg_path("controllers", "{controller}"),
        simulation=f"{CONFIGS}/simulation.yaml",
        code=[CODE_SIMULATE, "src/wbto/pipeline/push.py"],
    output:
        json="data/pushes/{robot}/{experiment}/{solver}/{controller}.json",
    params:
        study=PUSH_STUDY,
        timing="logs/timings/push_study/{robot}/{experiment}/{solver}/{controller}.json",
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/push_study/{robot}/{experiment}/{solver}/{controller}.log",
    benchmark:
        "logs/benchmarks/push_study/{robot}/{experiment}/{solver}/{controller}.tsv"
    resources:  # SLURM; sized in workflow/profiles/slurm/config.yaml
        runtime=15,  # min (largest run: 6 min, wbc on the balancing)
        mem_mb=1500,  # MB (peak RSS: 414 MB)
    threads: 1
    script:
        "../scripts/push_study.py"
