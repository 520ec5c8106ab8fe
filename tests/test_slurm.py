"""Running the workflow on SLURM (README "On a cluster"): the profile, the rules' resources, the
resource sizing, the test cluster's configuration and checks (fast), and `make slurm-test`
end to end when SLURM is installed here and we are root (workflow/slurm/slurm_test.sh)."""
import importlib.util
import os
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PROFILE = ROOT / "workflow" / "profiles" / "slurm" / "config.yaml"

# the rules that compute (solve, simulate, render, compile): each declares its SLURM resources;
# the others (figures, tables, report pages; a few seconds, some 100 MB) use the profile's
# default-resources
HEAVY = {"generate", "generate_point", "solve", "simulate", "push_study", "check_physics",
         "sweep_boundary", "video", "thesis", "fig_snapshots"}
LIGHT_PREFIXES = ("fig_", "table_", "macros_", "report_")
LOCAL = {"all", "results", "chapter3", "chapter4", "chapter5", "chapter6", "videos", "report"}


def load(path: str, name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


cluster = load("workflow/slurm/cluster.py", "slurm_cluster")
sizing = load("workflow/tools/size_resources.py", "size_resources")

SLURMD_C = ("NodeName=vm CPUs=2 Boards=1 SocketsPerBoard=1 CoresPerSocket=2 ThreadsPerCore=1 "
            "RealMemory=24105\nUpTime=0-00:07:04\n")


# --- the test cluster's configuration -------------------------------------------------------

def test_node_line_from_given_cpus_and_memory():
    line = cluster.node_line(cluster.node_from(8, 32000, "node1"))
    assert line == ("NodeName=node1 NodeAddr=127.0.0.1 CPUs=8 Boards=1 SocketsPerBoard=1 "
                    "CoresPerSocket=8 ThreadsPerCore=1 RealMemory=32000 State=UNKNOWN")


def test_node_from_slurmd_c():
    node = cluster.parse_node(SLURMD_C)
    assert node["NodeName"] == "vm" and node["CPUs"] == "2" and node["RealMemory"] == "24105"
    assert "CPUs=2" in cluster.node_line(node) and "RealMemory=24105" in cluster.node_line(node)
    with pytest.raises(ValueError):
        cluster.parse_node("slurmd: error: nothing\n")


def test_slurm_conf_one_node_no_cgroups_accounting(tmp_path):
    node = cluster.parse_node(SLURMD_C)
    cluster.write_conf(tmp_path, node)
    conf = (tmp_path / "slurm.conf").read_text()
    settings = dict(line.split("=", 1) for line in conf.splitlines()
                    if line and not line.startswith(("#", "NodeName", "PartitionName")))
    assert cluster.node_line(node) in conf.splitlines()
    assert f"PartitionName={cluster.CLUSTER} Nodes=vm Default=YES MaxTime=INFINITE State=UP" in conf
    assert settings["ProctrackType"] == "proctrack/linuxproc"
    assert settings["TaskPlugin"] == "task/none"
    assert settings["AccountingStorageType"] == "accounting_storage/slurmdbd"
    assert settings["AccountingStoreFlags"] == "job_comment"  # sacct shows the plugin's comment
    assert settings["StateSaveLocation"].startswith(str(tmp_path.resolve()))
    assert settings["AuthInfo"] == f"socket={tmp_path.resolve()}/run/munge.socket"
    dbd = tmp_path / "slurmdbd.conf"
    assert dbd.stat().st_mode & 0o777 == 0o600
    assert f"StoragePort={cluster.PORTS['mariadb']}" in dbd.read_text()
    assert (tmp_path / "run").stat().st_mode & 0o777 == 0o755


# --- the profile ----------------------------------------------------------------------------

def test_profile_names_the_executor_and_default_resources():
    profile = yaml.safe_load(PROFILE.read_text())
    assert profile["executor"] == "slurm"
    assert isinstance(profile["jobs"], int) and profile["jobs"] >= 1
    assert profile["latency-wait"] >= 5
    res = profile["default-resources"]
    assert isinstance(res["runtime"], int) and isinstance(res["mem_mb"], int)
    assert res["cpus_per_task"] == "threads"  # evaluated by Snakemake: the rule's threads


def test_profile_is_read_by_snakemake():
    """Snakemake's own profile reader gives the command-line arguments."""
    from snakemake.profiles import ProfileConfigFileParser
    with open(PROFILE) as f:
        args = ProfileConfigFileParser().parse(f)
    assert args["executor"] == "slurm"
    assert "cpus_per_task=threads" in args["default-resources"]


def test_site_profile_adds_account_and_partition(tmp_path):
    path = cluster.write_profile(tmp_path, "acct", "part",
                                 {"slurm-init-seconds-before-status-checks": 5})
    profile = yaml.safe_load(path.read_text())
    base = yaml.safe_load(PROFILE.read_text())
    assert profile["default-resources"] == {**base["default-resources"],
                                            "slurm_account": "acct", "slurm_partition": "part"}
    assert profile["executor"] == "slurm"
    assert profile["slurm-init-seconds-before-status-checks"] == 5
    assert "set-resources" not in profile
    capped = yaml.safe_load(cluster.write_profile(tmp_path, "a", "p", max_mem=2000).read_text())
    assert capped["set-resources"]["solve"] == {"mem_mb": 2000}  # declares 8000
    assert "generate" not in capped["set-resources"]  # declares 1000


# --- the rules' resources -------------------------------------------------------------------

def workflow_rules():
    return sizing.parse_rules(sizing.workflow_files(ROOT))


def test_every_heavy_rule_declares_resources():
    rules = workflow_rules()
    assert HEAVY <= set(rules), sorted(HEAVY - set(rules))
    for name in sorted(HEAVY):
        res = rules[name]["resources"]
        assert {"runtime", "mem_mb"} <= set(res), f"rule {name}: resources {res}"
        assert int(res["runtime"]) >= 5 and int(res["mem_mb"]) >= 500, (name, res)
    # every other rule is a figure, a table or a report page (light) or a local target rule:
    # a new rule that computes must declare its resources (and be added to HEAVY)
    others = [n for n in rules if n not in HEAVY and n not in LOCAL
              and not n.startswith(LIGHT_PREFIXES)]
    assert not others, f"rules of unknown weight (declare resources:, add to HEAVY): {others}"


def test_declared_resources_cover_the_documented_runs():
    """The declared runtime is at least the sizing tool's suggestion for the documented long
    runs (2 x, rounded up), so the profile comment, the tool and the rules agree."""
    rules = workflow_rules()
    for name, (seconds, rss, _source) in sizing.DOCUMENTED.items():
        declared = rules[name]["resources"]
        assert int(declared["runtime"]) >= sizing.suggest_runtime(seconds, 2.0), (name, declared)
        if rss:
            assert int(declared["mem_mb"]) >= sizing.suggest_mem(rss, 2.0), (name, declared)


def test_size_resources_assigns_benchmarks_to_rules(tmp_path, capsys):
    bench = tmp_path / "logs" / "benchmarks"
    head = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
    files = {
        "generate/talos/jump_vertical.tsv": (2.0, 150.0),
        "generate/talos/jump_vertical@height=0.1.tsv": (3.0, 160.0),
        "solve/talos/jump_vertical/penalty.tsv": (12.0, 470.0),
        "solve/rh5/jump_forward/constrained.tsv": (200.0, 900.0),
        "figures/chapter5/talos/jump_vertical/joint_states_constrained.tsv": (20.0, 110.0),
        "figures/chapter5/talos/jump_vertical/snapshots.tsv": (19.0, 663.0),
    }
    for rel, (s, rss) in files.items():
        (bench / rel).parent.mkdir(parents=True, exist_ok=True)
        (bench / rel).write_text(head + f"{s}\t0:00:{int(s):02d}\t{rss}\t0\t0\t0\t0\t0\t50\t{s}\n")
    stats, unassigned = sizing.collect([tmp_path], workflow_rules())
    assert not unassigned
    assert stats["generate"]["jobs"] == 1 and stats["generate_point"]["jobs"] == 1
    assert stats["solve"]["max_s"] == 200.0 and stats["solve"]["max_rss_mb"] == 900.0
    assert stats["fig_joint_states"]["jobs"] == 1 and stats["fig_snapshots"]["jobs"] == 1
    assert sizing.main([str(tmp_path), "--no-documented", "--project", str(ROOT)]) == 0
    out = capsys.readouterr().out
    solve_row = next(line.split() for line in out.splitlines() if line.startswith("solve "))
    # 2 x 200 s = 6.7 min -> 10 min; 2 x 900 MB -> 2000 MB; declared in solve.smk
    assert solve_row[1:8] == ["2", "200.0", "900.0", "measured", "10", "2000", "runtime=90,"]


def test_suggestions_round_up():
    assert sizing.suggest_runtime(10, 2) == 5
    assert sizing.suggest_runtime(2284, 2) == 90
    assert sizing.suggest_runtime(6000, 2) == 240
    assert sizing.suggest_mem(0.5, 2) == 500
    assert sizing.suggest_mem(663, 2) == 1500


# --- the checks of slurm_test.sh ------------------------------------------------------------

def test_run_log_parsing():
    log = ("SLURM run ID: 1234abcd-0000\n"
           "Job 3 has been submitted with SLURM jobid 17 (log: /x/slurm_logs/a/17.log).\n"
           "Job 1 has been submitted with SLURM jobid 18 (log: ...).\n"
           "localrule all:\n"
           "Job stats:\njob      count\n-----  -------\nsolve        2\ntotal        3\n")
    assert cluster.submitted_jobs(log) == ["17", "18"]
    assert cluster.job_count(log) == 3
    assert cluster.local_jobs(log) == ["all"]
    assert cluster.rule_of_comment("rule_solve_wildcards_talos_jump_vertical_penalty") == "solve"
    assert cluster.rule_of_comment("rule_table_modes") == "table_modes"


def test_compare_runs(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for run in (a, b):
        (run / "data" / "x").mkdir(parents=True)
        (run / "data" / "x" / "s.json").write_text('{"a": 1}')
        (run / "logs").mkdir()
        (run / "logs" / "t.log").write_text(str(run))  # logs are not outputs
    failures, summary = cluster.compare_runs(a, b)
    assert not failures and summary["identical"] == 1 and summary["bytes"] == 8
    (b / "data" / "x" / "s.json").write_text('{"a": 2}')
    (b / "data" / "extra.npz").write_bytes(b"1")
    failures, _ = cluster.compare_runs(a, b)
    assert any("s.json: differs" in f and "byte 6" in f for f in failures)
    assert any("extra.npz: only in" in f for f in failures)


def test_failure_report_check():
    rule_log = "logs/check_physics/talos/jump_vertical/penalty.log"
    local = f"Error in rule check_physics:\n    log: {rule_log} (check log file(s) for details)\n"
    slurm = (local + "SLURM-job '42' failed, SLURM status is: 'FAILED'. Reason: ...\n"
             "    log: /p/.snakemake/slurm_logs/rule_check_physics/talos/42.log\n")
    assert cluster.check_failure(slurm, local, "check_physics", rule_log) == []
    assert cluster.check_failure(local, local, "check_physics", rule_log)  # no SLURM lines


def test_copy_is_a_snapshot_at_the_current_commit(tmp_path):
    files = cluster.project_files(ROOT)
    assert "Snakefile" in files and "workflow/slurm/config.yaml" in files
    assert not any(f.startswith("build/") for f in files)
    dest = tmp_path / "copy"
    head = cluster.copy_project(dest)
    git = lambda *a, cwd: subprocess.run(["git", *a], cwd=cwd, capture_output=True,  # noqa: E731
                                         text=True, check=True).stdout
    assert git("rev-parse", "HEAD", cwd=dest).strip() == head
    # the copy's own status: what differs from the commit is what differs in the project
    status = lambda cwd: sorted(git("status", "--porcelain", "--untracked-files=no",  # noqa: E731
                                    cwd=cwd).splitlines())
    assert status(dest) == status(ROOT)


# --- end to end -----------------------------------------------------------------------------

def test_make_slurm_test_end_to_end():
    """`make slurm-test` on a one-node SLURM of this machine (about 5 min): only where SLURM is
    installed and we are root (the script starts munged, MariaDB, slurmdbd, slurmctld, slurmd
    in build/slurm/state/ and stops them again)."""
    if os.environ.get("WBTO_SKIP_SLURM_TEST"):
        pytest.skip("WBTO_SKIP_SLURM_TEST is set (e.g. `make slurm-test` ran just before)")
    if not shutil.which("sbatch"):
        pytest.skip("SLURM not installed: run `make slurm-test` as root to install and test it")
    if os.geteuid() != 0:
        pytest.skip("SLURM's test daemons run as root: run `make slurm-test` as root")
    if importlib.util.find_spec("snakemake_executor_plugin_slurm") is None:
        # the plain test install (`make test`) has no slurm extra; `make slurm-test` installs
        # it and runs this same script (.ci/run does, after `make test`)
        pytest.skip("the slurm extra is not installed here: `make slurm-test` installs and runs it")
    proc = subprocess.run(["bash", str(ROOT / "workflow" / "slurm" / "slurm_test.sh")],
                          cwd=ROOT, capture_output=True, text=True, timeout=3600)
    out = proc.stdout + proc.stderr
    if proc.returncode == 2:  # cannot run here (the script says why)
        pytest.skip(next((ln for ln in out.splitlines() if "SKIP" in ln), out[-300:]))
    assert proc.returncode == 0, out[-4000:]
    assert "slurm-test summary: PASSED" in out
