rule generate:
    """Build the problem description of one robot x experiment."""
    input:
        robot=cfg_path("robots", "{robot}"),
        experiment=cfg_path("experiments", "{experiment}"),
        code=CODE_GENERATE,
    output:
        json="data/problems/{robot}/{experiment}.json",
    params:
        project_cfg=PROJECT_CFG,
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/generate/{robot}/{experiment}.log",
    benchmark:
        "logs/benchmarks/generate/{robot}/{experiment}.tsv"
    script:
        "../scripts/generate.py"
