#!/bin/bash
# Instruction counts of one `emt sim` run (load-independent, unlike wall times; issue 24).
# usage: tests/bench/icount.sh BIN NETLIST TSTOP [emt sim options...]
# prints: instructions inside Simulation::run (the step loop and the sink, main thread; callgrind,
# inclusive) and of the whole process (all threads). Run it again at TSTOP = 1e-5 and subtract for
# the step loop of the whole process.
set -e
bin=$1; net=$2; t=$3; shift 3
dir=$(mktemp -d)
valgrind --tool=callgrind --callgrind-out-file="$dir/cg.out" "$bin" sim "$net" --tstop "$t" \
  -o "$dir/x.cfg" "$@" >/dev/null 2>&1
# (annotated from the temporary folder: in a source checkout callgrind_annotate names some of a
# function's entries by relative paths, splitting its inclusive count)
cd "$dir"
total=$(callgrind_annotate "$dir/cg.out" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",","",$1); print $1}')
run=$(callgrind_annotate --inclusive=yes --threshold=100 "$dir/cg.out" 2>/dev/null \
  | grep "emt_core::sim::api::Simulation::run \[" | head -1 | awk '{gsub(",","",$1); print $1}')
echo "run $run total $total"
cd / && rm -rf "$dir"
