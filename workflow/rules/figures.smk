# One rule per figure. Scripts read only saved npz/json (and the validated configs via params).
# Trajectory figures: figures/{chapter}/{robot}/{experiment}/{name}{suffix}.pdf where an empty
# suffix means the first solver of config.yaml and `_constrained` etc. the other solvers.
# Every figure has a sidecar `{name}.json` next to it: the numbers it plots, rounded to 4
# significant digits (wbto.analysis.sidecar), checked against tests/expected/ by `make check`.
# A figure of a plan that did not converge or whose task was not achieved says so in its title.


# input `code`: the rule's script and the analysis library's stamp (CODE_ANALYSIS, common.smk)


rule fig_cop_region:
    """Chapter 3: admissible CoP region of each sole and the friction pyramid."""
    input:
        robot=cfg_path("robots", "{robot}"),
        code=["workflow/scripts/figures/cop_region.py", CODE_ANALYSIS],
    output:
        pdf=report(
            "figures/chapter3/{robot}/contact_stability/cop_region.pdf",
            caption="../report/figures/fig_cop_region.rst",
            category="chapter3",
            subcategory="{robot}",
            labels={"figure": "cop_region"},
        ),
        json="figures/chapter3/{robot}/contact_stability/cop_region.json",
    params:
        fractions=[1.0, 0.5],
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/chapter3/{robot}/cop_region.log",
    benchmark:
        "logs/benchmarks/figures/chapter3/{robot}/cop_region.tsv"
    script:
        "../scripts/figures/cop_region.py"


rule fig_joint_states:
    """Joint angles and velocities of the actuated joints with their limits."""
    input:
        npz=solution("npz"),
        json=solution("json"),
        code=["workflow/scripts/figures/joint_states.py", CODE_ANALYSIS],
    output:
        pdf=report(
            "figures/{chapter}/{robot}/{experiment}/joint_states{suffix}.pdf",
            caption="../report/figures/fig_joint_states.rst",
            category="{chapter}",
            subcategory="{robot}",
            labels={"experiment": "{experiment}", "figure": "joint_states{suffix}"},
        ),
        json="figures/{chapter}/{robot}/{experiment}/joint_states{suffix}.json",
    params:
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/{chapter}/{robot}/{experiment}/joint_states{suffix}.log",
    benchmark:
        "logs/benchmarks/figures/{chapter}/{robot}/{experiment}/joint_states{suffix}.tsv"
    script:
        "../scripts/figures/joint_states.py"


rule fig_joint_torques:
    """Joint torques with their limits."""
    input:
        npz=solution("npz"),
        json=solution("json"),
        code=["workflow/scripts/figures/joint_torques.py", CODE_ANALYSIS],
    output:
        pdf=report(
            "figures/{chapter}/{robot}/{experiment}/joint_torques{suffix}.pdf",
            caption="../report/figures/fig_joint_torques.rst",
            category="{chapter}",
            subcategory="{robot}",
            labels={"experiment": "{experiment}", "figure": "joint_torques{suffix}"},
        ),
        json="figures/{chapter}/{robot}/{experiment}/joint_torques{suffix}.json",
    params:
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/{chapter}/{robot}/{experiment}/joint_torques{suffix}.log",
    benchmark:
        "logs/benchmarks/figures/{chapter}/{robot}/{experiment}/joint_torques{suffix}.tsv"
    script:
        "../scripts/figures/joint_torques.py"


rule fig_contact_wrenches:
    """Contact wrenches (Fx..Tz) of both feet."""
    input:
        npz=solution("npz"),
        json=solution("json"),
        code=["workflow/scripts/figures/contact_wrenches.py", CODE_ANALYSIS],
    output:
        pdf=report(
            "figures/{chapter}/{robot}/{experiment}/contact_wrenches{suffix}.pdf",
            caption="../report/figures/fig_contact_wrenches.rst",
            category="{chapter}",
            subcategory="{robot}",
            labels={"experiment": "{experiment}", "figure": "contact_wrenches{suffix}"},
        ),
        json="figures/{chapter}/{robot}/{experiment}/contact_wrenches{suffix}.json",
    params:
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/{chapter}/{robot}/{experiment}/contact_wrenches{suffix}.log",
    benchmark:
        "logs/benchmarks/figures/{chapter}/{robot}/{experiment}/contact_wrenches{suffix}.tsv"
    script:
        "../scripts/figures/contact_wrenches.py"


rule fig_stability:
    """Top view: soles, CoM path and CoP of each foot in world coordinates."""
    input:
        npz=solution("npz"),
        json=solution("json"),
        code=["workflow/scripts/figures/stability.py", CODE_ANALYSIS],
    output:
        pdf=report(
            "figures/{chapter}/{robot}/{experiment}/stability{suffix}.pdf",
            caption="../report/figures/fig_stability.rst",
            category="{chapter}",
            subcategory="{robot}",
            labels={"experiment": "{experiment}", "figure": "stability{suffix}"},
        ),
        json="figures/{chapter}/{robot}/{experiment}/stability{suffix}.json",
    params:
        sole=lambda wildcards: CFG["robots"][wildcards.robot]["sole"],
        cop_fraction=lambda wildcards: CFG["experiments"][wildcards.experiment].get(
            "cop_fraction", 1.0
        ),
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/{chapter}/{robot}/{experiment}/stability{suffix}.log",
    benchmark:
        "logs/benchmarks/figures/{chapter}/{robot}/{experiment}/stability{suffix}.tsv"
    script:
        "../scripts/figures/stability.py"


rule fig_mujoco_tracking:
    """Chapter 6: reference vs simulated angles of a few key joints, for each controller."""
    input:
        npz=validations("npz"),
        json=validations("json"),
        solution=f"data/solutions/{{robot}}/{{experiment}}/{VALIDATION_SOLVER}.json",
        code=["workflow/scripts/figures/mujoco_tracking.py", CODE_ANALYSIS],
    output:
        pdf=report(
            "figures/chapter6/{robot}/{experiment}/mujoco_tracking.pdf",
            caption="../report/figures/fig_mujoco_tracking.rst",
            category="chapter6",
            subcategory="{robot}",
            labels={"experiment": "{experiment}", "figure": "mujoco_tracking"},
        ),
        json="figures/chapter6/{robot}/{experiment}/mujoco_tracking.json",
    params:
        controllers=CONTROLLERS,
        joints=FIG_CFG.get("tracking_joints", 4),
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/chapter6/{robot}/{experiment}/mujoco_tracking.log",
    benchmark:
        "logs/benchmarks/figures/chapter6/{robot}/{experiment}/mujoco_tracking.tsv"
    script:
        "../scripts/figures/mujoco_tracking.py"


rule fig_base_motion:
    """Chapter 6: floating-base x, y, z deviation over time, for each controller."""
    input:
        npz=validations("npz"),
        json=validations("json"),
        solution=f"data/solutions/{{robot}}/{{experiment}}/{VALIDATION_SOLVER}.json",
        code=["workflow/scripts/figures/base_motion.py", CODE_ANALYSIS],
    output:
        pdf=report(
            "figures/chapter6/{robot}/{experiment}/base_motion.pdf",
            caption="../report/figures/fig_base_motion.rst",
            category="chapter6",
            subcategory="{robot}",
            labels={"experiment": "{experiment}", "figure": "base_motion"},
        ),
        json="figures/chapter6/{robot}/{experiment}/base_motion.json",
    params:
        controllers=CONTROLLERS,
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/chapter6/{robot}/{experiment}/base_motion.log",
    benchmark:
        "logs/benchmarks/figures/chapter6/{robot}/{experiment}/base_motion.tsv"
    script:
        "../scripts/figures/base_motion.py"


rule fig_pushes:
    """Chapter 6: the largest lateral push each controller survives, per motion and robot."""
    input:
        pushes=expand(
            "data/pushes/{robot}/{experiment}/{solver}/{controller}.json",
            robot=ROBOTS,
            experiment=EXPERIMENTS,
            solver=VALIDATION_SOLVER,
            controller=PUSH_CONTROLLERS,
        ),
        code=["workflow/scripts/figures/pushes.py", CODE_ANALYSIS],
    output:
        pdf=report(
            "figures/chapter6/pushes.pdf",
            caption="../report/figures/fig_pushes.rst",
            category="chapter6",
            subcategory="all robots",
            labels={"figure": "pushes"},
        ),
        json="figures/chapter6/pushes.json",
    params:
        controllers=PUSH_CONTROLLERS,
        situations=(PUSH_STUDY or {}).get("at", []),
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/chapter6/pushes.log",
    benchmark:
        "logs/benchmarks/figures/chapter6/pushes.tsv"
    script:
        "../scripts/figures/pushes.py"


rule fig_cop_modes:
    """Chapter 3: CoP of each foot against its CoP rectangle, penalty vs constrained."""
    input:
        problem="data/problems/{robot}/{experiment}.json",
        npz=expand(
            "data/solutions/{{robot}}/{{experiment}}/{solver}.npz", solver=SOLVERS
        ),
        json=expand(
            "data/solutions/{{robot}}/{{experiment}}/{solver}.json", solver=SOLVERS
        ),
        code=["workflow/scripts/figures/cop_modes.py", CODE_ANALYSIS],
    output:
        pdf=report(
            "figures/chapter3/{robot}/{experiment}/cop_modes.pdf",
            caption="../report/figures/fig_cop_modes.rst",
            category="chapter3",
            subcategory="{robot}",
            labels={"experiment": "{experiment}", "figure": "cop_modes"},
        ),
        json="figures/chapter3/{robot}/{experiment}/cop_modes.json",
    params:
        solvers=SOLVERS,
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/chapter3/{robot}/{experiment}/cop_modes.log",
    benchmark:
        "logs/benchmarks/figures/chapter3/{robot}/{experiment}/cop_modes.tsv"
    script:
        "../scripts/figures/cop_modes.py"


rule fig_snapshots:
    """Chapters 4, 5: motion snapshots, rendered frames (MuJoCo, EGL) along the plan; without
    GL the PDF says why in one line and the sidecar has rendered: false (never fails)."""
    input:
        npz=solution("npz"),
        json=solution("json"),
        robot=cfg_path("robots", "{robot}"),
        simulation=f"{CONFIGS}/simulation.yaml",
        code=["workflow/scripts/figures/snapshots.py", CODE_ANALYSIS, CODE_SIMULATE,
              CODE_RENDER],
    output:
        pdf=report(
            "figures/{chapter}/{robot}/{experiment}/snapshots{suffix}.pdf",
            caption="../report/figures/fig_snapshots.rst",
            category="{chapter}",
            subcategory="{robot}",
            labels={"experiment": "{experiment}", "figure": "snapshots{suffix}"},
        ),
        json="figures/{chapter}/{robot}/{experiment}/snapshots{suffix}.json",
    params:
        frames=FIG_CFG.get("snapshot_frames", 6),
        height=FIG_CFG.get("snapshot_height_px", 480),  # the width follows the robot's extent
        width=FIG_CFG.get("snapshot_width_px", None),
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/{chapter}/{robot}/{experiment}/snapshots{suffix}.log",
    benchmark:
        "logs/benchmarks/figures/{chapter}/{robot}/{experiment}/snapshots{suffix}.tsv"
    resources:  # SLURM; sized in workflow/profiles/slurm/config.yaml
        runtime=10,  # min (largest run: 19 s)
        mem_mb=1500,  # MB (peak RSS: 663 MB)
    script:
        "../scripts/figures/snapshots.py"


# --- chapter 4: the walks ---------------------------------------------------------------------
# the columns of joint_kinematics.pdf are the robot config's `joint_groups` (common.smk
# kinematics_of); a robot without them shows every actuated joint in one column
KINEMATICS_JOINTS = FIG_CFG.get("kinematics_joints", ".*")
KINEMATICS_GROUPS = FIG_CFG.get("kinematics_groups", {"joints": ".*"})
# cop_compare.pdf: (panel label, experiment), the first one names the figure's folder
COP_COMPARE = [("CoP100", "walk_dynamic"), ("CoP50", "walk_dynamic_cop50")]


rule fig_task_space:
    """Chapter 4: CoM (x, y, z) and both soles' position and velocity (x, z), phases shaded."""
    input:
        npz=solution("npz"),
        json=solution("json"),
        code=["workflow/scripts/figures/task_space.py", CODE_ANALYSIS],
    output:
        pdf=report(
            "figures/chapter4/{robot}/{experiment}/task_space{suffix}.pdf",
            caption="../report/figures/fig_task_space.rst",
            category="chapter4",
            subcategory="{robot}",
            labels={"experiment": "{experiment}", "figure": "task_space{suffix}"},
        ),
        json="figures/chapter4/{robot}/{experiment}/task_space{suffix}.json",
    params:
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/chapter4/{robot}/{experiment}/task_space{suffix}.log",
    benchmark:
        "logs/benchmarks/figures/chapter4/{robot}/{experiment}/task_space{suffix}.tsv"
    script:
        "../scripts/figures/task_space.py"


rule fig_joint_kinematics:
    """Chapter 4: q, qd, qdd of the torso and leg joints with their limits, phases shaded."""
    input:
        npz=solution("npz"),
        json=solution("json"),
        code=["workflow/scripts/figures/joint_kinematics.py", CODE_ANALYSIS],
    output:
        pdf=report(
            "figures/chapter4/{robot}/{experiment}/joint_kinematics{suffix}.pdf",
            caption="../report/figures/fig_joint_kinematics.rst",
            category="chapter4",
            subcategory="{robot}",
            labels={"experiment": "{experiment}", "figure": "joint_kinematics{suffix}"},
        ),
        json="figures/chapter4/{robot}/{experiment}/joint_kinematics{suffix}.json",
    params:
        joints=lambda wildcards: kinematics_of(wildcards.robot)[0],
        groups=lambda wildcards: kinematics_of(wildcards.robot)[1],
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/chapter4/{robot}/{experiment}/joint_kinematics{suffix}.log",
    benchmark:
        "logs/benchmarks/figures/chapter4/{robot}/{experiment}/joint_kinematics{suffix}.tsv"
    script:
        "../scripts/figures/joint_kinematics.py"


rule fig_cop_compare:
    """Chapter 4: top views of the dynamic walk with CoP100 and CoP50 side by side: soles, CoP
    regions, CoM, CoP of each foot and the ZMP (sole rotations from the states: robot config)."""
    input:
        npz=lambda wildcards: [
            f"data/solutions/{wildcards.robot}/{exp}/{solver_of(wildcards.suffix)}.npz"
            for _, exp in COP_COMPARE
        ],
        json=lambda wildcards: [
            f"data/solutions/{wildcards.robot}/{exp}/{solver_of(wildcards.suffix)}.json"
            for _, exp in COP_COMPARE
        ],
        robot=cfg_path("robots", "{robot}"),
        code=["workflow/scripts/figures/cop_compare.py", CODE_ANALYSIS],
    output:
        pdf=report(
            f"figures/chapter4/{{robot}}/{COP_COMPARE[0][1]}/cop_compare{{suffix}}.pdf",
            caption="../report/figures/fig_cop_compare.rst",
            category="chapter4",
            subcategory="{{robot}}",
            labels={"figure": f"cop_compare{{suffix}}"},
        ),
        json=f"figures/chapter4/{{robot}}/{COP_COMPARE[0][1]}/cop_compare{{suffix}}.json",
    params:
        labels=[label for label, _ in COP_COMPARE],
        sole=lambda wildcards: CFG["robots"][wildcards.robot]["sole"],
        cop_fractions=[CFG["experiments"].get(exp, {}).get("cop_fraction", 1.0)
                       for _, exp in COP_COMPARE],
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/chapter4/{robot}/cop_compare{suffix}.log",
    benchmark:
        "logs/benchmarks/figures/chapter4/{robot}/cop_compare{suffix}.tsv"
    script:
        "../scripts/figures/cop_compare.py"


rule fig_limit_sweep:
    """Chapter 5: peak joint velocity and torque over the sweep (fractions of the limits) of
    the most loaded joints, per robot (penalty plans of the sweep points)."""
    input:
        solutions=lambda w: robot_sweep_solutions(w.robot, "penalty"),
        arrays=lambda w: robot_sweep_solutions(w.robot, "penalty", "npz"),
        # the feasibility boundaries, marked in the figure when the sweep is also solved in
        # mode constrained (workflow/rules/sweeps.smk)
        boundaries=lambda w: expand(
            "data/sweeps/{robot}/{experiment}_boundary.json",
            robot=w.robot if "constrained" in SWEEP_SOLVERS else [],
            experiment=SWEEP_BOUNDARY_EXPERIMENTS,
        ),
        code=["workflow/scripts/figures/limit_sweep.py", CODE_ANALYSIS],
    output:
        pdf=report(
            "figures/chapter5/{robot}/limit_sweep/limit_sweep.pdf",
            caption="../report/figures/fig_limit_sweep.rst",
            category="chapter5",
            subcategory="{robot}",
            labels={"figure": "limit_sweep"},
        ),
        json="figures/chapter5/{robot}/limit_sweep/limit_sweep.json",
    params:
        top=3,  # joints per experiment and kind
        dpi=FIG_CFG.get("dpi", 150),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/figures/chapter5/{robot}/limit_sweep.log",
    benchmark:
        "logs/benchmarks/figures/chapter5/{robot}/limit_sweep.tsv"
    script:
        "../scripts/figures/limit_sweep.py"
