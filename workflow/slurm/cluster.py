"""Helpers of `make slurm-test` (workflow/slurm/slurm_test.sh): a one-node SLURM cluster on this
machine, and the checks of a workflow run through snakemake-executor-plugin-slurm.

    cluster.py conf STATE [--cpus N --mem MB --node NAME]   slurm.conf + slurmdbd.conf in STATE
                                                           (node from `slurmd -C` by default)
    cluster.py profile OUT --account A --partition P       the workflow profile + account and
                [--max-mem MB]                             partition (OUT/config.yaml)
    cluster.py copy DEST                                   the project's files (git) into DEST
    cluster.py submitted LOG                               SLURM job ids a Snakemake log submitted
    cluster.py sacct RUN_UUID LOG                          sacct: every submitted job COMPLETED
    cluster.py compare A B                                 outputs of two runs byte-identical
    cluster.py failure CLUSTER_LOG LOCAL_LOG RULE LOG_PATH  a failed job reported alike

Everything the cluster writes stays in STATE (under build/slurm/): configuration, MUNGE key and
sockets, the MariaDB data of the accounting, spool and state files, logs. Daemons use ports
16817-16819 (slurmctld, slurmd, slurmdbd) and 16830 (MariaDB on 127.0.0.1), not SLURM's
defaults, so that a system SLURM is left alone. No cgroups (a container may have none):
``ProctrackType=proctrack/linuxproc``, ``TaskPlugin=task/none``.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PROFILE = ROOT / "workflow" / "profiles" / "slurm" / "config.yaml"

CLUSTER = "wbto"      # ClusterName, also the account and the partition of the test cluster
PORTS = {"slurmctld": 16817, "slurmd": 16818, "slurmdbd": 16819, "mariadb": 16830}
DB_USER, DB_PASSWORD = "slurm", "wbto-slurm-test"  # a MariaDB on 127.0.0.1 of this test only
NODE_KEYS = ("CPUs", "Boards", "SocketsPerBoard", "CoresPerSocket", "ThreadsPerCore",
             "RealMemory")
# the outputs a run leaves (results; not logs/ or .snakemake/)
OUTPUT_DIRS = ("data", "figures", "thesis/generated", "thesis/build", "videos")


# --- configuration ----------------------------------------------------------------------------

def parse_node(text: str) -> dict:
    """The node of `slurmd -C` ('NodeName=vm CPUs=2 ... RealMemory=24105'): {key: value}."""
    line = next((ln for ln in text.splitlines() if ln.startswith("NodeName=")), None)
    if line is None:
        raise ValueError(f"no NodeName= line in: {text!r}")
    node = dict(item.split("=", 1) for item in line.split() if "=" in item)
    missing = [k for k in ("NodeName", "CPUs", "RealMemory") if k not in node]
    if missing:
        raise ValueError(f"slurmd -C gave no {', '.join(missing)}: {line!r}")
    return node


def node_from(cpus: int, mem_mb: int, name: str) -> dict:
    """A node of ``cpus`` cores (one socket, one thread per core) and ``mem_mb`` of memory."""
    return {"NodeName": name, "CPUs": str(cpus), "Boards": "1", "SocketsPerBoard": "1",
            "CoresPerSocket": str(cpus), "ThreadsPerCore": "1", "RealMemory": str(mem_mb)}


def node_line(node: dict, addr: str = "127.0.0.1") -> str:
    """The NodeName line of slurm.conf: the machine's real CPUs and memory."""
    parts = [f"NodeName={node['NodeName']}", f"NodeAddr={addr}"]
    parts += [f"{k}={node[k]}" for k in NODE_KEYS if k in node]
    return " ".join(parts + ["State=UNKNOWN"])


def slurm_conf(state: Path, node: dict, ports: dict = PORTS) -> str:
    s = Path(state).resolve()
    name = node["NodeName"]
    return f"""\
# slurm.conf of `make slurm-test` (workflow/slurm/cluster.py conf; SLURM_CONF={s}/slurm.conf)
ClusterName={CLUSTER}
SlurmctldHost={name}(127.0.0.1)
SlurmctldPort={ports['slurmctld']}
SlurmdPort={ports['slurmd']}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={s}/run/munge.socket
CredType=cred/munge
StateSaveLocation={s}/spool/slurmctld
SlurmdSpoolDir={s}/spool/slurmd
SlurmctldPidFile={s}/run/slurmctld.pid
SlurmdPidFile={s}/run/slurmd.pid
SlurmctldLogFile={s}/log/slurmctld.log
SlurmdLogFile={s}/log/slurmd.log
# no cgroups (this may run in a container)
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=5
# accounting through slurmdbd (MariaDB): sacct, as the executor plugin queries job states
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStoragePort={ports['slurmdbd']}
AccountingStoragePass={s}/run/munge.socket
AccountingStorageEnforce=associations
AccountingStoreFlags=job_comment
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
MpiDefault=none
SwitchType=switch/none
ReturnToService=2
MinJobAge=300
SlurmctldTimeout=60
SlurmdTimeout=60
{node_line(node)}
PartitionName={CLUSTER} Nodes={name} Default=YES MaxTime=INFINITE State=UP
"""


def slurmdbd_conf(state: Path, ports: dict = PORTS) -> str:
    s = Path(state).resolve()
    return f"""\
# slurmdbd.conf of `make slurm-test` (workflow/slurm/cluster.py conf; next to slurm.conf, mode 600)
AuthType=auth/munge
AuthInfo=socket={s}/run/munge.socket
DbdHost=localhost
DbdPort={ports['slurmdbd']}
SlurmUser=root
LogFile={s}/log/slurmdbd.log
PidFile={s}/run/slurmdbd.pid
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort={ports['mariadb']}
StorageUser={DB_USER}
StoragePass={DB_PASSWORD}
StorageLoc=slurm_acct_db
"""


def write_conf(state: Path, node: dict) -> None:
    state = Path(state)
    for sub in ("run", "log", "spool/slurmctld", "spool/slurmd"):
        (state / sub).mkdir(parents=True, exist_ok=True)
    (state / "run").chmod(0o755)  # munged: its socket's folder must be searchable by all
    (state / "slurm.conf").write_text(slurm_conf(state, node))
    dbd = state / "slurmdbd.conf"
    dbd.write_text(slurmdbd_conf(state))
    dbd.chmod(0o600)  # slurmdbd refuses a readable one (it holds the database password)
    env = state / "env.sh"  # sourced by slurm_test.sh
    env.write_text(f"NODE={node['NodeName']}\nCLUSTER={CLUSTER}\n"
                   + "".join(f"PORT_{k.upper()}={v}\n" for k, v in PORTS.items())
                   + f"DB_USER={DB_USER}\nDB_PASSWORD={DB_PASSWORD}\n")


# --- profile ----------------------------------------------------------------------------------

def declared_mem(root: Path = ROOT) -> dict:
    """{rule: mem_mb} the rules declare (workflow/tools/size_resources.py's reader)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(
        "size_resources", root / "workflow" / "tools" / "size_resources.py")
    sizing = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sizing)
    rules = sizing.parse_rules(sizing.workflow_files(root))
    return {name: int(r["resources"]["mem_mb"]) for name, r in rules.items()
            if r["resources"].get("mem_mb", "").isdigit()}


def write_profile(out: Path, account: str, partition: str, extra: dict | None = None,
                  max_mem: int | None = None) -> Path:
    """``out/config.yaml``: the workflow profile with ``slurm_account`` / ``slurm_partition``
    added to its default-resources, as README "On a cluster" tells a user to do. ``max_mem``
    (MB): rules that declare more get this (set-resources), so that a small test node can run
    them (SLURM rejects a job that asks for more memory than a node has)."""
    import yaml
    profile = yaml.safe_load(PROFILE.read_text())
    resources = dict(profile.get("default-resources") or {})
    resources.update({"slurm_account": account, "slurm_partition": partition})
    profile["default-resources"] = resources
    if max_mem:
        capped = {rule: {"mem_mb": max_mem} for rule, mem in sorted(declared_mem().items())
                  if mem > max_mem}
        if capped:
            profile["set-resources"] = {**(profile.get("set-resources") or {}), **capped}
    profile.update(extra or {})
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "config.yaml"
    path.write_text(f"# {PROFILE.relative_to(ROOT)} with the account and partition of the "
                    f"test cluster (workflow/slurm/cluster.py profile)\n"
                    + yaml.safe_dump(profile, sort_keys=False))
    return path


# --- the project copy -------------------------------------------------------------------------

def project_files(root: Path = ROOT) -> list:
    """The project's files: tracked and untracked-but-not-ignored (as `make check` copies)."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others",
                             "--exclude-standard"], cwd=root, check=True,
                            capture_output=True).stdout.decode()
    return [f for f in listed.split("\0")
            if f and not f.startswith("build/") and (root / f).is_file()]


def copy_project(dest: Path, root: Path = ROOT) -> str:
    """Copy the project's files into ``dest`` and make it a git repository at the project's
    current commit (objects shared with the project's, ``.git/objects/info/alternates``; the
    index that commit's tree, so uncommitted changes copied along show as ``-dirty``). Every
    result records ``git_revision`` (wbto.provenance): without its own repository a copy under
    build/ would report the live HEAD of the enclosing project, which moves when someone commits
    during the test. Returns the commit."""
    dest = Path(dest)
    if dest.exists():
        shutil.rmtree(dest)
    files = project_files(root)
    for rel in files:
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(root / rel, dest / rel)
    git = lambda *a, cwd=root: subprocess.run(["git", *a], cwd=cwd, check=True,  # noqa: E731
                                              capture_output=True, text=True).stdout.strip()
    head = git("rev-parse", "HEAD")
    objects = Path(git("rev-parse", "--path-format=absolute", "--git-common-dir")) / "objects"
    git("init", "-q", cwd=dest)
    (dest / ".git" / "objects" / "info" / "alternates").write_text(f"{objects}\n")
    git("reset", "-q", head, cwd=dest)  # HEAD and index at the commit; the files stay as copied
    return head


# --- checks -----------------------------------------------------------------------------------

SUBMITTED = re.compile(r"has been submitted with SLURM jobid (\d+)")
RULE_OF_JOB = re.compile(r"^(?:local)?rule (\w+):")


def submitted_jobs(log_text: str) -> list:
    """SLURM job ids of the "Job N has been submitted with SLURM jobid M" lines."""
    return SUBMITTED.findall(log_text)


def job_count(log_text: str) -> int | None:
    """The ``total`` of Snakemake's "Job stats" table (every job of the run), or None."""
    m = re.search(r"^total\s+(\d+)\s*$", log_text, re.M)
    return int(m.group(1)) if m else None


def local_jobs(log_text: str) -> list:
    """Rules of the jobs Snakemake ran on this host ("localrule NAME:" blocks)."""
    return re.findall(r"^localrule (\w+):", log_text, re.M)


def sacct_rows(run_uuid: str) -> list:
    """[{JobIDRaw, JobName, State, ExitCode, Comment, Elapsed, MaxRSS}] of the jobs named
    ``run_uuid`` (the plugin names every job of a run with its run id; -X: the allocation)."""
    fields = ["JobIDRaw", "JobName%60", "State", "ExitCode", "Comment%80", "Elapsed", "NodeList"]
    out = subprocess.run(["sacct", "-X", "--parsable2", "--noheader", "--starttime",
                          "now-2days", "--name", run_uuid,
                          "--format=" + ",".join(fields)],
                         check=True, capture_output=True, text=True).stdout
    names = [f.split("%")[0] for f in fields]
    return [dict(zip(names, line.split("|"))) for line in out.splitlines() if line.strip()]


def rule_of_comment(comment: str) -> str:
    """The rule of a plugin job comment ('rule_solve_wildcards_...')."""
    m = re.match(r"rule_(\w+?)(?:_wildcards_.*)?$", comment)
    return m.group(1) if m else comment


def check_sacct(run_uuid: str, log_text: str) -> tuple:
    """(failures, rows, summary): every job the run submitted is in sacct, named with the run
    id, COMPLETED with exit code 0:0; as many as the run's non-local jobs."""
    rows = sacct_rows(run_uuid)
    submitted = submitted_jobs(log_text)
    total, local = job_count(log_text), local_jobs(log_text)
    failures = []
    if not submitted:
        failures.append("the run submitted no SLURM job (no 'submitted with SLURM jobid' line)")
    by_id = {r["JobIDRaw"]: r for r in rows}
    for jid in submitted:
        if jid not in by_id:
            failures.append(f"SLURM job {jid}: submitted but not in sacct")
    for r in rows:
        if r["State"] != "COMPLETED" or r["ExitCode"] != "0:0":
            failures.append(f"SLURM job {r['JobIDRaw']} ({r['Comment']}): {r['State']} "
                            f"exit {r['ExitCode']}")
    if total is not None and len(rows) < total - len(local):
        failures.append(f"sacct lists {len(rows)} jobs of run {run_uuid}, the run had "
                        f"{total} jobs ({len(local)} local)")
    states = {}
    for r in rows:
        states[r["State"]] = states.get(r["State"], 0) + 1
    rules = {}
    for r in rows:
        rule = rule_of_comment(r["Comment"])
        rules[rule] = rules.get(rule, 0) + 1
    summary = {"run_uuid": run_uuid, "sacct_jobs": len(rows), "submitted": len(submitted),
               "snakemake_jobs": total, "local_jobs": len(local), "states": states,
               "rules": rules}
    return failures, rows, summary


def output_files(run: Path) -> dict:
    """{relative path: file} of the outputs of a run (OUTPUT_DIRS)."""
    run = Path(run)
    files = {}
    for d in OUTPUT_DIRS:
        for p in sorted((run / d).rglob("*")) if (run / d).is_dir() else []:
            if p.is_file():
                files[p.relative_to(run).as_posix()] = p
    return files


def sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def compare_runs(a: Path, b: Path) -> tuple:
    """(failures, summary): the same output files in both runs, byte for byte."""
    fa, fb = output_files(a), output_files(b)
    failures = [f"{rel}: only in {a}" for rel in sorted(set(fa) - set(fb))]
    failures += [f"{rel}: only in {b}" for rel in sorted(set(fb) - set(fa))]
    same, nbytes, kinds = 0, 0, {}
    for rel in sorted(set(fa) & set(fb)):
        da, db = fa[rel].read_bytes(), fb[rel].read_bytes()
        if da != db:
            first = next((i for i, (x, y) in enumerate(zip(da, db)) if x != y),
                         min(len(da), len(db)))
            failures.append(f"{rel}: differs ({len(da)} vs {len(db)} bytes, first difference "
                            f"at byte {first})")
            continue
        same += 1
        nbytes += len(da)
        ext = Path(rel).suffix or "(none)"
        kinds[ext] = kinds.get(ext, 0) + 1
    if not fa:
        failures.append(f"no output files in {a}")
    return failures, {"files": len(set(fa) | set(fb)), "identical": same, "bytes": nbytes,
                      "by_type": kinds}


def check_failure(cluster_log: str, local_log: str, rule: str, log_path: str) -> list:
    """A failed job is reported on the cluster as in a local run: 'Error in rule RULE', the
    rule's log file named, and (cluster) the SLURM job's log file, which exists."""
    failures = []
    for label, text in (("cluster", cluster_log), ("local", local_log)):
        if f"Error in rule {rule}:" not in text:
            failures.append(f"{label} run: no 'Error in rule {rule}:'")
        if log_path not in text:
            failures.append(f"{label} run: the rule's log {log_path} is not named")
    m = re.search(r"SLURM-job '(\d+)' failed, SLURM status is: '(\w+)'", cluster_log)
    if not m:
        failures.append("cluster run: no \"SLURM-job '...' failed\" line with the SLURM state")
    slurm_logs = re.findall(r"(\S*slurm_logs/\S+\.log)", cluster_log)
    if not slurm_logs:
        failures.append("cluster run: the SLURM log of the failed job is not named")
    return failures


# --- command line -----------------------------------------------------------------------------

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("conf")
    p.add_argument("state")
    p.add_argument("--cpus", type=int)
    p.add_argument("--mem", type=int, help="MB")
    p.add_argument("--node")
    p = sub.add_parser("profile")
    p.add_argument("out")
    p.add_argument("--account", default=CLUSTER)
    p.add_argument("--partition", default=CLUSTER)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="another top-level profile entry (an int when it is one)")
    p.add_argument("--max-mem", type=int, help="MB: at most this mem_mb for any rule")
    p = sub.add_parser("copy")
    p.add_argument("dest")
    p = sub.add_parser("submitted")
    p.add_argument("log")
    p = sub.add_parser("sacct")
    p.add_argument("run_uuid")
    p.add_argument("log")
    p.add_argument("--json")
    p = sub.add_parser("compare")
    p.add_argument("a")
    p.add_argument("b")
    p.add_argument("--json")
    p = sub.add_parser("failure")
    p.add_argument("cluster_log")
    p.add_argument("local_log")
    p.add_argument("rule")
    p.add_argument("log_path")
    args = ap.parse_args(argv)

    if args.cmd == "conf":
        if args.cpus or args.mem:
            import socket
            node = node_from(args.cpus, args.mem, args.node or socket.gethostname().split(".")[0])
        else:
            node = parse_node(subprocess.run(["slurmd", "-C"], check=True, capture_output=True,
                                             text=True).stdout)
            if args.node:
                node["NodeName"] = args.node
        write_conf(Path(args.state), node)
        print(node_line(node))
        return 0
    if args.cmd == "profile":
        extra = {}
        for item in args.set:
            k, v = item.split("=", 1)
            extra[k] = int(v) if v.isdigit() else v
        print(write_profile(Path(args.out), args.account, args.partition, extra, args.max_mem))
        return 0
    if args.cmd == "copy":
        head = copy_project(Path(args.dest))
        print(f"{len(project_files())} files -> {args.dest} (git {head[:10]})")
        return 0
    if args.cmd == "submitted":
        print("\n".join(submitted_jobs(Path(args.log).read_text())))
        return 0
    if args.cmd == "sacct":
        failures, rows, summary = check_sacct(args.run_uuid, Path(args.log).read_text())
        print("JobID|State|ExitCode|Elapsed|Rule (sacct Comment)")
        for r in rows:
            print(f"{r['JobIDRaw']}|{r['State']}|{r['ExitCode']}|{r['Elapsed']}|"
                  f"{rule_of_comment(r['Comment'])}")
        print(f"sacct: {summary['sacct_jobs']} jobs named {args.run_uuid}, states "
              f"{summary['states']}; Snakemake: {summary['snakemake_jobs']} jobs, "
              f"{summary['submitted']} submitted, {summary['local_jobs']} local")
        if args.json:
            Path(args.json).write_text(json.dumps({**summary, "rows": rows}, indent=1))
        for f in failures:
            print("FAIL sacct: " + f, file=sys.stderr)
        return 1 if failures else 0
    if args.cmd == "compare":
        failures, summary = compare_runs(Path(args.a), Path(args.b))
        print(f"compared {summary['files']} output files: {summary['identical']} "
              f"byte-identical, {summary['bytes']} bytes; by type {summary['by_type']}")
        if args.json:
            Path(args.json).write_text(json.dumps(summary, indent=1))
        for f in failures:
            print("FAIL compare: " + f, file=sys.stderr)
        return 1 if failures else 0
    if args.cmd == "failure":
        failures = check_failure(Path(args.cluster_log).read_text(),
                                 Path(args.local_log).read_text(), args.rule, args.log_path)
        for f in failures:
            print("FAIL failure report: " + f, file=sys.stderr)
        return 1 if failures else 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
