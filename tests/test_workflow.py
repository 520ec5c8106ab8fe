"""The workflow: dry-run and lint of the Snakefile, and the config validator's messages."""
from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from wbto.config import ConfigError, check, load_config, validate_all

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).parent / "snakemake"
EXPERIMENT = ROOT / "configs" / "experiments" / "jump_vertical.yaml"


def snakemake(*args, env=None, timeout=300):
    cmd = [str(SNAKEMAKE) if SNAKEMAKE.exists() else "snakemake", *args]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})})


def copy_configs(tmp_path) -> Path:
    """A copy of configs/ in tmp_path with config.yaml pointing paths.configs at it."""
    configs = tmp_path / "configs"
    shutil.copytree(ROOT / "configs", configs)
    project = yaml.safe_load((configs / "config.yaml").read_text())
    project.setdefault("paths", {})["configs"] = str(configs)
    (configs / "config.yaml").write_text(yaml.safe_dump(project))
    return configs


def edit_experiment(configs: Path, change) -> None:
    path = configs / "experiments" / "jump_vertical.yaml"
    data = yaml.safe_load(path.read_text())
    change(data)
    path.write_text(yaml.safe_dump(data, sort_keys=False))


# ---------------------------------------------------------------- Snakemake


def test_dry_run_default_config():
    # --forceall: the whole DAG is planned whether or not results already exist
    result = snakemake("-n", "--forceall", "--cores", "1", "--nolock")
    assert result.returncode == 0, result.stdout + result.stderr
    out = result.stdout + result.stderr
    for rule in ("generate", "solve", "fig_joint_states", "fig_stability", "table_jump", "thesis",
                 "table_modes", "fig_cop_modes"):
        assert rule in out
    for mode in ("penalty", "constrained"):
        assert f"data/solutions/talos/jump_forward/{mode}.json" in out
    assert "thesis/generated/chapter3/modes_table.tex" in out
    assert "figures/chapter3/talos/jump_forward/cop_modes.pdf" in out
    assert "figures/chapter5/talos/jump_forward/stability_constrained.pdf" in out


def test_dry_run_chapter3_has_mode_comparison():
    result = snakemake("-n", "--forceall", "--cores", "1", "--nolock", "chapter3")
    assert result.returncode == 0, result.stdout + result.stderr
    out = result.stdout + result.stderr
    for rule in ("table_modes", "fig_cop_modes", "table_contact_stability", "fig_cop_region"):
        assert f"rule {rule}:" in out, rule
    assert "thesis/generated/chapter3/modes_table.tex" in out
    assert "figures/chapter3/talos/jump_forward/cop_modes.pdf" in out


def test_dry_run_chapter_targets():
    """One dry run of the four targets together: it fails when any of them cannot be planned
    (unknown target, missing input, ambiguous rule), as four dry runs would, in about a third
    of their time (the Snakefile is parsed once)."""
    targets = ("chapter3", "chapter5", "chapter6", "results")
    result = snakemake("-n", "--cores", "1", "--nolock", *targets)
    assert result.returncode == 0, " ".join(targets) + "\n" + result.stdout + result.stderr


def test_formulation_pairs_of_the_configs():
    """table_formulations takes the (executable, thesis) pairs among the experiments
    (formulation_pairs, common.smk): the CI profile pairs jump_vertical with
    jump_vertical_thesis and leaves jump_forward out; a thesis variant whose executable
    experiment is not built makes no pair, and then chapter 6 does not request the table."""
    table = "thesis/generated/chapter6/formulations_table.tex"
    result = snakemake(table, "-n", "--forceall", "--cores", "1", "--nolock",
                       "--configfile", "configs/ci/config.yaml")
    assert result.returncode == 0, result.stdout + result.stderr
    job = result.stdout.split("rule table_formulations:")[1].split("\n\n")[0]
    inputs = [p.strip() for p in job.split("input:")[1].split("\n")[0].split(",")]
    for experiment in ("jump_vertical", "jump_vertical_thesis"):
        assert f"data/solutions/talos/{experiment}/penalty.json" in inputs
        assert f"data/validation/talos/{experiment}/penalty/pd.json" in inputs
        assert f"data/pushes/talos/{experiment}/penalty/wbc.json" in inputs
    assert not [p for p in inputs if "jump_forward" in p]
    result = snakemake("chapter6", "-n", "--forceall", "--cores", "1", "--nolock",
                       "--configfile", "configs/ci/config.yaml",
                       "--config", "experiments=[jump_forward,jump_vertical_thesis]")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "rule table_validation:" in result.stdout
    assert "formulations_table" not in result.stdout


def test_lint():
    result = snakemake("--lint", "--nolock")
    assert result.returncode == 0, result.stdout + result.stderr


def test_rh5_missing_is_skipped_with_one_line():
    result = snakemake("-n", "--cores", "1", "--nolock",
                       env={"WBTO_RH5_DIR": "/nonexistent/wbto-rh5"})
    assert result.returncode == 0, result.stdout + result.stderr
    out = result.stdout + result.stderr
    assert out.count("skipping every rh5 target") == 1
    assert "WBTO_RH5_DIR" in out
    assert "data/problems/rh5/" not in out
    assert "data/problems/talos/jump_vertical.json" in out


def test_bad_value_stops_snakemake_before_any_job(tmp_path):
    configs = copy_configs(tmp_path)
    edit_experiment(configs, lambda d: d["jump"].__setitem__("height", -1))
    result = snakemake("-n", "--cores", "1", "--nolock",
                       "--configfile", str(configs / "config.yaml"))
    out = result.stdout + result.stderr
    assert result.returncode != 0
    assert "jump.height" in out and "-1" in out and "must be > 0" in out
    assert "jump_vertical.yaml" in out
    assert "rule generate" not in out


# ---------------------------------------------------------------- validator


def test_default_configs_are_valid():
    result = validate_all(ROOT / "configs" / "config.yaml")
    defaults = {"walk_static", "walk_dynamic", "walk_dynamic_cop50", "balance_one_leg", "squats",
                "jump_vertical", "jump_forward", "jump_obstacles"}
    variants = {f"{e}_thesis" for e in defaults}
    assert set(result["experiments"]) == defaults | variants
    for name in variants:  # the thesis's formulation, derived from the default config
        assert result["experiments"][name]["formulation"] == "thesis"
        assert result["experiments"][name]["extends"] == name[:-len("_thesis")]
    assert set(result["solvers"]) == {"penalty", "constrained"}
    assert {"talos", "rh5"} <= set(result["robots"])
    for name in ("robots", "experiments", "solvers", "controllers"):
        assert result[name]


@pytest.mark.parametrize("change, key, words", [
    (lambda d: d["jump"].__setitem__("height", -1), "jump.height", ["-1", "must be > 0"]),
    (lambda d: d.__setitem__("dt", "abc"), "dt", ["'abc'", "must be a number"]),
    (lambda d: d.__setitem__("dt", 0), "dt", ["0", "must be > 0"]),
    (lambda d: d["phases"][0].__setitem__("duration", -0.1), "phases[0].duration",
     ["-0.1", "must be > 0"]),
    (lambda d: d["phases"][0].__setitem__("contacts", ["left", "middle"]),
     "phases[0].contacts[1]", ["'middle'", "one of left, right"]),
    (lambda d: d["phases"][1].pop("duration"), "phases[1].duration", ["missing required key"]),
    (lambda d: d["weights"].__setitem__("torque", -1.0), "weights.torque", ["must be >= 0"]),
    (lambda d: d.__setitem__("stability", ["cop", "zmp"]), "stability[1]",
     ["'zmp'", "one of cop, friction"]),
    (lambda d: d.__setitem__("solvers", ["ipopt"]), "solvers[0]",
     ["'ipopt'", "one of penalty, constrained"]),
    (lambda d: d.__setitem__("weigths", {}), "weigths", ["unknown key", "weights"]),
    (lambda d: d["jump"].__setitem__("hieght", 0.1), "jump.hieght",
     ["unknown key", "height"]),
    (lambda d: d.__setitem__("cop_fraction", 1.5), "cop_fraction", ["1.5", "must be <= 1"]),
    (lambda d: d["baumgarte"].__setitem__("beta", True), "baumgarte.beta",
     ["must be a number"]),
])
def test_experiment_messages(change, key, words):
    data = yaml.safe_load(EXPERIMENT.read_text())
    change(data)
    with pytest.raises(ConfigError) as info:
        check(data, "experiment", "configs/experiments/jump_vertical.yaml")
    error = info.value
    assert error.key == key
    message = str(error)
    assert message.startswith("configs/experiments/jump_vertical.yaml: ")
    assert key in message
    for word in words:
        assert word in message, message


def test_several_problems_are_all_reported():
    data = yaml.safe_load(EXPERIMENT.read_text())
    data["dt"] = "abc"
    data["jump"]["height"] = -1
    with pytest.raises(ConfigError) as info:
        check(data, "experiment", "x.yaml")
    assert "2 problems" in str(info.value)
    assert "dt" in str(info.value) and "jump.height" in str(info.value)


def test_validate_all_names_the_experiment_file(tmp_path):
    configs = copy_configs(tmp_path)
    edit_experiment(configs, lambda d: d.__setitem__("dt", "abc"))
    with pytest.raises(ConfigError) as info:
        validate_all(configs / "config.yaml")
    assert info.value.file.endswith("jump_vertical.yaml")
    assert info.value.key == "dt"
    assert "'abc'" in str(info.value) and "must be a number" in str(info.value)


def test_validate_all_cross_file_rules(tmp_path):
    configs = copy_configs(tmp_path)
    edit_experiment(configs, lambda d: d["phases"][3].__setitem__("duration", 0.295))
    with pytest.raises(ConfigError, match=r"phases\[3\]\.duration = 0.295.*multiple of dt"):
        validate_all(configs / "config.yaml")
    configs = copy_configs(tmp_path / "b")
    edit_experiment(configs, lambda d: d.__setitem__("reduction", "no_arms"))
    with pytest.raises(ConfigError, match=r"reduction = 'no_arms'.*reductions"):
        validate_all(configs / "config.yaml")
    configs = copy_configs(tmp_path / "c")
    edit_experiment(configs, lambda d: d.__setitem__("id", "other"))
    with pytest.raises(ConfigError, match=r"id = 'other'.*file name 'jump_vertical'"):
        validate_all(configs / "config.yaml")


def test_project_config_messages(tmp_path):
    configs = copy_configs(tmp_path)
    project = yaml.safe_load((configs / "config.yaml").read_text())
    bad = copy.deepcopy(project)
    bad["solvers"] = ["penalty", "ipopt"]
    with pytest.raises(ConfigError, match=r"solvers\[1\] = 'ipopt'.*one of penalty, constrained"):
        validate_all(configs / "config.yaml", config=bad)
    bad = copy.deepcopy(project)
    bad["experiments"] = ["jump_sideways"]
    with pytest.raises(ConfigError, match=r"experiments\[0\] = 'jump_sideways'.*no experiment config"):
        validate_all(configs / "config.yaml", config=bad)


def test_robot_and_solver_messages(tmp_path):
    robot = yaml.safe_load((ROOT / "configs" / "robots" / "talos.yaml").read_text())
    robot["sole"]["width"] = 0
    with pytest.raises(ConfigError, match=r"sole\.width = 0 is invalid: must be > 0"):
        check(robot, "robot", "talos.yaml")
    path = tmp_path / "penalty.yaml"
    solver = yaml.safe_load((ROOT / "configs" / "solvers" / "penalty.yaml").read_text())
    solver["max_iterations"] = 2.5
    path.write_text(yaml.safe_dump(solver))
    with pytest.raises(ConfigError, match=r"max_iterations = 2.5 is invalid: must be an integer"):
        load_config(path, "solver")


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_config(tmp_path / "nope.yaml", "experiment")
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="must be a mapping"):
        load_config(path, "experiment")


def test_readme_g1_command_dry_runs():
    """The README's command that builds G1 alone ("Bring your own robot") as written, dry-run:
    its targets are jobs of the workflow (placed after ``--config`` they would be swallowed as
    config values)."""
    import shlex

    text = (ROOT / "README.md").read_text()
    block = text.split("build it alone with e.g.", 1)[1].split("```bash", 1)[1].split("```", 1)[0]
    args = shlex.split(block.replace("\\\n", " "))
    assert args[0] == ".venv/bin/snakemake"
    result = snakemake(*args[1:], "-n", "--nolock")
    assert result.returncode == 0, result.stdout + result.stderr
    for target in [a for a in args if a.startswith("data/")]:
        assert target in result.stdout
