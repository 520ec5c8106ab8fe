#!/usr/bin/env bash
# `make slurm-test`: run a small part of the pipeline on a real SLURM (one node: this machine)
# through snakemake-executor-plugin-slurm and check it against a local run.
#
#   1. installs what is missing (as root, Debian/apt): slurmctld slurmd slurm-client slurmdbd
#      munge mariadb-server (sacct, which the plugin queries job states with, needs the
#      accounting: slurmdbd + MariaDB);
#   2. writes slurm.conf / slurmdbd.conf for one node with this machine's CPUs and memory
#      (`slurmd -C`; workflow/slurm/cluster.py conf) into build/slurm/state/ (SLURM_CONF points
#      there; nothing in /etc; /run/slurm/conf links there while it runs, see link_conf), starts
#      munged, MariaDB, slurmdbd (cluster, account, user via sacctmgr), slurmctld and slurmd,
#      waits for the node to be idle;
#   3. copies the project (git's files) to build/slurm/cluster-run and build/slurm/local-run and
#      builds TARGETS (workflow/slurm/config.yaml: Talos, jump_vertical, both solver modes, the
#      pd controller) in the first with `--workflow-profile` (workflow/profiles/slurm + the test
#      cluster's account and partition) and in the second locally with --cores 2;
#   4. checks: sacct lists every job the run submitted (job name = the plugin's run id),
#      COMPLETED, as many as the run's non-local jobs; every output file of both runs is
#      byte-identical; a failing job (a corrupt input, in throwaway copies) makes Snakemake exit
#      non-zero naming the rule's log on the cluster as locally (and the SLURM log, state FAILED);
#   5. stops the daemons it started (also on failure or Ctrl-C) and prints a summary
#      (build/slurm/summary.json).
#
# Exit status: 0 passed, 1 a check failed, 2 cannot run here (SLURM missing and not root / no
# apt-get; tests/test_slurm.py skips then). Run as root. Takes 4.5 min on 2 cores (5.5 min
# with the apt install).
#
#   workflow/slurm/slurm_test.sh --up     only start the cluster and leave it running (then
#                                         export SLURM_CONF=build/slurm/state/slurm.conf)
#   workflow/slurm/slurm_test.sh --down   stop the daemons of --up
set -euo pipefail
MODE=${1:-test}
case $MODE in test|--up|--down) ;; *) echo "usage: $0 [--up|--down]" >&2; exit 2;; esac
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
ROOT=$PWD
PYTHON=${PYTHON:-.venv/bin/python}
PYTHON=$(cd "$(dirname "$PYTHON")" && pwd)/$(basename "$PYTHON")  # absolute, not resolved: the venv
SNAKEMAKE=$(dirname "$PYTHON")/snakemake
OUT=$ROOT/build/slurm
STATE=$OUT/state
# munged wants every folder above its socket searchable by all (o+x); a checkout in a private
# folder (mktemp -d makes it 700) is not: the state then goes to root's /run (a tmpfs), one
# folder per checkout
searchable() {
  local d
  d=$(cd "$1" && pwd)
  while [ "$d" != / ]; do
    [ $(( 0$(stat -c %a "$d") & 1 )) -ne 0 ] || return 1
    d=$(dirname "$d")
  done
}
mkdir -p "$OUT"
if ! searchable "$OUT"; then
  STATE=/run/wbto-slurm-test/$(printf %s "$ROOT" | sha256sum | cut -c1-12)
  echo "slurm-test: $OUT is not searchable by all (munged needs it): state in $STATE"
fi
CONFIG=workflow/slurm/config.yaml
T0=$(date +%s)

TARGETS=(
  thesis/generated/chapter3/modes_table.tex
  figures/chapter5/talos/jump_vertical/{joint_states,joint_torques,contact_wrenches}{,_constrained}.pdf
  figures/chapter5/talos/jump_vertical/{stability,snapshots}{,_constrained}.pdf
  data/checks/talos/jump_vertical/{penalty,constrained}.json
  thesis/generated/chapter5/jump_vertical_table.tex
  figures/chapter6/talos/jump_vertical/{mujoco_tracking,base_motion}.pdf
  thesis/generated/chapter6/validation_table.tex
)
# the failure check: this target's job, with a corrupt input
FAIL_TARGET=data/checks/talos/jump_vertical/penalty.json
FAIL_RULE=check_physics
FAIL_LOG=logs/check_physics/talos/jump_vertical/penalty.log
FAIL_INPUT=data/solutions/talos/jump_vertical/penalty.npz

say() { echo "slurm-test: $*"; }
die() { echo "slurm-test: FAIL: $*" >&2; exit 1; }
cannot() { echo "slurm-test: SKIP: $*" >&2; exit 2; }
elapsed() { local s=$(( $(date +%s) - $1 )); printf '%d min %02d s' $((s / 60)) $((s % 60)); }

# --- 1. packages --------------------------------------------------------------------------------
PACKAGES=(slurmctld slurmd slurm-client slurmdbd munge mariadb-server)
COMMANDS=(slurmctld slurmd sbatch srun sacct sacctmgr sinfo scontrol scancel slurmdbd munged munge
          mariadbd mariadb-install-db mariadb-admin mariadb)
missing=()
for c in "${COMMANDS[@]}"; do command -v "$c" >/dev/null 2>&1 || missing+=("$c"); done
if ((${#missing[@]})) && [ "$MODE" = --down ]; then say "SLURM not installed: nothing to stop"; exit 0; fi
mkdir -p "$OUT"
if ((${#missing[@]})); then
  if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1; then
    cannot "SLURM not installed (missing: ${missing[*]}) and not root with apt-get:" \
           "run \`make slurm-test\` as root to install and test it"
  fi
  say "installing ${PACKAGES[*]} (missing: ${missing[*]})"
  t=$(date +%s)
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q --no-install-recommends "${PACKAGES[@]}" >"$OUT/apt.log" 2>&1 \
    || { apt-get update -q >>"$OUT/apt.log" 2>&1 \
         && apt-get install -y -q --no-install-recommends "${PACKAGES[@]}" \
              >>"$OUT/apt.log" 2>&1; } \
    || die "apt-get install ${PACKAGES[*]} failed (build/slurm/apt.log)"
  say "installed in $(elapsed "$t")"
fi
[ "$(id -u)" = 0 ] || cannot "the test cluster's daemons run as root: run \`make slurm-test\` as root"
"$PYTHON" -c 'import snakemake_executor_plugin_slurm' 2>/dev/null \
  || die "snakemake-executor-plugin-slurm is not installed: make install-slurm (the slurm extra)"

mkdir -p "$OUT"
exec 9>"$OUT/.lock"  # the daemons are started with 9>&- (they must not hold the lock)
flock -n 9 || cannot "another slurm-test is running (lock $OUT/.lock)"

# --- 2. the cluster ---------------------------------------------------------------------------
"$PYTHON" workflow/slurm/cluster.py conf "$STATE" >"$OUT/node.txt"
# shellcheck source=/dev/null
source "$STATE/env.sh"
export SLURM_CONF=$STATE/slurm.conf
RUN=$STATE/run
LOG=$STATE/log

pid_of() { [ -s "$RUN/$1.pid" ] && cat "$RUN/$1.pid" 2>/dev/null || true; }
alive() {  # alive NAME PID: PID runs the daemon NAME
  [ -n "$2" ] && kill -0 "$2" 2>/dev/null && tr '\0' ' ' <"/proc/$2/cmdline" 2>/dev/null | grep -q "$1"
}
stop_one() {  # stop_one PIDFILE-NAME PROGRAM: TERM (then KILL after 15 s) the daemon we started
  local pid; pid=$(pid_of "$1")
  alive "$2" "$pid" || return 0
  kill "$pid" 2>/dev/null || true
  for _ in $(seq 60); do alive "$2" "$pid" || return 0; sleep 0.25; done
  kill -9 "$pid" 2>/dev/null || true
}
# Inside a job, snakemake-executor-plugin-slurm-jobstep (0.6.1) starts the rule with srun in an
# environment without SLURM_CONF (it drops every SLURM_* variable but the job's ids), so that srun
# reads a default place: /etc/slurm/slurm.conf, else /run/slurm/conf/slurm.conf (where a
# configless slurmd caches the configuration). While the test cluster runs, /run/slurm/conf links
# to build/slurm/state (removed again on exit; nothing is written to /etc).
RUN_CONF=/run/slurm/conf
stale_link() {  # stale_link TARGET: TARGET is another checkout's test-cluster state, all daemons gone
  case $1 in */build/slurm/state|/run/wbto-slurm-test/*) ;; *) return 1;; esac
  local pair pid
  for pair in slurmctld:slurmctld slurmd:slurmd slurmdbd:slurmdbd mysqld:mariadbd munged:munged; do
    pid=$(cat "$1/run/${pair%%:*}.pid" 2>/dev/null || true)
    alive "${pair#*:}" "$pid" && return 1
  done
  return 0
}
link_conf() {
  if [ -e /etc/slurm/slurm.conf ]; then
    cannot "/etc/slurm/slurm.conf exists (a SLURM of this machine): srun inside the test's jobs" \
           "would use it instead of the test cluster's build/slurm/state/slurm.conf"
  fi
  if [ -e "$RUN_CONF" ] || [ -L "$RUN_CONF" ]; then
    local target; target=$(readlink "$RUN_CONF" || true)
    if [ "$target" != "$STATE" ]; then
      stale_link "$target" \
        || cannot "$RUN_CONF exists (a configless slurmd of this machine, or the test cluster of" \
                  "another checkout, still running): not replacing it"
      say "replacing $RUN_CONF -> $target (left by an interrupted slurm-test; none of its daemons runs)"
    fi
  fi
  mkdir -p "$(dirname "$RUN_CONF")"
  ln -sfn "$STATE" "$RUN_CONF"
}
unlink_conf() {
  if [ -L "$RUN_CONF" ] && [ "$(readlink "$RUN_CONF")" = "$STATE" ]; then
    rm -f "$RUN_CONF"; rmdir "$(dirname "$RUN_CONF")" 2>/dev/null || true
  fi
}
stop_daemons() {
  if alive slurmctld "$(pid_of slurmctld)"; then scancel --user=root 2>/dev/null || true; fi
  stop_one slurmd slurmd
  stop_one slurmctld slurmctld
  stop_one slurmdbd slurmdbd
  stop_one mysqld mariadbd
  stop_one munged munged
  unlink_conf
}
on_exit() {
  local rc=$?
  stop_daemons
  say "daemons stopped ($(elapsed "$T0") in all; exit $rc)"
}
stop_daemons  # left over by an interrupted run or by --up (pid files in build/slurm/state/run)
if [ "$MODE" = --down ]; then say "daemons stopped"; exit 0; fi
trap on_exit EXIT
trap 'exit 130' INT TERM
link_conf
for port in "$PORT_SLURMCTLD" "$PORT_SLURMD" "$PORT_SLURMDBD" "$PORT_MARIADB"; do
  "$PYTHON" - "$port" <<'EOF' || cannot "port $port is in use (workflow/slurm/cluster.py PORTS)"
import socket, sys
s = socket.socket(); s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
s.bind(("0.0.0.0", int(sys.argv[1]))); s.close()
EOF
done
wait_for() {  # wait_for SECONDS WHAT COMMAND...: until COMMAND succeeds
  local t=$1 what=$2; shift 2
  for _ in $(seq $((t * 4))); do "$@" >/dev/null 2>&1 && return 0; sleep 0.25; done
  die "$what did not come up within $t s (logs: $LOG/)"
}
T_CLUSTER=$(date +%s)

mkdir -p "$STATE/munge" && chmod 700 "$STATE/munge"
if [ ! -s "$STATE/munge/munge.key" ]; then
  dd if=/dev/urandom of="$STATE/munge/munge.key" bs=1024 count=1 status=none
  chmod 400 "$STATE/munge/munge.key"
fi
munged --key-file="$STATE/munge/munge.key" --socket="$RUN/munge.socket" \
  --pid-file="$RUN/munged.pid" --log-file="$LOG/munged.log" --seed-file="$STATE/munge/munged.seed" \
  9>&- || die "munged did not start ($LOG/munged.log)"
munge -S "$RUN/munge.socket" -n | unmunge -S "$RUN/munge.socket" >/dev/null \
  || die "munge credentials do not decode ($LOG/munged.log)"

if [ ! -d "$STATE/mysql/mysql" ]; then
  mariadb-install-db --no-defaults --datadir="$STATE/mysql" --user=root \
    --auth-root-authentication-method=socket --skip-test-db >"$LOG/mariadb-install.log" 2>&1 \
    || die "mariadb-install-db failed ($LOG/mariadb-install.log)"
fi
setsid mariadbd --no-defaults --datadir="$STATE/mysql" --socket="$RUN/mysqld.sock" \
  --pid-file="$RUN/mysqld.pid" --port="$PORT_MARIADB" --bind-address=127.0.0.1 --user=root \
  --skip-name-resolve --log-error="$LOG/mariadb.log" --innodb-buffer-pool-size=128M \
  --innodb-lock-wait-timeout=900 </dev/null >/dev/null 2>&1 9>&- &
MYSQL=(mariadb --no-defaults -S "$RUN/mysqld.sock" -u root)
wait_for 60 MariaDB mariadb-admin --no-defaults -S "$RUN/mysqld.sock" -u root ping
"${MYSQL[@]}" -e "CREATE USER IF NOT EXISTS '$DB_USER'@'127.0.0.1' IDENTIFIED BY '$DB_PASSWORD';
  GRANT ALL ON slurm_acct_db.* TO '$DB_USER'@'127.0.0.1';" || die "MariaDB: cannot create the user"

slurmdbd 9>&- || die "slurmdbd did not start ($LOG/slurmdbd.log)"
wait_for 60 slurmdbd sacctmgr -n list cluster
sacctmgr -n -P list cluster format=cluster | grep -qx "$CLUSTER" \
  || sacctmgr -i add cluster "$CLUSTER" >/dev/null
sacctmgr -n -P list account format=account | grep -qx "$CLUSTER" \
  || sacctmgr -i add account "$CLUSTER" Description="wbto slurm-test" Organization=wbto >/dev/null
[ -n "$(sacctmgr -n -P list assoc cluster="$CLUSTER" account="$CLUSTER" user=root format=user)" ] \
  || sacctmgr -i add user root Account="$CLUSTER" DefaultAccount="$CLUSTER" >/dev/null

slurmctld 9>&- || die "slurmctld did not start ($LOG/slurmctld.log)"
wait_for 60 slurmctld scontrol ping
slurmd -N "$NODE" 9>&- || die "slurmd did not start ($LOG/slurmd.log)"
node_idle() { [ "$(sinfo -h -n "$NODE" -o %T)" = idle ]; }
wait_for 90 "node $NODE (idle)" node_idle
say "cluster up in $(elapsed "$T_CLUSTER"): $(cat "$OUT/node.txt")"
sinfo
if [ "$MODE" = --up ]; then
  trap - EXIT
  say "left running: export SLURM_CONF=$SLURM_CONF; stop with $0 --down"
  exit 0
fi

# --- 3. the runs --------------------------------------------------------------------------------
export OPENBLAS_NUM_THREADS=1
# the profile + the test cluster's account and partition; job states from sacct (the accounting);
# no job asks for more than half the node's memory (two run at a time; a small CI machine)
NODE_MEM=$(grep -o 'RealMemory=[0-9]*' "$OUT/node.txt" | cut -d= -f2)
"$PYTHON" workflow/slurm/cluster.py profile "$OUT/profile" --account "$CLUSTER" \
  --partition "$CLUSTER" --set slurm-init-seconds-before-status-checks=5 \
  --set slurm-status-command=sacct --max-mem $((NODE_MEM / 2)) >/dev/null
# one snapshot of the project for both runs (a commit or an edit in the project meanwhile
# changes neither)
"$PYTHON" workflow/slurm/cluster.py copy "$OUT/cluster-run" >/dev/null
rm -rf "$OUT/local-run" && cp -a "$OUT/cluster-run" "$OUT/local-run"
run_snakemake() {  # run_snakemake DIR LOG ARGS...: Snakemake in DIR (its own src/ first)
  local dir=$1 log=$2; shift 2
  (cd "$dir" && PYTHONPATH="$dir/src${PYTHONPATH:+:$PYTHONPATH}" \
     "$SNAKEMAKE" --configfile="$CONFIG" "$@") >"$log" 2>&1
}

say "cluster run: ${#TARGETS[@]} targets in build/slurm/cluster-run (log build/slurm/cluster-run.log)"
t=$(date +%s)
run_snakemake "$OUT/cluster-run" "$OUT/cluster-run.log" --workflow-profile "$OUT/profile" \
  "${TARGETS[@]}" || { tail -n 40 "$OUT/cluster-run.log" >&2; die "the cluster run failed"; }
T_RUN_CLUSTER=$(( $(date +%s) - t ))
RUN_UUID=$(grep -o 'SLURM run ID: [0-9a-f-]*' "$OUT/cluster-run.log" | head -n1 | awk '{print $4}')
[ -n "$RUN_UUID" ] || die "no 'SLURM run ID' in build/slurm/cluster-run.log: not run by the plugin?"
say "cluster run done in $(elapsed "$t") (run id $RUN_UUID)"

say "local run: the same targets in build/slurm/local-run, --cores 2"
t=$(date +%s)
run_snakemake "$OUT/local-run" "$OUT/local-run.log" --cores 2 "${TARGETS[@]}" \
  || { tail -n 40 "$OUT/local-run.log" >&2; die "the local run failed"; }
T_RUN_LOCAL=$(( $(date +%s) - t ))
say "local run done in $(elapsed "$t")"

# --- 4. checks ----------------------------------------------------------------------------------
failed=0
say "sacct: the jobs of run $RUN_UUID"
"$PYTHON" workflow/slurm/cluster.py sacct "$RUN_UUID" "$OUT/cluster-run.log" \
  --json "$OUT/sacct.json" | tee "$OUT/sacct.txt" || failed=1
say "outputs: cluster-run vs local-run"
"$PYTHON" workflow/slurm/cluster.py compare "$OUT/cluster-run" "$OUT/local-run" \
  --json "$OUT/compare.json" | tee "$OUT/compare.txt" || failed=1

say "a failing job ($FAIL_RULE with a corrupt $FAIL_INPUT), on the cluster and locally"
for run in fail-cluster fail-local; do
  rm -rf "${OUT:?}/$run"
  cp -a "$OUT/cluster-run" "$OUT/$run"
  rm -rf "$OUT/$run/.snakemake/slurm_logs" "$OUT/$run/.snakemake/locks"
  truncate -s 200 "$OUT/$run/$FAIL_INPUT"
done
fail_rc=0
run_snakemake "$OUT/fail-cluster" "$OUT/fail-cluster.log" --workflow-profile "$OUT/profile" \
  --force --allowed-rules="$FAIL_RULE" "$FAIL_TARGET" || fail_rc=$?
fail_local_rc=0
run_snakemake "$OUT/fail-local" "$OUT/fail-local.log" --cores 1 \
  --force --allowed-rules="$FAIL_RULE" "$FAIL_TARGET" || fail_local_rc=$?
FAIL_UUID=$(grep -o 'SLURM run ID: [0-9a-f-]*' "$OUT/fail-cluster.log" | head -n1 | awk '{print $4}')
FAIL_STATE=$( [ -n "$FAIL_UUID" ] && sacct -X -n -P --starttime now-1days --name "$FAIL_UUID" \
  -o State | sort -u | paste -sd, || true)
if [ "$fail_rc" = 0 ] || [ "$fail_local_rc" = 0 ]; then
  echo "slurm-test: FAIL: a failing job did not fail the run (cluster exit $fail_rc, local exit" \
       "$fail_local_rc)" >&2; failed=1
fi
if [ "$FAIL_STATE" != FAILED ]; then
  echo "slurm-test: FAIL: the failing job's sacct state is '$FAIL_STATE', not FAILED" >&2; failed=1
fi
"$PYTHON" workflow/slurm/cluster.py failure "$OUT/fail-cluster.log" "$OUT/fail-local.log" \
  "$FAIL_RULE" "$FAIL_LOG" || failed=1
SLURM_FAIL_LOG=$(grep -o '[^ ]*slurm_logs/[^ ]*\.log' "$OUT/fail-cluster.log" | head -n1 || true)
echo "  cluster: exit $fail_rc, sacct $FAIL_STATE; $(grep -m1 -o "Error in rule $FAIL_RULE:" \
  "$OUT/fail-cluster.log" || echo 'no error line'); rule log $FAIL_LOG:" \
  "$(tail -n1 "$OUT/fail-cluster/$FAIL_LOG" 2>/dev/null | cut -c1-160)"
echo "           SLURM log ${SLURM_FAIL_LOG:-none}" \
     "($( [ -n "$SLURM_FAIL_LOG" ] && [ -f "$SLURM_FAIL_LOG" ] && echo exists || echo missing))"
echo "  local:   exit $fail_local_rc; $(grep -m1 -o "Error in rule $FAIL_RULE:" "$OUT/fail-local.log" \
  || echo 'no error line'); rule log: $(tail -n1 "$OUT/fail-local/$FAIL_LOG" 2>/dev/null | cut -c1-160)"
if [ -n "$SLURM_FAIL_LOG" ] && [ ! -f "$SLURM_FAIL_LOG" ]; then
  echo "slurm-test: FAIL: the SLURM log $SLURM_FAIL_LOG does not exist" >&2; failed=1
fi

# --- 5. summary ---------------------------------------------------------------------------------
WALL=$(( $(date +%s) - T0 ))
"$PYTHON" - "$OUT" "$WALL" "$T_RUN_CLUSTER" "$T_RUN_LOCAL" "$failed" "$fail_rc" "$FAIL_STATE" <<'EOF'
import json, sys
from pathlib import Path
out, wall, t_cluster, t_local, failed, fail_rc, fail_state = sys.argv[1:]
sacct = json.loads((Path(out) / "sacct.json").read_text())
comp = json.loads((Path(out) / "compare.json").read_text())
summary = {"passed": failed == "0", "wall_s": int(wall), "cluster_run_s": int(t_cluster),
           "local_run_s": int(t_local), "run_uuid": sacct["run_uuid"],
           "snakemake_jobs": sacct["snakemake_jobs"], "submitted": sacct["submitted"],
           "sacct_jobs": sacct["sacct_jobs"], "sacct_states": sacct["states"],
           "jobs_per_rule": sacct["rules"], "files_compared": comp["files"],
           "files_identical": comp["identical"], "bytes_compared": comp["bytes"],
           "files_by_type": comp["by_type"],
           "failing_job": {"snakemake_exit": int(fail_rc), "sacct_state": fail_state}}
(Path(out) / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
print(f"slurm-test summary: {'PASSED' if summary['passed'] else 'FAILED'} in {int(wall) // 60} min "
      f"{int(wall) % 60:02d} s (cluster run {t_cluster} s, local run {t_local} s)")
print(f"  jobs: {summary['snakemake_jobs']} Snakemake jobs, {summary['submitted']} submitted "
      f"with sbatch, sacct {summary['sacct_jobs']} jobs {summary['sacct_states']}")
print(f"  per rule: {summary['jobs_per_rule']}")
print(f"  outputs: {comp['identical']} of {comp['files']} files byte-identical "
      f"({comp['bytes']} bytes; {comp['by_type']})")
print(f"  failing job: Snakemake exit {fail_rc}, sacct {fail_state}")
EOF
exit "$failed"
