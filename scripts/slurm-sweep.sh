#!/usr/bin/env bash
# Submit an `emt sweep` to Slurm as a job array (one shard per array task) followed by a dependent merge
# job that joins the shards into DIR/sweep.csv and DIR/sweep.json. See docs/cluster.md.
#
#   scripts/slurm-sweep.sh -n SHARDS -o DIR [--emt PATH] [--jobs N] [--wait] [--sbatch "ARGS"] -- CASE --param KEY=SPEC ...
#
# -n SHARDS   number of array tasks (shards); task K runs `emt sweep ... --shard K/SHARDS`
# -o DIR      the sweep's output folder, on a file system every node sees
# --emt PATH  the emt binary (default: `emt` on PATH, else target/release/emt)
# --jobs N    parallel runs inside each task (default: every core the task sees)
# --wait      block until the merge job has finished, and exit with its status
# --sbatch "ARGS"  extra sbatch arguments for both jobs (partition, time, account ...)
# Everything after `--` goes to `emt sweep` unchanged. Prints the array and merge job ids.
set -euo pipefail
usage() { sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
shards="" dir="" emt="" jobs="" wait=0 extra=""
while [ $# -gt 0 ]; do
  case "$1" in
    -n) shards=${2:-}; shift 2 ;;
    -o) dir=${2:-}; shift 2 ;;
    --emt) emt=${2:-}; shift 2 ;;
    --jobs) jobs=${2:-}; shift 2 ;;
    --wait) wait=1; shift ;;
    --sbatch) extra=${2:-}; shift 2 ;;
    --) shift; break ;;
    -h|--help) usage ;;
    *) echo "slurm-sweep.sh: unknown option $1" >&2; usage ;;
  esac
done
[ $# -gt 0 ] || { echo "slurm-sweep.sh: missing the emt sweep arguments after --" >&2; usage; }
[[ "$shards" =~ ^[1-9][0-9]*$ ]] || { echo "slurm-sweep.sh: -n needs a whole number >= 1, got '$shards'" >&2; exit 2; }
[ -n "$dir" ] || { echo "slurm-sweep.sh: -o DIR is required" >&2; exit 2; }
if [ -z "$emt" ]; then
  emt=$(command -v emt || true)
  [ -n "$emt" ] || emt=$(pwd)/target/release/emt
fi
[ -x "$emt" ] || { echo "slurm-sweep.sh: emt binary '$emt' not found or not executable (cargo build --release)" >&2; exit 2; }
command -v sbatch >/dev/null || { echo "slurm-sweep.sh: sbatch not found: is this a Slurm login node?" >&2; exit 2; }
mkdir -p "$dir/slurm"
dir=$(cd "$dir" && pwd)
emt=$(cd "$(dirname "$emt")" && pwd)/$(basename "$emt")
args=$(printf '%q ' "$@")
jobs_arg=""
[ -n "$jobs" ] && jobs_arg="--jobs $jobs"
# shellcheck disable=SC2086
array=$(sbatch --parsable $extra --job-name=emt-sweep --array=1-"$shards" --chdir="$(pwd)" \
  --output="$dir/slurm/shard-%a.log" \
  --wrap "exec $(printf '%q' "$emt") sweep $args -o $(printf '%q' "$dir") --shard \${SLURM_ARRAY_TASK_ID}/$shards $jobs_arg")
array=${array%%;*}
# afterany: merge even when a shard reports failed runs (exit 1); merge itself checks that every shard exists.
wait_arg=""
[ "$wait" = 1 ] && wait_arg="--wait"
# shellcheck disable=SC2086
merge=$(sbatch --parsable $extra $wait_arg --job-name=emt-sweep-merge --dependency=afterany:"$array" --chdir="$(pwd)" \
  --output="$dir/slurm/merge.log" --wrap "exec $(printf '%q' "$emt") sweep merge $(printf '%q' "$dir")") || {
  status=$?
  if [ "$status" = 1 ]; then
    echo "slurm-sweep.sh: merged, but some runs failed (status=error rows); see $dir/sweep.csv" >&2
  else
    echo "slurm-sweep.sh: merge job failed (exit $status); see $dir/slurm/merge.log" >&2
  fi
  exit "$status"
}
merge=${merge%%;*}
echo "array job $array ($shards shards), merge job $merge; results in $dir/sweep.csv"
