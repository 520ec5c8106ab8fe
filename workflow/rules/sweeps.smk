# Chapter 5 system-limit study: the feasibility boundary of each swept jump (docs/sweeps.md).
# Between the largest feasible and the smallest infeasible grid value (mode constrained, every
# limit hard), bisect to config.yaml `sweep_boundary.tolerance`; each midpoint is solved in mode
# constrained from the last feasible plan (continuation, wbto.pipeline.continuation).


rule sweep_boundary:
    """The largest feasible height / length of one robot's swept jump: the verdicts of the
    grid's constrained solutions, the bisection solves, the interval (no run times)."""
    wildcard_constraints:
        experiment="|".join(SWEEP_BOUNDARY_EXPERIMENTS) or "no_boundary_experiment",
    input:
        solutions=lambda w: sweep_chain(w.robot, w.experiment, "constrained", "json"),
        arrays=lambda w: sweep_chain(w.robot, w.experiment, "constrained", "npz"),
        problems=lambda w: sweep_chain_problems(w.robot, w.experiment),
        # the plan of the point the sweep starts from (its `origin`; none without one)
        origin_npz=lambda w: sweep_origin(w.robot, w.experiment, "npz"),
        origin_json=lambda w: sweep_origin(w.robot, w.experiment, "json"),
        origin_problem=lambda w: sweep_origin(w.robot, w.experiment, "problem"),
        robot=cfg_path("robots", "{robot}"),
        experiment=cfg_path("experiments", "{experiment}"),
        bases=lambda w: experiment_bases(w.experiment),
        solver=cfg_path("solvers", "constrained"),
        penalty=cfg_path("solvers", "penalty"),
        code=[CODE_SOLVE, CODE_BOUNDARY, "workflow/scripts/boundary.py"],
    output:
        json="data/sweeps/{robot}/{experiment}_boundary.json",
        # the problem and constrained solution of every bisection midpoint
        solves=directory("data/sweeps/{robot}/{experiment}_boundary"),
    params:
        spec=lambda w: sweep_spec(w.experiment),
        # (m) width of the final interval: `tolerances` of the experiment, else `tolerance`
        tolerance=lambda w: (SWEEP_BOUNDARY.get("tolerances") or {}).get(
            w.experiment, SWEEP_BOUNDARY.get("tolerance", 0.01)),
        max_solves=SWEEP_BOUNDARY.get("max_solves", 10),  # boundary solves at most
        method=SWEEP_BOUNDARY.get("method", "march"),  # march | bisect
        violation_tolerance=1.0e-6,  # within every limit: violation <= this (as the hard table)
        # run times stay out of the boundary JSON (byte-identical rebuilds)
        timing="logs/timings/sweeps/{robot}/{experiment}_boundary.json",
        timing_dir="logs/timings/sweeps/{robot}/{experiment}_boundary",
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/sweeps/{robot}/{experiment}_boundary.log",
    benchmark:
        "logs/benchmarks/sweeps/{robot}/{experiment}_boundary.tsv"
    resources:  # SLURM; sized in workflow/profiles/slurm/config.yaml
        runtime=240,  # min (largest run: 4 bisection solves x 25 min)
        mem_mb=3000,  # MB (peak RSS: as solve)
    threads: 1
    priority: 10  # as the solves (workflow/rules/solve.smk)
    script:
        "../scripts/boundary.py"
