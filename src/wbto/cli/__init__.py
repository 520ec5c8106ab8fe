"""``wbto``: the command line of the pipeline, for users who do not want to learn Snakemake.

    wbto build [TARGET ...]         the workflow (all, results, chapter3..6, thesis, videos,
                                    or any output file), with a progress bar
    wbto solve EXPERIMENT           generate + solve one experiment (an id or a config file)
    wbto simulate EXPERIMENT|NPZ    track a plan in MuJoCo with one controller
    wbto check [NPZ]                verify every result in data/, or the physics of one plan
    wbto export                     every result as CSV tables (wbto.results)
    wbto report                     the HTML report of the built results
    wbto robot check CONFIG         what a robot config resolves to; refuses one that cannot
                                    stand (exit status 2)

Commands on the project's own experiments go through the workflow (so they reuse and update
``data/`` exactly as ``snakemake`` would); with ``--out DIR``, or on a config file outside the
project, the stages run directly and write to DIR. ``wbto COMMAND --help`` explains each one.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

# one BLAS thread, as the workflow's jobs (Snakefile), before numpy is imported by a stage: the
# solves run here then give the same bytes as under Snakemake
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from . import workflow

EPILOG = ("examples:\n"
          "  wbto build chapter5                 one chapter's figures and tables\n"
          "  wbto build --profile slurm all      the same, every job through sbatch\n"
          "  wbto solve jump_vertical --solver both\n"
          "  wbto solve my_jump.yaml --robot my_robot --out runs/my_jump\n"
          "  wbto simulate runs/my_jump/penalty.npz --controller wbc\n"
          "  wbto check                          every result in data/ loads and is consistent\n"
          "  wbto robot check configs/robots/my_robot.yaml\n"
          "documentation: README.md (Quick start, Per-chapter targets, On a cluster)")


def _robot_config(root: Path, robot: str, argument: str = "--robot") -> Path:
    """A robot name of ``configs/robots/`` or a path to a robot config (the command line's
    ``argument``, named in the error)."""
    path = Path(robot)
    if path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise ValueError(f"{argument} = '{robot}': no such file")
        return path.resolve()
    candidate = root / "configs" / "robots" / f"{robot}.yaml"
    if not candidate.is_file():
        known = sorted(p.stem for p in (root / "configs" / "robots").glob("*.yaml"))
        raise ValueError(f"{argument} = '{robot}': not a robot of {root / 'configs' / 'robots'} "
                         f"(available: {', '.join(known)}; or give a path to a robot .yaml)")
    return candidate


def _robot_selection(root: Path, robot: str) -> tuple:
    """The ``--config`` entries that make the workflow build ``robot`` (a robot of
    ``configs/robots/``) when the project's ``robots`` list does not name it: the build then
    has that robot alone, as `snakemake --config robots='[NAME]'` would."""
    from wbto.config.validate import read_yaml

    robots = [str(r) for r in read_yaml(root / "configs" / "config.yaml").get("robots") or []]
    return () if robot in robots else (f"robots=[{robot}]",)


def _default_robot(root: Path) -> str:
    """The first robot of the project's ``configs/config.yaml`` (``--robot`` not given)."""
    from wbto.config.validate import read_yaml

    return str(read_yaml(root / "configs" / "config.yaml")["robots"][0])


def _experiment(root: Path, experiment: str) -> tuple:
    """(config path, experiment id, is it the project's own config) of ``EXPERIMENT``."""
    path = Path(experiment)
    folder = root / "configs" / "experiments"
    if path.suffix not in (".yaml", ".yml"):
        candidate = folder / f"{experiment}.yaml"
        if not candidate.is_file():
            known = sorted(p.stem for p in folder.glob("*.yaml"))
            raise ValueError(f"EXPERIMENT = '{experiment}': not an experiment of {folder} "
                             f"(available: {', '.join(known)}; or give a path to a config)")
        path = candidate
    if not path.is_file():
        raise ValueError(f"EXPERIMENT = '{experiment}': no such file")
    path = path.resolve()
    own = path.parent == folder.resolve()
    return path, path.stem, own


def _modes(solver: str) -> list:
    return ["penalty", "constrained"] if solver == "both" else [solver]


def cmd_build(args, root: Path) -> int:
    targets = args.targets or ["all"]
    cmd = workflow.command(targets, cores=args.cores, dry_run=args.dry_run,
                           profile=args.profile)
    # a dry run is read for its job list: print it
    return workflow.run(cmd, root, "build", verbose=args.verbose or args.dry_run)


def cmd_solve(args, root: Path) -> int:
    from . import stages

    config, exp_id, own = _experiment(root, args.experiment)
    robot = args.robot or _default_robot(root)
    robot_cfg = _robot_config(root, robot)
    robot_name = Path(robot).stem
    modes = _modes(args.solver)
    if args.out is None and own and robot_cfg.parent == root / "configs" / "robots":
        targets = [f"data/solutions/{robot_name}/{exp_id}/{m}.json" for m in modes]
        cmd = workflow.command(targets, cores=args.cores,
                               config=_robot_selection(root, robot_name))
        return workflow.run(cmd, root, "solve", verbose=args.verbose)
    out = Path(args.out or Path("runs") / robot_name / exp_id)
    results = stages.solve(root, robot_cfg, config, modes, out, verbose=args.verbose)
    failed = [m for m, meta in results.items() if meta.get("status") != "converged"]
    for mode, meta in results.items():
        print(f"wbto solve: {mode}: status {meta.get('status')}, task achieved "
              f"{meta.get('task_achieved')}, {meta.get('iterations')} iterations -> "
              f"{out / (mode + '.json')}")
    return 1 if failed else 0


def cmd_simulate(args, root: Path) -> int:
    from . import stages

    target = Path(args.plan)
    if target.suffix == ".npz":
        if not target.is_file() or not target.with_suffix(".json").is_file():
            raise ValueError(f"PLAN = '{args.plan}': needs the solution npz and its JSON beside "
                             "it")
        meta = json.loads(target.with_suffix(".json").read_text())
        robot_cfg = _robot_config(root, args.robot or meta["robot"]["name"])
        out = Path(args.out or target.parent / f"{target.stem}_validation")
        result = stages.simulate(root, target, robot_cfg, args.controller, out,
                                 verbose=args.verbose)
        fall = result.get("fallen_at_s")
        print(f"wbto simulate: {'upright' if result.get('upright') else f'fell at {fall} s'}"
              f" -> {out / (args.controller + '.json')}")
        return 0
    config, exp_id, own = _experiment(root, args.plan)
    if not own:
        raise ValueError(f"PLAN = '{args.plan}': a config outside the project; solve it with "
                         "`wbto solve CONFIG --out DIR`, then simulate DIR/<mode>.npz")
    robot = args.robot or _default_robot(root)
    _robot_config(root, robot)
    target = f"data/validation/{robot}/{exp_id}/{args.solver}/{args.controller}.json"
    cmd = workflow.command([target], cores=args.cores, config=_robot_selection(root, robot))
    return workflow.run(cmd, root, "simulate", verbose=args.verbose)


def cmd_check(args, root: Path) -> int:
    if args.figures:
        return subprocess.call(["bash", str(root / "workflow" / "ci" / "check.sh")], cwd=root)
    if args.plan:
        from . import stages

        plan = Path(args.plan)
        if not plan.is_file() or not plan.with_suffix(".json").is_file():
            raise ValueError(f"PLAN = '{args.plan}': needs the solution npz and its JSON beside "
                             "it")
        meta = json.loads(plan.with_suffix(".json").read_text())
        robot_cfg = _robot_config(root, args.robot or meta["robot"]["name"])
        out = Path(args.out or plan.with_name(f"{plan.stem}.check.json"))
        result = stages.check_solution(root, plan, robot_cfg, out)
        print(f"wbto check: physics check {'passed' if result['passed'] else 'FAILED'} -> {out}")
        return 0 if result["passed"] else 1
    from wbto.pipeline import verify

    broken = verify.verify(root)
    if not broken:
        print(f"wbto check: every result in {root / 'data'} loads and matches its metadata.")
        return 0
    print(f"wbto check: {len(broken)} result(s) to rebuild:")
    for _, reason in broken:
        print(f"  - {reason}")
    print("rebuild them with `wbto build` (what is missing or stale is rebuilt)")
    return 1


def cmd_export(args, root: Path) -> int:
    from wbto import results

    source = Path(args.source) if args.source else root
    written = results.export(source, args.out, validation_runs=args.validations)
    tables = [p for p in written if not p.endswith(".units.csv")]
    print(f"wbto export: {len(tables)} tables ({sum(written.values())} rows) from {source} "
          f"-> {args.out}/ (runs.csv, validations.csv, trajectories/"
          f"{', validation/' if args.validations else ''})")
    return 0


def cmd_robot_check(args, root: Path) -> int:
    """``wbto robot check CONFIG``: print what the config resolves to (wbto.robots.check);
    exit status 2 with the config key when it cannot stand."""
    from wbto.config.validate import ConfigError, load_config, read_yaml
    from wbto.robots.check import check_robot, format_report

    path = _robot_config(root, args.config, "CONFIG")
    project_path = Path(args.project) if args.project else root / "configs" / "config.yaml"
    tolerances = (read_yaml(project_path) or {}).get("robot_check")
    if tolerances is None:
        raise ValueError(f"{project_path}: robot_check: missing (the tolerances of "
                         f"`wbto robot check`: sole_height, sole_tilt, com_margin)")
    load_config(project_path, "project")
    try:
        cfg = load_config(path, "robot")
    except ConfigError as error:
        print(f"wbto robot check: {error}", file=sys.stderr)
        return 2
    report = check_robot(cfg, tolerances)
    print(format_report(report))
    if not report.ok:
        for key, message in report.problems:
            print(f"wbto robot check: {path}: {key}: {message}", file=sys.stderr)
        return 2
    return 0


def cmd_report(args, root: Path) -> int:
    # what the report shows is built first (rule report_assets), then snakemake --report
    build = workflow.command(["report_assets"], cores=args.cores)
    status = workflow.run(build, root, "build", verbose=args.verbose)
    if status:
        return status
    cmd = workflow.command(["report_assets"], cores=1, extra=["--report", args.output])
    return workflow.run(cmd, root, "report", verbose=args.verbose)


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(
        prog="wbto", description="wbto: whole-body trajectory optimisation of humanoid "
        "motions, the thesis pipeline (configs -> problems -> solutions -> MuJoCo validation "
        "-> figures, tables -> thesis PDF).",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG)
    top.add_argument("--directory", "-C", default=None,
                     help="the project folder (default: the current folder or a parent)")
    top.add_argument("--version", action="version", version=_version())
    sub = top.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def common(p, cores=True):
        if cores:
            p.add_argument("--cores", type=int, default=2, help="cores for Snakemake (2)")
        p.add_argument("--verbose", "-v", action="store_true",
                       help="print every line instead of a progress bar")

    p = sub.add_parser("build", help="build targets of the workflow (default: all)",
                       description="Run the workflow: all (figures, tables, thesis PDF), "
                       "results, chapter3..chapter6, thesis, videos, or output files.")
    p.add_argument("targets", nargs="*", metavar="TARGET",
                   help=f"{', '.join(workflow.NAMED_TARGETS)} or a file (default: all)")
    p.add_argument("--dry-run", "-n", action="store_true", help="only list what would run")
    p.add_argument("--profile", default=None,
                   help="'slurm' (workflow/profiles/slurm: jobs through sbatch) or a profile "
                   "folder")
    common(p)
    p.set_defaults(run=cmd_build)

    p = sub.add_parser("solve", help="generate and solve one experiment",
                       description="Generate the problem of an experiment and solve it. The "
                       "project's experiments go through the workflow (data/solutions/); "
                       "with --out or a config file of your own the stages run directly.")
    p.add_argument("experiment", metavar="EXPERIMENT",
                   help="an experiment id (configs/experiments/<id>.yaml) or a config path")
    p.add_argument("--robot", default=None, help="robot name or config path (default: the "
                   "first robot of configs/config.yaml)")
    p.add_argument("--solver", default="penalty", choices=("penalty", "constrained", "both"),
                   help="solver mode (penalty)")
    p.add_argument("--out", default=None, help="folder for problem.json and <mode>.npz|json "
                   "(then the stages run without the workflow)")
    common(p)
    p.set_defaults(run=cmd_solve)

    p = sub.add_parser("simulate", help="track a plan in MuJoCo",
                       description="Track a plan in MuJoCo with one controller: an experiment "
                       "id (through the workflow: data/validation/) or a saved solution .npz "
                       "(directly, into --out).")
    p.add_argument("plan", metavar="EXPERIMENT|PLAN.npz")
    p.add_argument("--controller", default="wbc", help="pd, feedback or wbc (wbc)")
    p.add_argument("--robot", default=None, help="robot name or config path (default: the "
                   "first robot of configs/config.yaml, or the robot of the plan)")
    p.add_argument("--solver", default="penalty", choices=("penalty", "constrained"),
                   help="which solution of the experiment (penalty)")
    p.add_argument("--out", default=None, help="folder of the validation (PLAN.npz only)")
    common(p)
    p.set_defaults(run=cmd_simulate)

    p = sub.add_parser("check", help="verify results, or the physics of one plan",
                       description="Without PLAN: check that every result in data/ loads and "
                       "matches its metadata. With PLAN.npz: the Newton-Euler physics check of "
                       "that plan in MuJoCo. --figures: the CI figure checks (make check).")
    p.add_argument("plan", nargs="?", metavar="PLAN.npz")
    p.add_argument("--robot", default=None, help="robot name or config path (default: the "
                   "plan's robot)")
    p.add_argument("--out", default=None, help="JSON of the physics check")
    p.add_argument("--figures", action="store_true", help="run the CI figure checks")
    p.set_defaults(run=cmd_check)

    p = sub.add_parser("export", help="every result as CSV tables (wbto.results)",
                       description="Write runs.csv (one row per solution), validations.csv and "
                       "every plan as a CSV table indexed by time (docs/analysing-results.md).")
    p.add_argument("--out", default="exports", help="folder (exports/)")
    p.add_argument("--source", default=None, help="a build folder other than the project "
                   "(e.g. build/ci/work)")
    p.add_argument("--validations", action="store_true",
                   help="also every 1 kHz simulation (large: about 6.6 MB each)")
    p.set_defaults(run=cmd_export)

    p = sub.add_parser("report", help="the HTML report of the built results",
                       description="snakemake --report: every figure and table with its "
                       "caption, run times per rule and the provenance, in one HTML file.")
    p.add_argument("--output", default="report/report.html",
                   help="report file (report/report.html; a .zip name gives a zip)")
    common(p)
    p.set_defaults(run=cmd_report)

    p = sub.add_parser("robot", help="robot configs: `wbto robot check CONFIG`",
                       description="Robot configs (configs/robots/*.yaml).")
    robot_sub = p.add_subparsers(dest="robot_command", metavar="ROBOT_COMMAND", required=True)
    q = robot_sub.add_parser("check", help="what a robot config resolves to",
                             description="Load a robot config as the pipeline does and print "
                             "its sole frames and their height above the ground in the nominal "
                             "posture, the mass, the joints of each reduction, the joint "
                             "limits and the nominal CoM against the support polygon. Exit "
                             "status 2, naming the config key, when a sole is not flat on the "
                             "ground or the CoM is outside the support polygon (tolerances: "
                             "robot_check of configs/config.yaml).")
    q.add_argument("config", metavar="CONFIG", help="a robot name (configs/robots/<name>.yaml) "
                   "or a path to a robot config")
    q.add_argument("--project", default=None, help="the project config with robot_check "
                   "(default: configs/config.yaml)")
    q.set_defaults(run=cmd_robot_check)
    return top


def _version() -> str:
    from wbto import __version__

    return f"wbto {__version__}"


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        root = workflow.project_root(Path(args.directory) if args.directory else None)
        return int(args.run(args, root) or 0)
    except (workflow.ProjectNotFound, ValueError, FileNotFoundError) as error:
        print(f"wbto {args.command}: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"wbto {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
