#!/usr/bin/env bash
# Run every cargo-fuzz target for SECONDS each (default 60), with overflow checks and debug assertions
# on (-a), no sanitizer (our crates forbid `unsafe`), on the committed seeds plus whatever corpus
# earlier runs grew in fuzz/corpus/<target>/ (git-ignored). Prints one summary line per target
# (executions, exec/s, coverage at start, libFuzzer's last status line) and exits 1 if any target found
# a crash, timeout or out-of-memory (the input is then in fuzz/artifacts/<target>/).
# Environment: FUZZ_JOBS targets at a time (default 1), FUZZ_TIMEOUT seconds per input (default 10),
# FUZZ_SEED libFuzzer's random seed (default 0: a new one each run; CI fixes it so a run is repeatable).
# Needs cargo-fuzz (`cargo install cargo-fuzz`); the stable toolchain is enough (RUSTC_BOOTSTRAP=1).
# Usage: bash fuzz/run_all.sh [SECONDS] [TARGET...]    (docs/robustness.md)
set -euo pipefail
cd "$(dirname "$0")"
secs=${1:-60}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(netlist case_file csv_reader comtrade_reader)
jobs=${FUZZ_JOBS:-1}
per_input=${FUZZ_TIMEOUT:-10}
seed=${FUZZ_SEED:-0}
export RUSTC_BOOTSTRAP=1
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-../target-fuzz}
command -v cargo-fuzz >/dev/null || { echo "cargo-fuzz is needed: cargo install cargo-fuzz" >&2; exit 2; }
# The seeds (corpus/<target>/seed-*) are committed; `python3 make_seeds.py [emt]` regenerates them.
cargo fuzz build -s none -a

fuzz_one() {
  local t=$1 log rc last runs rate init
  mkdir -p "corpus/$t" "artifacts/$t"
  log=$(mktemp)
  set +e
  cargo fuzz run "$t" -s none -a -- -max_total_time="$secs" -max_len=8192 -timeout="$per_input" \
    -rss_limit_mb=2048 -seed="$seed" -print_final_stats=1 >"$log" 2>&1
  rc=$?
  set -e
  last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
  runs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}' || true)
  rate=$(grep -E '^stat::average_exec_per_sec' "$log" | awk '{print $2}' || true)
  init=$(grep -E 'INITED cov' "$log" | head -1 | sed -E 's/.*cov: ([0-9]+).*/\1/' || true)
  echo "$t: rc=$rc runs=${runs:-?} exec/s=${rate:-?} cov(start)=${init:-?} last: ${last}"
  if [ $rc -ne 0 ]; then
    grep -E 'panicked|ERROR|SUMMARY|Test unit written' "$log" | head -8
  fi
  rm -f "$log"
  return $rc
}

status=0
running=0
for t in "${targets[@]}"; do
  if [ "$running" -ge "$jobs" ]; then
    wait -n || status=1
    running=$((running - 1))
  fi
  fuzz_one "$t" &
  running=$((running + 1))
done
while [ "$running" -gt 0 ]; do
  wait -n || status=1
  running=$((running - 1))
done
exit $status
