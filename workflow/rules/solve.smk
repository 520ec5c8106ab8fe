rule solve:
    """Solve one problem with one solver mode (penalty or constrained)."""
    input:
        problem="data/problems/{robot}/{experiment}.json",
        solver=cfg_path("solvers", "{solver}"),
        warm_start=cfg_path("solvers", "penalty"),  # mode constrained starts from it
        # mode constrained: the saved penalty solution of the same problem is its warm start
        warm_npz=lambda w: warm_start_of(w, "npz"),
        warm_json=lambda w: warm_start_of(w, "json"),
        # a sweep point in mode constrained: the smaller points' constrained solutions and
        # their problems, nearest first (continuation; common.smk sweep_neighbours)
        neighbour_npz=lambda w: sweep_neighbours(w, "npz"),
        neighbour_json=lambda w: sweep_neighbours(w, "json"),
        neighbour_problem=lambda w: sweep_neighbours(w, "problem"),
        # a point of a sweep with `experiment_start` (the obstacle sequence) in mode
        # constrained: the constrained plan and problem of its experiment itself, its first start
        experiment_npz=lambda w: sweep_experiment_start(w, "npz"),
        experiment_json=lambda w: sweep_experiment_start(w, "json"),
        experiment_problem=lambda w: sweep_experiment_start(w, "problem"),
        code=CODE_SOLVE,
    output:
        npz="data/solutions/{robot}/{experiment}/{solver}.npz",
        json="data/solutions/{robot}/{experiment}/{solver}.json",
    params:
        # run times are kept out of the results (byte-identical rebuilds): docs/data-format.md
        timing="logs/timings/solve/{robot}/{experiment}/{solver}.json",
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/solve/{robot}/{experiment}/{solver}.log",
    benchmark:
        "logs/benchmarks/solve/{robot}/{experiment}/{solver}.tsv"
    resources:  # SLURM; sized in workflow/profiles/slurm/config.yaml
        runtime=90,  # min (largest run: 2284 s, a constrained sweep point)
        mem_mb=8000,  # MB (peak RSS: 4000 MB, balance_one_leg constrained)
    threads: 1
    # the solves before the simulations and figures: the sweeps' continuation chains and
    # their boundaries are the longest path of `make chapter5` (measured 2026-12-25: with no
    # priority the greedy scheduler ran RH5's chain and the figures first, and Talos's grid only
    # started after 30 of 47 minutes)
    priority: 10
    script:
        "../scripts/solve.py"
