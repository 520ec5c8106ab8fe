# Generated LaTeX tables, included by the thesis from thesis/generated/. Each table also writes
# its cells as `{name}.csv` (checked against tests/expected/ by `make check`). The tables hold no
# run times, so a rebuild writes the same bytes (solve times: logs/timings/solve/).


# input `code`: the rule's script and the analysis library's stamp (CODE_ANALYSIS, common.smk)


rule table_contact_stability:
    """Chapter 3: sole, CoP rectangle and friction of each robot."""
    input:
        robots=expand(cfg_path("robots", "{robot}"), robot=ROBOTS),
        code=["workflow/scripts/tables/contact_stability_table.py", CODE_ANALYSIS],
    output:
        tex="thesis/generated/chapter3/contact_stability_table.tex",
        csv="thesis/generated/chapter3/contact_stability_table.csv",
    params:
        robots=ROBOTS,
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter3/contact_stability_table.log",
    benchmark:
        "logs/benchmarks/tables/chapter3/contact_stability_table.tsv"
    script:
        "../scripts/tables/contact_stability_table.py"


rule table_modes:
    """Chapter 3: penalty vs constrained per motion and robot (iterations, cost, violations)."""
    input:
        solutions=expand(
            "data/solutions/{robot}/{experiment}/{solver}.json",
            robot=ROBOTS,
            experiment=MODES_EXPERIMENTS,
            solver=SOLVERS,
        ),
        code=["workflow/scripts/tables/modes_table.py", CODE_ANALYSIS],
    output:
        tex="thesis/generated/chapter3/modes_table.tex",
        csv="thesis/generated/chapter3/modes_table.csv",
    params:
        robots=ROBOTS,
        experiments=MODES_EXPERIMENTS,
        solvers=SOLVERS,
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter3/modes_table.log",
    benchmark:
        "logs/benchmarks/tables/chapter3/modes_table.tsv"
    script:
        "../scripts/tables/modes_table.py"


rule table_jump:
    """Chapter 5: jump characteristics, constraint set and solve statistics per robot/solver."""
    input:
        experiment=cfg_path("experiments", "{experiment}"),
        bases=lambda w: experiment_bases(w.experiment),
        problems=expand("data/problems/{robot}/{{experiment}}.json", robot=ROBOTS),
        solutions=expand(
            "data/solutions/{robot}/{{experiment}}/{solver}.json", robot=ROBOTS, solver=SOLVERS
        ),
        checks=expand(
            "data/checks/{robot}/{{experiment}}/{solver}.json", robot=ROBOTS, solver=SOLVERS
        ),
        code=["workflow/scripts/tables/jump_table.py", CODE_ANALYSIS],
    output:
        tex="thesis/generated/chapter5/{experiment}_table.tex",
        csv="thesis/generated/chapter5/{experiment}_table.csv",
    params:
        robots=ROBOTS,
        solvers=SOLVERS,
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter5/{experiment}_table.log",
    benchmark:
        "logs/benchmarks/tables/chapter5/{experiment}_table.tsv"
    script:
        "../scripts/tables/jump_table.py"


rule table_validation:
    """Chapter 6: joint RMSE, maximum base deviation and upright flag per controller."""
    input:
        validations=expand(
            "data/validation/{robot}/{experiment}/{solver}/{controller}.json",
            robot=ROBOTS,
            experiment=EXPERIMENTS,
            solver=VALIDATION_SOLVER,
            controller=CONTROLLERS,
        ),
        code=["workflow/scripts/tables/validation_table.py", CODE_ANALYSIS],
    output:
        tex="thesis/generated/chapter6/validation_table.tex",
        csv="thesis/generated/chapter6/validation_table.csv",
    params:
        robots=ROBOTS,
        experiments=EXPERIMENTS,
        solver=VALIDATION_SOLVER,
        controllers=CONTROLLERS,
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter6/validation_table.log",
    benchmark:
        "logs/benchmarks/tables/chapter6/validation_table.tsv"
    script:
        "../scripts/tables/validation_table.py"


rule table_formulations:
    """Chapter 6: the thesis's and the executable formulation of each motion side by side
    (FORMULATION_PAIRS, common.smk): flat-foot executability of the plan, upright or the fall
    time, joint RMSE, base drift and largest survived push in the hold, per controller. A chapter
    target only when a pair is built; without one the table says so."""
    input:
        solutions=expand(
            "data/solutions/{robot}/{experiment}/{solver}.json",
            robot=ROBOTS,
            experiment=FORMULATION_EXPERIMENTS,
            solver=VALIDATION_SOLVER,
        ),
        validations=expand(
            "data/validation/{robot}/{experiment}/{solver}/{controller}.json",
            robot=ROBOTS,
            experiment=FORMULATION_EXPERIMENTS,
            solver=VALIDATION_SOLVER,
            controller=CONTROLLERS,
        ),
        pushes=expand(
            "data/pushes/{robot}/{experiment}/{solver}/{controller}.json",
            robot=ROBOTS,
            experiment=FORMULATION_EXPERIMENTS,
            solver=VALIDATION_SOLVER,
            controller=PUSH_CONTROLLERS,
        ),
        code=["workflow/scripts/tables/formulations_table.py", CODE_ANALYSIS],
    output:
        tex="thesis/generated/chapter6/formulations_table.tex",
        csv="thesis/generated/chapter6/formulations_table.csv",
    params:
        robots=ROBOTS,
        pairs=[list(pair) for pair in FORMULATION_PAIRS],
        solver=VALIDATION_SOLVER,
        controllers=CONTROLLERS,
        push_controllers=PUSH_CONTROLLERS,
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter6/formulations_table.log",
    benchmark:
        "logs/benchmarks/tables/chapter6/formulations_table.tsv"
    script:
        "../scripts/tables/formulations_table.py"


rule table_executability:
    """Chapter 6: can flat rigid soles execute each plan (sink, slip, CoP, yaw, joint range)?"""
    input:
        solutions=expand(
            "data/solutions/{robot}/{experiment}/{solver}.json",
            robot=ROBOTS,
            experiment=EXPERIMENTS,
            solver=SOLVERS,
        ),
        code=["workflow/scripts/tables/executability_table.py", CODE_ANALYSIS],
    output:
        tex="thesis/generated/chapter6/executability_table.tex",
        csv="thesis/generated/chapter6/executability_table.csv",
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter6/executability_table.log",
    benchmark:
        "logs/benchmarks/tables/chapter6/executability_table.tsv"
    script:
        "../scripts/tables/executability_table.py"


rule macros_chapter6:
    """Chapter 6: the validation numbers the thesis text quotes, as LaTeX macros (from the
    validation and push-study JSONs)."""
    input:
        validations=expand(
            "data/validation/{robot}/{experiment}/{solver}/{controller}.json",
            robot=ROBOTS,
            experiment=EXPERIMENTS,
            solver=VALIDATION_SOLVER,
            controller=CONTROLLERS,
        ),
        pushes=expand(
            "data/pushes/{robot}/{experiment}/{solver}/{controller}.json",
            robot=ROBOTS,
            experiment=EXPERIMENTS,
            solver=VALIDATION_SOLVER,
            controller=PUSH_CONTROLLERS,
        ),
        code=["workflow/scripts/tables/chapter6_macros.py", CODE_ANALYSIS],
    output:
        tex="thesis/generated/chapter6/macros.tex",
        csv="thesis/generated/chapter6/macros.csv",
    params:
        controllers=CONTROLLERS,
        # the (executable, thesis) pairs (common.smk): upright runs per formulation
        pairs=[list(pair) for pair in FORMULATION_PAIRS],
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter6/macros.log",
    benchmark:
        "logs/benchmarks/tables/chapter6/macros.tsv"
    script:
        "../scripts/tables/chapter6_macros.py"


# the thesis's limit rule: a torque within LIMIT_AT_FRACTION of its limit for longer than
# LIMIT_RESERVE_MS (ms, contiguous) is "satisfied with reserve concerns" (table_limits; the
# chapter-5 text quotes both through macros_chapter5)
LIMIT_RESERVE_MS = 50.0
LIMIT_AT_FRACTION = 0.99


rule macros_chapter5:
    """Chapter 5: the jump numbers the thesis text quotes, as LaTeX macros (from the data)."""
    input:
        solutions=expand(
            "data/solutions/{robot}/{experiment}/{solver}.json",
            robot=ROBOTS,
            experiment=[e for e in experiments_of(5) if CFG["experiments"][e]["motion"] == "jump"],
            solver=SOLVERS,
        ),
        checks=expand(
            "data/checks/{robot}/{experiment}/{solver}.json",
            robot=ROBOTS,
            experiment=[e for e in experiments_of(5) if CFG["experiments"][e]["motion"] == "jump"],
            solver=SOLVERS,
        ),
        problems=expand(
            "data/problems/{robot}/{experiment}.json",
            robot=ROBOTS,
            experiment=[e for e in experiments_of(5) if CFG["experiments"][e]["motion"] == "jump"],
        ),
        # the limit study's plans (config `sweeps`, every mode of `sweep_solvers`), quoted by
        # the text's "System limits" section
        sweep=lambda w: [p for s in SWEEP_SOLVERS for p in sweep_solutions(s)],
        # the feasibility boundaries (mode constrained in the sweep: workflow/rules/sweeps.smk)
        boundaries=expand(
            "data/sweeps/{robot}/{experiment}_boundary.json",
            robot=ROBOTS if "constrained" in SWEEP_SOLVERS else [],
            experiment=SWEEP_BOUNDARY_EXPERIMENTS,
        ),
        code=["workflow/scripts/tables/chapter5_macros.py", CODE_ANALYSIS],
    output:
        tex="thesis/generated/chapter5/macros.tex",
        csv="thesis/generated/chapter5/macros.csv",
    params:
        robots=ROBOTS,
        experiments=[e for e in experiments_of(5) if CFG["experiments"][e]["motion"] == "jump"],
        solvers=SOLVERS,
        reserve_ms=LIMIT_RESERVE_MS,
        at_limit_fraction=LIMIT_AT_FRACTION,
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter5/macros.log",
    benchmark:
        "logs/benchmarks/tables/chapter5/macros.tsv"
    script:
        "../scripts/tables/chapter5_macros.py"


# Chapter 4: the walks (experiments of chapter 4 with motion walk)
WALKS = [e for e in experiments_of(4) if CFG["experiments"][e]["motion"] == "walk"]


rule table_gait:
    """Chapter 4: gait characteristics per walk, robot and solver (from the solution JSONs)."""
    input:
        solutions=expand(
            "data/solutions/{robot}/{experiment}/{solver}.json",
            robot=ROBOTS,
            experiment=WALKS,
            solver=SOLVERS,
        ),
        code=["workflow/scripts/tables/gait_table.py", CODE_ANALYSIS],
    output:
        tex="thesis/generated/chapter4/gait_table.tex",
        csv="thesis/generated/chapter4/gait_table.csv",
    params:
        robots=ROBOTS,
        experiments=WALKS,
        solvers=SOLVERS,
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter4/gait_table.log",
    benchmark:
        "logs/benchmarks/tables/chapter4/gait_table.tsv"
    script:
        "../scripts/tables/gait_table.py"


rule table_walk_constraints:
    """Chapter 4: the constraint set of each walk (configs) and the largest violation per kind
    measured in each mode (solution JSONs)."""
    input:
        experiments=[cfg_path("experiments", e) for e in WALKS],
        bases=[b for e in WALKS for b in experiment_bases(e)],
        robots=expand(cfg_path("robots", "{robot}"), robot=ROBOTS),
        solutions=expand(
            "data/solutions/{robot}/{experiment}/{solver}.json",
            robot=ROBOTS,
            experiment=WALKS,
            solver=SOLVERS,
        ),
        code=["workflow/scripts/tables/walk_constraints_table.py", CODE_ANALYSIS],
    output:
        tex="thesis/generated/chapter4/walk_constraints_table.tex",
        csv="thesis/generated/chapter4/walk_constraints_table.csv",
    params:
        robots=ROBOTS,
        experiments=WALKS,
        solvers=SOLVERS,
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter4/walk_constraints_table.log",
    benchmark:
        "logs/benchmarks/tables/chapter4/walk_constraints_table.tsv"
    script:
        "../scripts/tables/walk_constraints_table.py"


rule macros_chapter4:
    """Chapter 4: the walk numbers the thesis text quotes, as LaTeX macros (\\walk...)."""
    input:
        solutions=expand(
            "data/solutions/{robot}/{experiment}/{solver}.json",
            robot=ROBOTS,
            experiment=WALKS,
            solver=SOLVERS,
        ),
        arrays=expand(
            "data/solutions/{robot}/{experiment}/{solver}.npz",
            robot=ROBOTS,
            experiment=WALKS,
            solver=SOLVERS,
        ),
        experiments=[cfg_path("experiments", e) for e in WALKS],
        bases=[b for e in WALKS for b in experiment_bases(e)],
        robots=expand(cfg_path("robots", "{robot}"), robot=ROBOTS),
        code=["workflow/scripts/tables/chapter4_macros.py", CODE_ANALYSIS],
    output:
        tex="thesis/generated/chapter4/macros.tex",
        csv="thesis/generated/chapter4/macros.csv",
    params:
        robots=ROBOTS,
        experiments=WALKS,
        solvers=SOLVERS,
        # Measured once, not a target of the pipeline: the RH5 walk_dynamic config with
        # walk.swing_profile: linear (the thesis's piecewise-linear swing), generated and solved
        # with wbto.pipeline.generate.run / solve.run (penalty, then constrained from it) at
        # commit a4dff99; the quantities as in chapter4_macros.touchdown_impulses (largest
        # horizontal speed of a landing sole over the knot before its touchdown and its downward
        # speed there; tangential / normal impulse of the landing sole at the touchdown with the
        # largest ratio; mu 0.7). The reason for wbto's smooth profile (walking chapter).
        linear_profile={
            "robot": "rh5",
            "experiment": "walk_dynamic",
            "touchdown_speed_mps": 0.220,
            "vertical_speed_mps": 0.106,
            "tangential_impulse_ns": 0.2551,
            "normal_impulse_ns": 0.2582,
            "touchdown_ratio": 0.988,
            "penalty_iterations": 68,
            "penalty_friction_violation": 0.01377,
            "constrained_status": "converged",
            "constrained_iterations": 154,
            "constrained_attempts": 2,
            "constrained_touchdown_ratio": 0.877,
        },
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter4/macros.log",
    benchmark:
        "logs/benchmarks/tables/chapter4/macros.tsv"
    script:
        "../scripts/tables/chapter4_macros.py"


rule table_limits:
    """Chapter 5: system limits of the jump sweep (penalty mode): per robot and sweep point,
    whether the joint position, velocity and torque limits hold (torque held at its limit for
    more than reserve_ms in one run: reserve concerns). sweep_solutions (common.smk) is called
    inside the lambdas only, so this file parses before it exists."""
    input:
        solutions=lambda w: sweep_solutions("penalty"),
        arrays=lambda w: sweep_solutions("penalty", "npz"),
        code=["workflow/scripts/tables/limits_table.py", CODE_ANALYSIS],
    output:
        tex="thesis/generated/chapter5/limits_table.tex",
        csv="thesis/generated/chapter5/limits_table.csv",
    params:
        reserve_ms=LIMIT_RESERVE_MS,
        at_limit_fraction=LIMIT_AT_FRACTION,
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter5/limits_table.log",
    benchmark:
        "logs/benchmarks/tables/chapter5/limits_table.tsv"
    script:
        "../scripts/tables/limits_table.py"


rule table_limits_hard:
    """Chapter 5: is a jump possible that respects every limit? Mode constrained (joint
    position, velocity, torque, friction, CoP hard) per robot and sweep point: feasible, or the
    status and the minimum-violation verdict; the largest feasible value of the grid."""
    input:
        solutions=lambda w: sweep_solutions("constrained"),
        # the feasibility boundaries (workflow/rules/sweeps.smk)
        boundaries=expand(
            "data/sweeps/{robot}/{experiment}_boundary.json",
            robot=ROBOTS,
            experiment=SWEEP_BOUNDARY_EXPERIMENTS,
        ),
        code=[
            "workflow/scripts/tables/limits_hard_table.py",
            CODE_ANALYSIS,
        ],
    output:
        tex="thesis/generated/chapter5/limits_hard_table.tex",
        csv="thesis/generated/chapter5/limits_hard_table.csv",
    params:
        # every applied constraint kind violated by at most this (SI units; CoP rows in N m)
        tolerance=1.0e-6,
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter5/limits_hard_table.log",
    benchmark:
        "logs/benchmarks/tables/chapter5/limits_hard_table.tsv"
    script:
        "../scripts/tables/limits_hard_table.py"


rule table_difficulty:
    """Chapter 6: the difficulty of each motion (from the plans) and its execution per
    controller (validation, largest survived push)."""
    input:
        problems=expand("data/problems/{robot}/{experiment}.json", robot=ROBOTS,
                        experiment=EXPERIMENTS),
        solutions=expand("data/solutions/{robot}/{experiment}/{solver}.{ext}", robot=ROBOTS,
                         experiment=EXPERIMENTS, solver=VALIDATION_SOLVER, ext=["npz", "json"]),
        validations=expand(
            "data/validation/{robot}/{experiment}/{solver}/{controller}.json",
            robot=ROBOTS, experiment=EXPERIMENTS, solver=VALIDATION_SOLVER,
            controller=CONTROLLERS,
        ),
        pushes=expand(
            "data/pushes/{robot}/{experiment}/{solver}/{controller}.json",
            robot=ROBOTS, experiment=EXPERIMENTS, solver=VALIDATION_SOLVER,
            controller=PUSH_CONTROLLERS,
        ),
        code=["workflow/scripts/tables/difficulty_table.py", CODE_ANALYSIS],
    output:
        tex="thesis/generated/chapter6/difficulty_table.tex",
        csv="thesis/generated/chapter6/difficulty_table.csv",
    params:
        robots=ROBOTS,
        experiments=EXPERIMENTS,
        solver=VALIDATION_SOLVER,
        controllers=CONTROLLERS,
        push_controllers=PUSH_CONTROLLERS,
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/tables/chapter6/difficulty_table.log",
    benchmark:
        "logs/benchmarks/tables/chapter6/difficulty_table.tsv"
    script:
        "../scripts/tables/difficulty_table.py"
