#!/usr/bin/env bash
# A real Slurm run of scripts/slurm/submit.sh on a single-node cluster started here:
# munged, slurmctld and slurmd on loopback, with their configuration, keys, state and
# logs in a temporary directory and ports of their own. It submits a 4-task array of a
# small experiment and its merge job, waits for the merge, and compares the merged
# trials with a single-process run of the same experiment. Then a task that fails
# (its shard directory holds a broken database) keeps the merge job from running
# (afterok); the task is resubmitted alone with --tasks and the new merge equals the
# single-process run again. Every daemon started here is stopped by its pid.
#
#   tests/slurm/test_slurm.sh GRADCOMP_EXE SOURCE_DIR
#
# Needs root (the daemons run as root, and Slurm and MUNGE are installed from Debian's
# packages when missing). When the cluster cannot start, it says why and fails.
set -euo pipefail

[ $# -eq 2 ] || { echo "usage: tests/slurm/test_slurm.sh GRADCOMP_EXE SOURCE_DIR" >&2; exit 2; }
exe="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
src="$(cd "$2" && pwd)"
say() { echo "test_slurm: $*"; }
fail() { echo "test_slurm: FAIL: $*" >&2; exit 1; }

[ "$(id -u)" -eq 0 ] || fail "needs root, to install slurm-wlm and munge and to run slurmd (run as root, as CI does)"
"$src/scripts/install-deps.sh" --slurm || fail "could not install slurm-wlm and munge"
for c in munged slurmctld slurmd sbatch scontrol sinfo scancel; do
  command -v "$c" >/dev/null || fail "$c not found after installing slurm-wlm and munge"
done

tmp="$(mktemp -d /tmp/gradcomp-slurm.XXXXXX)"
chmod 755 "$tmp"
pids=()
our_conf=""  # set once SLURM_CONF points at this test's cluster
cleanup() {
  local rc=$?
  if [ -n "$our_conf" ]; then
    # Jobs still queued or running on our cluster (after a failure) end first, so that
    # no job step outlives the daemons.
    export SLURM_CONF="$our_conf"
    timeout 10 squeue -h -o %i 2>/dev/null | xargs -r timeout 10 scancel 2>/dev/null || true
    for _ in $(seq 40); do [ -z "$(timeout 5 squeue -h 2>/dev/null)" ] && break; sleep 0.25; done
  fi
  if [ ${#pids[@]} -gt 0 ]; then
    for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
    for pid in "${pids[@]}"; do
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      kill -KILL "$pid" 2>/dev/null || true
      wait "$pid" 2>/dev/null || true
    done
  fi
  if [ $rc -ne 0 ]; then
    for f in "$tmp"/log/*.log "$tmp"/study/logs/*; do
      [ -f "$f" ] && { echo "--- $f (last lines)"; tail -n 15 "$f"; }
    done
  fi
  rm -rf "$tmp"
  exit $rc
}
trap cleanup EXIT

mkdir -p "$tmp/munge" "$tmp/state" "$tmp/spool" "$tmp/log"
chmod 700 "$tmp/munge"

# Two free TCP ports on loopback for slurmctld and slurmd.
read -r ctld_port slurmd_port < <(/usr/bin/python3 -c '
import socket
a, b = socket.socket(), socket.socket()
a.bind(("127.0.0.1", 0)); b.bind(("127.0.0.1", 0))
print(a.getsockname()[1], b.getsockname()[1])')

# MUNGE, with its own key and socket.
mungekey --create --keyfile="$tmp/munge/munge.key" 2>/dev/null ||
  dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 2>/dev/null
chmod 400 "$tmp/munge/munge.key"
sock="$tmp/munge/munge.socket"
munged --foreground --force --key-file="$tmp/munge/munge.key" --socket="$sock" \
  --pid-file="$tmp/munge/munged.pid" --log-file="$tmp/log/munged.log" --seed-file="$tmp/munge/munged.seed" \
  >"$tmp/log/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [ -S "$sock" ] && break; sleep 0.1; done
[ -S "$sock" ] || fail "munged did not start: $(tail -n 5 "$tmp/log/munged.out")"
munge --socket="$sock" -n | unmunge --socket="$sock" >/dev/null || fail "munged does not answer on $sock"

host="$(hostname -s)"
cat >"$tmp/slurm.conf" <<EOF
ClusterName=gradcomp-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/builtin
SchedulerParameters=sched_interval=2
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
MinJobAge=600
NodeName=$host NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$tmp/slurm.conf"
our_conf="$SLURM_CONF"

slurmctld -D -i -f "$SLURM_CONF" >"$tmp/log/slurmctld.out" 2>&1 &
ctld_pid=$!
pids+=("$ctld_pid")
slurmd -D -f "$SLURM_CONF" >"$tmp/log/slurmd.out" 2>&1 &
slurmd_pid=$!
pids+=("$slurmd_pid")
state=""
for _ in $(seq 120); do
  state="$(sinfo -h -n "$host" -o %T 2>/dev/null || true)"
  [ "$state" = "idle" ] && break
  kill -0 "$ctld_pid" 2>/dev/null || fail "slurmctld (pid $ctld_pid) exited while starting: $(tail -n 3 "$tmp/log/slurmctld.out")"
  kill -0 "$slurmd_pid" 2>/dev/null || fail "slurmd (pid $slurmd_pid) exited while starting: $(tail -n 3 "$tmp/log/slurmd.out")"
  sleep 0.5
done
[ "$state" = "idle" ] || fail "the node did not become idle (state '${state:-none}'): slurmctld or slurmd cannot start here"
say "cluster up: slurmctld :$ctld_port, slurmd :$slurmd_port, node $host idle"

# A small experiment: 2 sweep points x 4 repetitions = 8 trials, 3 estimators, both modes.
cat >"$tmp/small.toml" <<'EOF'
name = "slurm-small"
seed = 5
repetitions = 4

[array]
layout = "trirectangular"
baseline_m = 1.0

[vehicle]
preset = "lv2013"

[[target]]
position_m = [0.0, 0.0, 30.0]
moment_Am2 = [20000.0, 10000.0, 50000.0]

[trajectory]
kind = "random_attitude"
spread_m = 4.0

[noise]
sigma_nT = 0.5

[calibration]
mode = ["constraint", "reference"]
samples = 40
test_samples = 40
bounds = "paper"

[estimators]
names = ["lls", "ga", "nlopt:LD_LBFGS"]
[estimators.ga]
generations = 300

[sweep]
"calibration.bounds" = ["paper", "none"]
EOF

# Waits for job $1 to end; prints its final state.
job_state() { scontrol show job -o "$1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -n 1; }
wait_job() {
  local s=""
  for _ in $(seq 600); do
    s="$(job_state "$1")"
    case "$s" in COMPLETED|FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|BOOT_FAIL|DEADLINE) echo "$s"; return;; esac
    sleep 0.5
  done
  echo "${s:-UNKNOWN}"
}
same_trials() {
  /usr/bin/python3 - "$1" "$2" <<'EOF'
import csv, sys
def rows(path):
    with open(path, newline="") as f:
        r = list(csv.reader(f))
    i = r[0].index("solve_s")
    return [x[:i] + x[i + 1:] for x in r]
a, b = rows(sys.argv[1]), rows(sys.argv[2])
if a != b:
    print(f"trials differ: {sys.argv[1]} ({len(a)} rows) vs {sys.argv[2]} ({len(b)} rows)")
    sys.exit(1)
print(f"{len(a) - 1} trial rows equal (solve_s aside)")
EOF
}

"$exe" run "$tmp/small.toml" --out "$tmp/single" --quiet --threads 1 || fail "single-process run failed"

cd "$tmp"
GRADCOMP="$exe" "$src/scripts/slurm/submit.sh" --out "$tmp/study" small.toml 4 --time=10 --cpus-per-task=1 \
  | tee "$tmp/submit.out" || fail "submit.sh failed"
array_id="$(sed -n 's/^array job \([0-9]*\):.*/\1/p' "$tmp/submit.out")"
merge_id="$(sed -n 's/^merge job \([0-9]*\):.*/\1/p' "$tmp/submit.out")"
[ -n "$array_id" ] && [ -n "$merge_id" ] || fail "submit.sh printed no job ids"
grep -q "Dependency=afterok:${array_id}" <(scontrol show job -o "$merge_id") ||
  [ "$(job_state "$merge_id")" = COMPLETED ] || fail "merge job $merge_id does not depend on afterok:$array_id"
state="$(wait_job "$merge_id")"
[ "$state" = COMPLETED ] || fail "merge job $merge_id ended $state"
for i in 1 2 3 4; do
  s="$(job_state "${array_id}_$i")"
  [ "$s" = COMPLETED ] || fail "array task $i ended ${s:-unknown}"
  [ -f "$tmp/study/shards/$i/results.sqlite" ] || fail "shard $i wrote no database"
done
grep -q '"merged_from"' "$tmp/study/manifest.json" || fail "the merge wrote no manifest"
same_trials "$tmp/single/trials.csv" "$tmp/study/trials.csv" || fail "merged trials differ from the single-process run"
say "array $array_id (4 tasks) and merge $merge_id completed; merged trials equal the single-process run"

# A failed task: shard 3's directory holds a broken database, so task 3 exits 2 and
# the merge job, waiting for afterok, never runs.
mkdir -p "$tmp/broken/shards/3"
echo "not a database" >"$tmp/broken/shards/3/results.sqlite"
GRADCOMP="$exe" "$src/scripts/slurm/submit.sh" --out "$tmp/broken" small.toml 4 --time=10 | tee "$tmp/submit2.out" ||
  fail "submit.sh failed"
array2="$(sed -n 's/^array job \([0-9]*\):.*/\1/p' "$tmp/submit2.out")"
merge2="$(sed -n 's/^merge job \([0-9]*\):.*/\1/p' "$tmp/submit2.out")"
for i in 1 2 3 4; do
  s="$(wait_job "${array2}_$i")"
  if [ "$i" = 3 ]; then [ "$s" = FAILED ] || fail "task 3 with a broken database ended $s, not FAILED"
  else [ "$s" = COMPLETED ] || fail "task $i ended $s"; fi
done
reason=""
for _ in $(seq 60); do
  reason="$(scontrol show job -o "$merge2" | sed -n 's/.*Reason=\([A-Za-z_]*\).*/\1/p')"
  [ "$reason" = DependencyNeverSatisfied ] && break
  sleep 0.5
done
[ "$(job_state "$merge2")" = PENDING ] && [ "$reason" = DependencyNeverSatisfied ] ||
  fail "merge job $merge2 after a failed task: state $(job_state "$merge2"), reason $reason"
[ ! -f "$tmp/broken/trials.csv" ] || fail "a merge ran although task 3 failed"
scancel "$merge2"
grep -q "not a gradcomp run database" "$tmp"/broken/logs/shard-3-job-*.out || fail "task 3's log does not say why it failed"
say "task 3 failed (broken database) and merge $merge2 waited (DependencyNeverSatisfied)"

# Fixed, then task 3 alone and a new merge.
rm -f "$tmp/broken/shards/3/results.sqlite"
GRADCOMP="$exe" "$src/scripts/slurm/submit.sh" --tasks 3 --out "$tmp/broken" small.toml 4 --time=10 \
  | tee "$tmp/submit3.out" || fail "submit.sh --tasks 3 failed"
array3="$(sed -n 's/^array job \([0-9]*\):.*/\1/p' "$tmp/submit3.out")"
merge3="$(sed -n 's/^merge job \([0-9]*\):.*/\1/p' "$tmp/submit3.out")"
s="$(wait_job "$merge3")"
[ "$s" = COMPLETED ] || fail "merge job $merge3 after resubmitting task 3 ended $s"
[ "$(job_state "${array3}_3")" = COMPLETED ] || fail "resubmitted task 3 did not complete"
same_trials "$tmp/single/trials.csv" "$tmp/broken/trials.csv" || fail "trials after the resubmission differ"
say "task 3 resubmitted alone (array $array3), merge $merge3: trials equal the single-process run"
say "PASS"
