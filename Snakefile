# wbto: the thesis pipeline. configs/*.yaml -> problems -> solutions -> MuJoCo validation ->
# figures and tables -> thesis/build/thesis.pdf (see docs/data-format.md).
#
#   snakemake --cores 2                # everything, including the thesis PDF (needs latexmk)
#   snakemake --cores 2 results        # every figure and table, no PDF
#   snakemake --cores 2 chapter5       # one chapter's figures and tables
#   snakemake --cores 2 videos         # MP4 of every MuJoCo validation (not part of all)
#
# The config is validated here, at parse time, so that a bad value stops the run before any
# compute. Robots whose description is not on this machine (RH5) are skipped with one line.
import os
import sys

from wbto.config import ConfigError, read_yaml, stop_message, validate_all
from wbto.robots import is_available


# One BLAS thread per job: with --cores 2 two solves run at once, and multi-threaded OpenBLAS
# on contended cores was measured 5-7x slower (benchmarks/README.md).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


PROJECT_CFG = "configs/config.yaml"


# configs/config.yaml is read by the project's reader first, so that a syntax error, a duplicate
# key or a non-UTF-8 byte is reported with file, line and column (Snakemake's `configfile:` says
# only "not valid JSON or YAML"); `configfile:` then merges --config/--configfile on top of it.
try:
    if os.path.exists(PROJECT_CFG):
        read_yaml(PROJECT_CFG)
except ConfigError as error:
    sys.exit(stop_message(error))


configfile: PROJECT_CFG


report: "workflow/report/workflow.rst"


try:
    CFG = validate_all(PROJECT_CFG, config=config)
except ConfigError as error:
    _overridden = bool(getattr(workflow.config_settings, "overwrite_config", None))
    sys.exit(stop_message(error, PROJECT_CFG if _overridden else None))

CONFIGS = config.get("paths", {}).get("configs", "configs")
ALL_ROBOTS = list(CFG["robots"])
ROBOTS = [name for name in ALL_ROBOTS if is_available(CFG["robots"][name])]
for _name in ALL_ROBOTS:
    if _name not in ROBOTS:
        _cfg = CFG["robots"][_name]
        print(
            f"wbto: skipping every {_name} target: its description was not found "
            f"(set {_cfg.get('dir_env', 'its directory variable')} to its folder, "
            f"or place it at {_cfg.get('default_dir', '?')}).",
            file=sys.stderr,
        )
EXPERIMENTS = list(CFG["experiments"])
SOLVERS = list(CFG["solvers"])
CONTROLLERS = list(CFG["controllers"])
VALIDATION_SOLVER = config.get("validation_solver", SOLVERS[0])
PUSH_STUDY = config.get("push_study")  # chapter 6 push bisection (None: none)
PUSH_CONTROLLERS = (
    list(PUSH_STUDY.get("controllers") or CONTROLLERS) if PUSH_STUDY else []
)
FIGURE_SOLVER = SOLVERS[0]  # figures without a solver suffix show this solver's solution
FIG_CFG = config.get("figures", {})
CHAPTER = {exp: f"chapter{cfg['chapter']}" for exp, cfg in CFG["experiments"].items()}


SWEEP_POINTS = CFG["sweeps"]  # [{point, experiment, key, value}] (wbto.pipeline.sweep)
SWEEP_SOLVERS = list(config.get("sweep_solvers", ["penalty"]))
SWEEP_BOUNDARY = dict(config.get("sweep_boundary") or {})  # bisection (workflow/rules/sweeps.smk)
SWEEP_BOUNDARY_EXPERIMENTS = list(SWEEP_BOUNDARY.get("experiments", [
    e for e, spec in (config.get("sweeps") or {}).items() if len(spec["values"]) >= 2]))
EXPERIMENT_ID = "|".join(EXPERIMENTS)


wildcard_constraints:
    robot="|".join(ALL_ROBOTS),
    # an experiment id, or a sweep point of one: {experiment}@{leaf}={value}
    experiment=f"({EXPERIMENT_ID})(@[a-z][a-z0-9_]*=[-0-9.e+]+)?",
    solver="penalty|constrained",
    controller="[a-z][a-z0-9_]*",
    chapter="chapter[0-9]",
    suffix="(_penalty|_constrained)?",


include: "workflow/rules/common.smk"
include: "workflow/rules/generate.smk"
include: "workflow/rules/solve.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/checks.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/tables.smk"
include: "workflow/rules/sweeps.smk"
include: "workflow/rules/thesis.smk"
include: "workflow/rules/videos.smk"  # `snakemake videos` (not part of all)
include: "workflow/rules/report.smk"  # `make report` (not part of all)


localrules:
    all,
    results,
    chapter3,
    chapter4,
    chapter5,
    chapter6,
    report_assets,


rule all:
    input:
        rules.thesis.output.pdf,
        chapter_targets(3),
        chapter_targets(4),
        chapter_targets(5),
        chapter_targets(6),


rule results:
    input:
        chapter_targets(3),
        chapter_targets(4),
        chapter_targets(5),
        chapter_targets(6),


rule chapter3:
    input:
        chapter_targets(3),


rule chapter4:
    input:
        chapter_targets(4),


rule chapter5:
    input:
        chapter_targets(5),


rule chapter6:
    input:
        chapter_targets(6),
