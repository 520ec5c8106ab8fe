rule generate:
    """Build the problem description of one robot x experiment."""
    wildcard_constraints:
        experiment=EXPERIMENT_ID,
    input:
        robot=cfg_path("robots", "{robot}"),
        experiment=cfg_path("experiments", "{experiment}"),
        bases=lambda w: experiment_bases(w.experiment),
        code=CODE_GENERATE,
    output:
        json="data/problems/{robot}/{experiment}.json",
    params:
        project_cfg=PROJECT_CFG,
        point=None,
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/generate/{robot}/{experiment}.log",
    benchmark:
        "logs/benchmarks/generate/{robot}/{experiment}.tsv"
    resources:  # SLURM; sized in workflow/profiles/slurm/config.yaml
        runtime=5,  # min (largest run: 2 s)
        mem_mb=1000,  # MB (peak RSS: 157 MB)
    script:
        "../scripts/generate.py"


rule generate_point:
    """Build the problem description of one robot x sweep point (config.yaml `sweeps`): the
    experiment's config with the swept key set to the point's value."""
    wildcard_constraints:
        experiment=EXPERIMENT_ID,
        leaf="[a-z][a-z0-9_]*",
        value="[-0-9.e+]+",
    input:
        robot=cfg_path("robots", "{robot}"),
        experiment=cfg_path("experiments", "{experiment}"),
        bases=lambda w: experiment_bases(w.experiment),
        code=CODE_GENERATE,
    output:
        json="data/problems/{robot}/{experiment}@{leaf}={value}.json",
    params:
        project_cfg=PROJECT_CFG,
        point=lambda w: sweep_point(f"{w.experiment}@{w.leaf}={w.value}"),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/generate/{robot}/{experiment}@{leaf}={value}.log",
    benchmark:
        "logs/benchmarks/generate/{robot}/{experiment}@{leaf}={value}.tsv"
    resources:  # SLURM; sized in workflow/profiles/slurm/config.yaml
        runtime=5,  # min (largest run: as generate)
        mem_mb=1000,  # MB (peak RSS: as generate)
    script:
        "../scripts/generate.py"
