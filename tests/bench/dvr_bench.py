#!/usr/bin/env python3
"""Benchmark: the four DVR case studies (cases/case*.toml) through `emt run --stats`.

For each case, N runs (default 3) one after the other; prints the medians of the step loop's wall time
per simulated second and steps per second (as `--stats` reports them), the whole command's wall and CPU
time (user + system, from getrusage: includes loading, the THD analysis and the output files), the
factorisations and cache hits, and the step loop's profile by phase of the median run (ns per step;
factorisation measured, the other phases sampled, see docs/performance.md). Target (issue 9): case 1
at most 1 s of wall time per simulated second on one core.

With --network, a last row runs the cases' network alone: `emt sim netlists/dvr/system.cir --tstop 1.1
--stats` (the same netlist with its defaults: no controller, so the bypass stays closed and the DVR is
idle). It separates what the network costs per step from the controller, the switching of the
inverter and the case runner's recording.

Usage: python3 tests/bench/dvr_bench.py [--emt PATH] [--runs N] [--cases 1,2,3,4] [--set KEY=VALUE ...]
       [--network]
(build first: cargo build --release -p emt-cli; the default binary is target/release/emt, or
$CARGO_TARGET_DIR/release/emt when that variable is set).
"""
import glob
import os
import re
import statistics
import subprocess
import sys
import tempfile

from benchlib import ROOT, banner, check_tools, cpu_children, parser
import time

LOOP = re.compile(r"step loop: ([\d.]+) s wall for ([\d.]+) s simulated = ([\d.]+) s per simulated second, (\d+) steps/s")
STATES = re.compile(r"switching states: (\d+) factorisations, (\d+) cache hits")
NET = re.compile(r"network: (\d+) unknowns, (\d+) nonzeros")
PHASE = re.compile(r"^\s+(.+?)\s+([\d.]+)\s+([\d.]+)%\s+([\d.]+)$")



def run_case(emt, case, out, sets, cmd=None):
    if cmd is None:
        cmd = [emt, "run", case, "-o", out, "--stats"]
        for s in sets:
            cmd += ["--set", s]
    c0 = cpu_children()
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(cmd)}\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
    text = r.stdout + r.stderr
    m, s, n = LOOP.search(text), STATES.search(text), NET.search(text)
    if not (m and s and n):
        sys.exit(f"no --stats table in the output of {' '.join(cmd)}:\n{text}")
    phases = []
    for line in text.splitlines():
        p = PHASE.match(line)
        if p and not line.strip().startswith("step loop"):
            phases.append((p.group(1), float(p.group(4)), float(p.group(3))))
    return {
        "loop_s": float(m.group(1)), "sim_s": float(m.group(2)), "per_sim_s": float(m.group(3)),
        "steps_s": int(m.group(4)), "fact": int(s.group(1)), "hits": int(s.group(2)),
        "unknowns": int(n.group(1)), "nnz": int(n.group(2)),
        "wall": wall, "cpu": cpu_children() - c0, "phases": phases,
    }


def main():
    ap = parser(__doc__)
    ap.add_argument("--cases", default="1,2,3,4")
    ap.add_argument("--set", action="append", default=[], help="passed to emt run --set")
    ap.add_argument("--network", action="store_true",
                    help="add a row for the network alone (emt sim netlists/dvr/system.cir, DVR idle)")
    a = ap.parse_args()
    a.emt = os.path.abspath(a.emt)
    check_tools(a.emt, ngspice=False)
    banner(a.runs)
    print(f"{'case':<28} {'sim s':>5} {'loop s':>7} {'s/sim s':>8} {'steps/s':>9} | {'cmd wall':>8} {'cmd cpu':>8}"
          f" | {'unk':>4} {'nnz':>5} {'fact':>6} {'hits':>7}")
    profiles = []
    with tempfile.TemporaryDirectory() as tmp:
        jobs = []
        for k in a.cases.split(","):
            paths = sorted(glob.glob(os.path.join(ROOT, "cases", f"case{k}_*.toml")))
            if not paths:
                sys.exit(f"no cases/case{k}_*.toml")
            jobs.append((os.path.basename(paths[0])[:-5], paths[0], None))
        if a.network:
            net = os.path.join(ROOT, "netlists", "dvr", "system.cir")
            jobs.append(("network alone (DVR idle)", net,
                         [a.emt, "sim", net, "--tstop", "1.1", "-o", os.path.join(tmp, "net.cfg"), "--stats"]))
        for name, path, cmd in jobs:
            runs = [run_case(a.emt, path, tmp, a.set, cmd) for _ in range(a.runs)]
            runs.sort(key=lambda r: r["per_sim_s"])
            med = runs[len(runs) // 2]
            md = lambda key: statistics.median(r[key] for r in runs)
            print(f"{name:<28} {med['sim_s']:>5.2f} {md('loop_s'):>7.3f} {md('per_sim_s'):>8.3f} {md('steps_s'):>9.0f} |"
                  f" {md('wall'):>8.3f} {md('cpu'):>8.3f} | {med['unknowns']:>4} {med['nnz']:>5} {med['fact']:>6} {med['hits']:>7}",
                  flush=True)
            profiles.append((name, med["phases"]))
    print("\nprofile of the median run, ns per step (share of the step loop's wall time):")
    names = [p[0] for p in profiles[0][1]]
    print(f"{'phase':<42}" + "".join(f" {n[:16]:>18}" for n, _ in profiles))
    for i, ph in enumerate(names):
        row = "".join(f" {p[i][1]:>10.1f} ({p[i][2]:>4.1f}%)" for _, p in profiles)
        print(f"{ph:<42}{row}")


if __name__ == "__main__":
    main()
