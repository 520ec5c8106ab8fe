rule solve:
    """Solve one problem with one solver mode (penalty or constrained)."""
    input:
        problem="data/problems/{robot}/{experiment}.json",
        solver=cfg_path("solvers", "{solver}"),
        warm_start=cfg_path("solvers", "penalty"),  # mode constrained starts from it
        code=CODE_SOLVE,
    output:
        npz="data/solutions/{robot}/{experiment}/{solver}.npz",
        json="data/solutions/{robot}/{experiment}/{solver}.json",
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/solve/{robot}/{experiment}/{solver}.log",
    benchmark:
        "logs/benchmarks/solve/{robot}/{experiment}/{solver}.tsv"
    threads: 1
    script:
        "../scripts/solve.py"
