#!/usr/bin/env bash
# The Slurm round trip (issue 8): start a single-node Slurm on localhost, submit a 2-shard sweep through
# scripts/slurm-sweep.sh, run the same sweep locally, and check that the merged table equals the local one
# in every column except wall_time_s; then the same for a 3-shard Monte-Carlo netlist sweep (issue 23). Needs root (it installs and starts munge, slurmctld and slurmd).
# Usage: tests/slurm/roundtrip.sh [path/to/emt]     (default target/release/emt, built if missing)
set -euo pipefail
cd "$(dirname "$0")/../.."
emt=${1:-target/release/emt}
[ -x "$emt" ] || cargo build --release --bin emt
scripts/slurm-local.sh start >/dev/null
trap 'scripts/slurm-local.sh stop' EXIT
work=$(mktemp -d /tmp/emt-slurm-XXXXXX)
# A short variant of case 1 (0.35 s simulated at 5 us, THD window of 5 cycles) keeps the test quick; the
# sweep covers a sag, an interruption and an invalid (negative) fault resistance that must fail alone.
sweep_args=(cases/case1_sag_rl.toml --param "fault.resistance=0.66,0.001,-1" --param "controller.kind=pi,imc"
  --set sim.t_stop=0.35 --set sim.dt=5e-6 --set fault.start=0.1 --set fault.end=0.3 --set thd.start=0.2 --set thd.cycles=5)
status=0
scripts/slurm-sweep.sh -n 2 -o "$work/slurm" --emt "$emt" --wait -- "${sweep_args[@]}" || status=$?
[ "$status" -le 1 ] || { echo "FAILED: the Slurm sweep did not complete (exit $status)"; cat "$work"/slurm/slurm/*.log; exit 1; }
"$emt" sweep "${sweep_args[@]}" -o "$work/local" --jobs 2 >/dev/null || true
strip() { python3 -c '
import csv, sys
# the first line of a sweep table is its `# emt sweep --set: ...` record
rows = list(csv.reader(l for l in open(sys.argv[1]) if not l.startswith("#")))
i = rows[0].index("wall_time_s")
for r in rows: print(",".join(r[:i] + r[i+1:]))' "$1"; }
if [ ! -s "$work/slurm/sweep.csv" ] || [ ! -s "$work/local/sweep.csv" ]; then
  echo "FAILED: missing sweep.csv (slurm: $(ls "$work/slurm"), local: $(ls "$work/local"))"
  exit 1
fi
if diff <(strip "$work/slurm/sweep.csv") <(strip "$work/local/sweep.csv"); then
  rows=$(($(grep -vc '^#' "$work/local/sweep.csv") - 1))
  errors=$(grep -c ',false,error,' "$work/local/sweep.csv" || true)
  if [ "$rows" -ne 6 ] || [ "$errors" -ne 2 ]; then
    echo "FAILED: expected 6 runs of which 2 fail (negative Rf), got $rows runs and $errors errors"
    exit 1
  fi
  echo "slurm round trip: the merged 2-shard table equals the local sweep ($rows runs)"
else
  echo "FAILED: the merged Slurm table differs from the local sweep"
  exit 1
fi
# The same for a Monte-Carlo netlist sweep (issue 23): a three-phase RL load over random resistance,
# inductance and frequency, 3 shards; the merged table and its statistics equal the local sweep's.
net_args=(netlists/sweeps/rl3_load.cir --param "rl=uniform:1:10" --param "ll=normal:10e-3:2e-3:6e-3:12e-3"
  --param "f=choice:50,60" --samples 9 --seed 2)
scripts/slurm-sweep.sh -n 3 -o "$work/slurm-net" --emt "$emt" --wait -- "${net_args[@]}" || {
  echo "FAILED: the Slurm netlist sweep did not complete"; cat "$work"/slurm-net/slurm/*.log; exit 1; }
"$emt" sweep "${net_args[@]}" -o "$work/local-net" --jobs 2 >/dev/null
if ! diff <(strip "$work/slurm-net/sweep.csv") <(strip "$work/local-net/sweep.csv"); then
  echo "FAILED: the merged Slurm netlist table differs from the local sweep"
  exit 1
fi
stats() { python3 -c 'import json, sys; print(json.dumps(json.load(open(sys.argv[1]))["statistics"]))' "$1"; }
if [ "$(stats "$work/slurm-net/sweep.json")" != "$(stats "$work/local-net/sweep.json")" ]; then
  echo "FAILED: the statistics of the merged netlist sweep differ from the local ones"
  exit 1
fi
rows=$(($(grep -vc '^#' "$work/local-net/sweep.csv") - 1))
[ "$rows" -eq 9 ] || { echo "FAILED: expected 9 netlist runs, got $rows"; exit 1; }
echo "slurm round trip: the merged 3-shard Monte-Carlo netlist table equals the local sweep ($rows runs)"
echo "2 passed, 0 failed"
