#!/usr/bin/env bash
# Runs an experiment on a Slurm cluster: a job array with one `gradcomp run --shard I/N`
# per task, and a merge job that starts when every task has succeeded
# (--dependency=afterok) and writes the combined run directory.
#
#   scripts/slurm/submit.sh [--out DIR] [--tasks LIST] [--gradcomp PATH]
#                           EXPERIMENT.toml N [sbatch options...]
#
#   --out DIR        the study's directory (default results/<name>): shards in
#                    DIR/shards/I, Slurm logs in DIR/logs, the merged run in DIR itself
#   --tasks LIST     submit only these tasks of the array (Slurm --array syntax, e.g. 3
#                    or 2,5 or 1-3) and a new merge job: how a failed task is rerun
#                    alone. Each task runs with --resume, so a rerun keeps what its
#                    shard already finished and the merge sees one complete split.
#   --gradcomp PATH  the gradcomp executable (default: $GRADCOMP, else
#                    build/release/experiments/gradcomp of this tree, else gradcomp on
#                    PATH). It, the experiment and DIR must be visible from the compute
#                    nodes at the same paths.
#   sbatch options   given to both sbatch calls (e.g. --partition=short --time=2:00:00
#                    --cpus-per-task=4); each shard runs with --threads
#                    $SLURM_CPUS_PER_TASK (1 when unset).
#
# Prints the array and merge job ids; exits 2 on bad usage, before submitting anything.
set -euo pipefail

here="$(cd "$(dirname "$0")/../.." && pwd)"
usage() {
  sed -n '6,7p' "$0" | sed 's/^# \{0,1\}//' >&2
  echo "submit.sh: $1" >&2
  exit 2
}

out="" tasks="" gradcomp="${GRADCOMP:-}"
while [ $# -gt 0 ]; do
  case "$1" in
    --out) [ $# -ge 2 ] || usage "--out needs a directory"; out="$2"; shift 2 ;;
    --tasks) [ $# -ge 2 ] || usage "--tasks needs a list"; tasks="$2"; shift 2 ;;
    --gradcomp) [ $# -ge 2 ] || usage "--gradcomp needs a path"; gradcomp="$2"; shift 2 ;;
    --help|-h) sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    --*) usage "unknown option '$1' (sbatch options go after EXPERIMENT.toml N)" ;;
    *) break ;;
  esac
done
[ $# -ge 2 ] || usage "expected EXPERIMENT.toml and N"
experiment="$1" n="$2"
shift 2
sbatch_opts=("$@")

[ -f "$experiment" ] || usage "$experiment: no such experiment file"
[[ "$n" =~ ^[1-9][0-9]{0,5}$ ]] || usage "N '$n': expected a positive integer (the number of shards)"
if [ -n "$tasks" ] && ! [[ "$tasks" =~ ^[0-9]+(-[0-9]+)?(,[0-9]+(-[0-9]+)?)*$ ]]; then
  usage "--tasks '$tasks': expected task numbers like 3 or 2,5 or 1-3"
fi
if [ -z "$gradcomp" ]; then
  if [ -x "$here/build/release/experiments/gradcomp" ]; then gradcomp="$here/build/release/experiments/gradcomp"
  else gradcomp="$(command -v gradcomp || true)"; fi
fi
[ -n "$gradcomp" ] && [ -x "$gradcomp" ] || usage "no gradcomp executable (build it, or give --gradcomp PATH)"
command -v sbatch >/dev/null || usage "sbatch not found: is this a Slurm submit host?"

gradcomp="$(cd "$(dirname "$gradcomp")" && pwd)/$(basename "$gradcomp")"
experiment="$(cd "$(dirname "$experiment")" && pwd)/$(basename "$experiment")"

# The experiment and its estimator settings are checked here, not on the cluster;
# the plan shows how the shards balance.
if ! plan="$("$gradcomp" run "$experiment" --shard "1/$n" --dry-run)"; then
  echo "submit.sh: $experiment was not submitted" >&2
  exit 2
fi
name="$(printf '%s\n' "$plan" | sed -n '1s/: .*//p')"
[ -n "$out" ] || out="results/$name"
mkdir -p "$out/shards" "$out/logs"
out="$(cd "$out" && pwd)"

q() { printf '%q' "$1"; }
array="${tasks:-1-$n}"
shard_cmd="exec $(q "$gradcomp") run $(q "$experiment") --shard \${SLURM_ARRAY_TASK_ID}/$n"
shard_cmd+=" --out $(q "$out/shards")/\${SLURM_ARRAY_TASK_ID} --resume --threads \${SLURM_CPUS_PER_TASK:-1}"
merge_cmd="exec $(q "$gradcomp") merge"
for i in $(seq 1 "$n"); do merge_cmd+=" $(q "$out/shards/$i")"; done
merge_cmd+=" --out $(q "$out")"

array_id="$(sbatch --parsable --job-name="gradcomp-$name" --array="$array" \
  --output="$out/logs/shard-%a-job-%A.out" "${sbatch_opts[@]}" --wrap "$shard_cmd")"
array_id="${array_id%%;*}"
merge_id="$(sbatch --parsable --job-name="gradcomp-$name-merge" --dependency="afterok:$array_id" \
  --output="$out/logs/merge-job-%j.out" "${sbatch_opts[@]}" --wrap "$merge_cmd")"
merge_id="${merge_id%%;*}"

printf '%s\n' "$plan" | sed 's/^/  /'
echo "array job $array_id: tasks $array of $n shards -> $out/shards (logs: $out/logs)"
echo "merge job $merge_id: after every task succeeds (afterok:$array_id) -> $out"
echo "a failed task I: fix the cause, then: $0 --tasks I --out $out $experiment $n ${sbatch_opts[*]}"
