import hashlib
import os
import shutil
import sys
from pathlib import Path

from wbto.config.validate import experiment_files
from wbto.pipeline.sweep import origin_point

# Helpers shared by the rules: config paths and the target lists of each chapter.

FIGURES_TRAJECTORY = ["joint_states", "joint_torques", "contact_wrenches", "stability"]
FIGURES_VALIDATION = ["mujoco_tracking", "base_motion"]
FIGURES_MOTION = ["snapshots"]  # rendered frames of the plans (chapters 4 and 5)
FIGURES_WALK = ["task_space", "joint_kinematics"]  # chapter 4 only: every walk, both solvers
# chapter 3 compares the solver modes on the jumps (table) and on the forward jump (CoP figure)
MODES_EXPERIMENTS = [e for e in EXPERIMENTS if CFG["experiments"][e]["motion"] in ("jump", "walk")]
COP_MODES_EXPERIMENTS = [e for e in EXPERIMENTS if e == "jump_forward"]


def formulation_pairs():
    """The (executable, thesis) pairs of experiment ids among EXPERIMENTS: each experiment with
    ``formulation: thesis`` and the experiment it is the thesis's formulation of, its
    ``extends`` target, or (without ``extends``) its id without ``_thesis``, when that one is
    built too and is not itself of the thesis's formulation. Ordered as EXPERIMENTS orders the
    executable ids (chapter 6, table_formulations)."""
    pairs = []
    for thesis in EXPERIMENTS:
        cfg = CFG["experiments"][thesis]
        if cfg.get("formulation") != "thesis":
            continue
        base = cfg.get("extends")
        if base is None and thesis.endswith("_thesis"):
            base = thesis[: -len("_thesis")]
        if (base in EXPERIMENTS and base != thesis
                and CFG["experiments"][base].get("formulation", "executable") != "thesis"):
            pairs.append((base, thesis))
    return sorted(pairs, key=lambda pair: EXPERIMENTS.index(pair[0]))


FORMULATION_PAIRS = formulation_pairs()
# the experiments of the pairs (executable, thesis, in the order of the pairs; each once)
FORMULATION_EXPERIMENTS = list(dict.fromkeys(e for pair in FORMULATION_PAIRS for e in pair))


# Library code each stage runs: a change re-runs that stage (and what depends on it), while a
# change in plotting or table code re-runs only figures and tables. Each group of source files
# is one small "code stamp" file (code_stamp), and a rule takes the stamps of its groups as
# input `code` instead of the dozens of files themselves: Snakemake then checks, prints and
# records one file per group and job instead of each source file (docs/workflow.md).
CODE_STAMPS = ".snakemake/wbto/code"  # kept by `make clean`, like the metadata of the results


def library(*packages):
    """The sources of wbto packages: src/wbto/{package}/*.py, sorted."""
    return sorted(str(p) for pkg in packages for p in Path("src/wbto", pkg).glob("*.py"))


def native_sources():
    """The C++ extension's sources once they exist: src/native/**/*.cpp, *.hpp (and *.h,
    *.cc), every CMakeLists.txt under src/native and the project's CMakeLists.txt; not what a
    build tree inside src/native holds (build*/, _deps/, CMakeFiles/, hidden folders)."""
    root = Path("src/native")

    def in_build_tree(path):
        return any(part.startswith(("build", "cmake-build", "_deps", "CMakeFiles", "."))
                   for part in path.relative_to(root).parts[:-1])

    files = [p for pattern in ("*.cpp", "*.hpp", "*.h", "*.cc", "CMakeLists.txt")
             for p in root.rglob(pattern) if p.is_file() and not in_build_tree(p)]
    files += [p for p in [Path("CMakeLists.txt")] if p.is_file()]
    return sorted({str(p) for p in files})


def code_stamp(name, files):
    """The stamp of one code group: CODE_STAMPS/{name}.sha256 lists the SHA-256 of each file
    of ``files`` (path order). It is written at parse time, and only when that list differs
    from the one it holds, so its mtime moves exactly when a file of the group changes,
    appears or disappears, and a rule that takes it as input is then out of date; a touch or a
    checkout that leaves the bytes as they were re-runs nothing. The first stamp of a group
    takes the mtime of the newest of its files, so that outputs built before the stamps
    existed stay up to date exactly when they were newer than every file of the group. Where
    the stamp cannot be written (a read-only folder), the files themselves are the inputs."""
    files = sorted({str(f) for f in files})
    lines = []
    for f in files:
        with open(f, "rb") as handle:
            lines.append(f"{hashlib.file_digest(handle, 'sha256').hexdigest()}  {f}")
    text = "".join(f"{line}\n" for line in lines)
    digest = hashlib.sha256(text.encode()).hexdigest()
    text = f"# wbto code group {name}: {len(files)} files, sha256 {digest}\n{text}"
    path = Path(CODE_STAMPS) / f"{name}.sha256"
    try:
        if path.is_file() and path.read_text() == text:
            return str(path)
        first = not path.exists()
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_text(text)
        if first and files:
            newest = max(os.stat(f).st_mtime_ns for f in files)
            os.utime(tmp, ns=(newest, newest))
        os.replace(tmp, path)
    except OSError as error:
        print(f"wbto: cannot write the code stamp {path} ({error}); the rules take the "
              f"{len(files)} files of code group {name} as inputs instead.", file=sys.stderr)
        return files
    return str(path)


# the problem descriptions: their builders, and the pipeline modules that turn a config (or a
# sweep point of it, wbto.pipeline.sweep.point_config) into one and write it
CODE_GENERATE = code_stamp("generate", library("robots", "problems", "config") + [
    f"src/wbto/{f}" for f in ("pipeline/generate.py", "pipeline/sweep.py", "pipeline/io.py",
                              "provenance.py")])
# (the bisection of the feasibility boundary is the boundary rule's own: an edit to it re-runs
# the boundaries, not every solve)
BOUNDARY_FILES = ["src/wbto/pipeline/boundary.py"]
CODE_SOLVE = code_stamp("solve", [p for p in library("robots", "problems", "dynamics",
                                                     "residuals", "costs", "constraints",
                                                     "solvers", "pipeline", "native")
                                  if p not in BOUNDARY_FILES] + native_sources())
CODE_BOUNDARY = code_stamp("boundary", BOUNDARY_FILES)
# rendering (snapshot figures, videos) is not simulation: an edit to it re-runs no simulation
RENDER_FILES = ["src/wbto/simulation/render.py", "src/wbto/simulation/video.py"]
CODE_RENDER = code_stamp("render", RENDER_FILES)
CODE_SIMULATE = code_stamp("simulate", [p for p in library("robots", "simulation", "native")
                                        if p not in RENDER_FILES] + native_sources())
# a change of a figure's or table's script (its own input) or of the analysis library re-runs
# the figure or table
CODE_ANALYSIS = code_stamp("analysis", library("analysis"))


def sweep_point(name):
    """The sweep point called ``name`` ({point, experiment, key, value})."""
    for p in SWEEP_POINTS:
        if p["point"] == name:
            return p
    raise ValueError(f"'{name}' is not a sweep point of config.yaml `sweeps`")


def sweep_solutions(solver, ext="json"):
    """Solutions of every robot x sweep point in mode ``solver``."""
    return expand(
        "data/solutions/{robot}/{point}/{solver}.{ext}",
        robot=ROBOTS,
        point=[p["point"] for p in SWEEP_POINTS],
        solver=solver,
        ext=ext,
    )


def robot_sweep_solutions(robot, solver, ext="json"):
    """Solutions of one robot's sweep points in mode ``solver``."""
    return expand(
        "data/solutions/{robot}/{point}/{solver}.{ext}",
        robot=robot,
        point=[p["point"] for p in SWEEP_POINTS],
        solver=solver,
        ext=ext,
    )


def sweep_spec(experiment):
    """The sweep of ``experiment`` in config.yaml `sweeps`: {experiment, key, values, limits}
    and ``origin`` (the point it starts from, when it has one)."""
    spec = (config.get("sweeps") or {})[experiment]
    out = {"experiment": experiment, "key": spec["key"],
           "values": [float(v) for v in spec["values"]],
           "limits": list(spec.get("limits", []))}
    origin = origin_point(config.get("sweeps"), experiment)
    return dict(out, origin=origin) if origin else out


def sweep_chain(robot, experiment, solver, ext="json"):
    """Solutions of one robot's points of one sweep in mode ``solver``, by increasing value."""
    points = sorted((p for p in SWEEP_POINTS if p["experiment"] == experiment),
                    key=lambda p: p["value"])
    return [f"data/solutions/{robot}/{p['point']}/{solver}.{ext}" for p in points]


def sweep_chain_problems(robot, experiment):
    """Problem descriptions of one robot's points of one sweep, by increasing value."""
    points = sorted((p for p in SWEEP_POINTS if p["experiment"] == experiment),
                    key=lambda p: p["value"])
    return [f"data/problems/{robot}/{p['point']}.json" for p in points]


def constrained_sweep_point(wildcards):
    """The sweep point ({point, experiment, key, value, ...}) of a mode-constrained solve's
    wildcards, or None (mode penalty, or a plain experiment)."""
    if wildcards.solver != "constrained" or "@" not in wildcards.experiment:
        return None
    return next((p for p in SWEEP_POINTS if p["point"] == wildcards.experiment), None)


def sweep_neighbours(wildcards, what):
    """Continuation (wbto.pipeline.continuation): a mode-constrained solve of a sweep point
    takes the constrained solutions (``what`` = npz / json) or problems (``problem``) of the
    smaller points of its sweep, nearest first, then of the sweep's ``origin`` (the point of
    another sweep that is this one at value 0); it starts from the nearest one within limits,
    else from its own penalty solution. So each sweep is a chain. Nothing for mode penalty or
    a plain experiment."""
    me = constrained_sweep_point(wildcards)
    if me is None:
        return []
    smaller = [p["point"] for p in sorted(
        (p for p in SWEEP_POINTS if p["experiment"] == me["experiment"]
         and p["key"] == me["key"] and p["value"] < me["value"]), key=lambda p: -p["value"])]
    return sweep_plans(wildcards.robot, smaller + ([me["origin"]] if me.get("origin") else []),
                       what)


def sweep_experiment_start(wildcards, what):
    """A mode-constrained solve of a point of a sweep with ``experiment_start: true`` (config.yaml
    ``sweeps``): the constrained solution (``what`` = npz / json) or problem (``problem``) of the
    sweep's experiment itself, the point without the sweep's added limits; it is the point's
    first start (wbto.pipeline.solve.load_experiment_start). Nothing otherwise."""
    me = constrained_sweep_point(wildcards)
    if me is None or not me.get("experiment_start"):
        return []
    if what == "problem":
        return [f"data/problems/{wildcards.robot}/{me['experiment']}.json"]
    return [f"data/solutions/{wildcards.robot}/{me['experiment']}/constrained.{what}"]


def sweep_plans(robot, points, what):
    """The constrained solutions (``what`` = npz / json) or problems (``problem``) of sweep
    ``points`` of ``robot``."""
    if what == "problem":
        return [f"data/problems/{robot}/{p}.json" for p in points]
    return [f"data/solutions/{robot}/{p}/constrained.{what}" for p in points]


def sweep_origin(robot, experiment, what):
    """The plan of the point a sweep starts from (its ``origin``, wbto.pipeline.sweep), as
    :func:`sweep_plans`; nothing for a sweep without one."""
    origin = origin_point(config.get("sweeps"), experiment)
    return sweep_plans(robot, [origin], what) if origin else []


def cfg_path(kind, name):
    """Path of a robot/experiment/solver/controller config."""
    return f"{CONFIGS}/{kind}/{name}.yaml"


def experiment_bases(name):
    """The configs an experiment config extends (``extends``, e.g. jump_vertical.yaml of
    jump_vertical_thesis.yaml): inputs of every rule that reads it, so that a change of the
    base rebuilds the variant. ``name`` may be a sweep point (its experiment's bases)."""
    experiment = name.split("@")[0]
    return experiment_files(cfg_path("experiments", experiment))[1:]


def solver_of(suffix):
    """'' -> the figure solver; '_constrained' -> 'constrained'."""
    return suffix[1:] if suffix else FIGURE_SOLVER


def suffixes():
    return [""] + [f"_{s}" for s in SOLVERS if s != FIGURE_SOLVER]


def experiments_of(chapter):
    return [e for e in EXPERIMENTS if CFG["experiments"][e]["chapter"] == chapter]


def chapter_targets(chapter):
    """Every figure and table of a chapter (for the robots available on this machine)."""
    targets = []
    if chapter == 3:
        targets += expand(
            "figures/chapter3/{robot}/contact_stability/cop_region.pdf", robot=ROBOTS
        )
        if ROBOTS:
            targets.append("thesis/generated/chapter3/contact_stability_table.tex")
        if ROBOTS and MODES_EXPERIMENTS:
            targets.append("thesis/generated/chapter3/modes_table.tex")
        targets += expand(
            "figures/chapter3/{robot}/{experiment}/cop_modes.pdf",
            robot=ROBOTS,
            experiment=COP_MODES_EXPERIMENTS,
        )
    exps = experiments_of(chapter)
    if exps and ROBOTS:
        targets += expand(
            "figures/chapter{chapter}/{robot}/{experiment}/{name}{suffix}.pdf",
            chapter=chapter,
            robot=ROBOTS,
            experiment=exps,
            name=FIGURES_TRAJECTORY,
            suffix=suffixes(),
        )
    if chapter in (4, 5) and exps and ROBOTS:
        targets += expand(
            "figures/chapter{chapter}/{robot}/{experiment}/{name}{suffix}.pdf",
            chapter=chapter,
            robot=ROBOTS,
            experiment=exps,
            name=FIGURES_MOTION,
            suffix=suffixes(),
        )
    walks = [e for e in exps if CFG["experiments"][e]["motion"] == "walk"]
    if chapter == 4 and ROBOTS and walks:  # walk figures; CoP100 vs CoP50 when both exist
        targets += expand(
            "figures/chapter4/{robot}/{experiment}/{name}{suffix}.pdf",
            robot=ROBOTS,
            experiment=walks,
            name=FIGURES_WALK,
            suffix=suffixes(),
        )
        if {"walk_dynamic", "walk_dynamic_cop50"} <= set(EXPERIMENTS):
            targets += expand(
                "figures/chapter4/{robot}/walk_dynamic/cop_compare{suffix}.pdf",
                robot=ROBOTS,
                suffix=suffixes(),
            )
    if exps and ROBOTS:  # the physics check of every plan of the chapter
        targets += expand(
            "data/checks/{robot}/{experiment}/{solver}.json",
            robot=ROBOTS,
            experiment=exps,
            solver=SOLVERS,
        )
    walks = [e for e in exps if CFG["experiments"][e]["motion"] == "walk"]
    if chapter == 4 and ROBOTS and walks:
        targets += [
            "thesis/generated/chapter4/gait_table.tex",
            "thesis/generated/chapter4/walk_constraints_table.tex",
            "thesis/generated/chapter4/macros.tex",
        ]
    jumps = [e for e in exps if CFG["experiments"][e]["motion"] == "jump"]
    if chapter == 5 and ROBOTS and jumps:
        targets += expand("thesis/generated/chapter5/{experiment}_table.tex", experiment=jumps)
        targets.append("thesis/generated/chapter5/macros.tex")
    if chapter == 5 and ROBOTS and SWEEP_POINTS:  # the system-limit study (config `sweeps`)
        if "penalty" in SWEEP_SOLVERS:
            targets.append("thesis/generated/chapter5/limits_table.tex")
            targets += expand(
                "figures/chapter5/{robot}/limit_sweep/limit_sweep.pdf", robot=ROBOTS
            )
        if "constrained" in SWEEP_SOLVERS:
            targets.append("thesis/generated/chapter5/limits_hard_table.tex")
            targets += sweep_solutions("constrained")
            # the feasibility boundary by bisection (workflow/rules/sweeps.smk)
            targets += expand(
                "data/sweeps/{robot}/{experiment}_boundary.json",
                robot=ROBOTS,
                experiment=SWEEP_BOUNDARY_EXPERIMENTS,
            )
    if chapter == 6 and ROBOTS and CONTROLLERS:
        targets += expand(
            "figures/chapter6/{robot}/{experiment}/{name}.pdf",
            robot=ROBOTS,
            experiment=EXPERIMENTS,
            name=FIGURES_VALIDATION,
        )
        targets.append("thesis/generated/chapter6/validation_table.tex")
        targets.append("thesis/generated/chapter6/difficulty_table.tex")
        targets.append("thesis/generated/chapter6/executability_table.tex")
        if FORMULATION_PAIRS:  # both formulations of a motion built (config `experiments`)
            targets.append("thesis/generated/chapter6/formulations_table.tex")
        if PUSH_CONTROLLERS:  # the push study (config push_study) and its figure
            targets.append("figures/chapter6/pushes.pdf")
        targets.append("thesis/generated/chapter6/macros.tex")
    return targets


def warm_start_of(wildcards, ext):
    """The penalty solution that starts a solve in mode constrained (none for mode penalty);
    for a sweep point the fallback when no smaller point is within limits (sweep_neighbours)."""
    if wildcards.solver != "constrained":
        return []
    return f"data/solutions/{wildcards.robot}/{wildcards.experiment}/penalty.{ext}"


def solution(ext):
    def inner(wildcards):
        return f"data/solutions/{wildcards.robot}/{wildcards.experiment}/{solver_of(wildcards.suffix)}.{ext}"

    return inner


def validations(ext):
    def inner(wildcards):
        return expand(
            "data/validation/{robot}/{experiment}/{solver}/{controller}.{ext}",
            robot=wildcards.robot,
            experiment=wildcards.experiment,
            solver=VALIDATION_SOLVER,
            controller=CONTROLLERS,
            ext=ext,
        )

    return inner


def report_tables():
    """HTML pages of every table and macro CSV of the chapter targets."""
    return [
        t.replace("thesis/generated/", "report/tables/").replace(".tex", ".html")
        for chapter in (3, 4, 5, 6)
        for t in chapter_targets(chapter)
        if t.startswith("thesis/generated/") and t.endswith(".tex")
    ]


def latexmk_available():
    """Whether the thesis PDF can be built here (latexmk on PATH)."""
    return shutil.which("latexmk") is not None


def benchmark_rules():
    """{rule: regular expression of its benchmark file} (the run-time page of the report
    assigns each benchmark file to its rule with them)."""
    return {r.name: r.benchmark.regex().pattern for r in workflow.rules if r.benchmark}


def kinematics_of(robot):
    """(joint regex, {column label: regex}) of the joint_kinematics figure of ``robot``: its
    config's ``joint_groups``, else config.yaml's ``figures.kinematics_*`` (figures.smk)."""
    groups = CFG["robots"][robot].get("joint_groups")
    if not groups:
        return KINEMATICS_JOINTS, KINEMATICS_GROUPS
    return "|".join(f"(?:{regex})" for regex in groups.values()), dict(groups)
