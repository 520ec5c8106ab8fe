rule check_physics:
    """Recompute one solution's Newton-Euler equations with MuJoCo (fails above 0.1 % m g)."""
    input:
        npz="data/solutions/{robot}/{experiment}/{solver}.npz",
        json="data/solutions/{robot}/{experiment}/{solver}.json",
        robot=cfg_path("robots", "{robot}"),
        simulation=f"{CONFIGS}/simulation.yaml",
        code=CODE_SIMULATE,
    output:
        json="data/checks/{robot}/{experiment}/{solver}.json",
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/check_physics/{robot}/{experiment}/{solver}.log",
    benchmark:
        "logs/benchmarks/check_physics/{robot}/{experiment}/{solver}.tsv"
    resources:  # SLURM; sized in workflow/profiles/slurm/config.yaml
        runtime=10,  # min (largest run: 4 s)
        mem_mb=1000,  # MB (peak RSS: 195 MB)
    threads: 1
    script:
        "../scripts/check_physics.py"
