#!/usr/bin/env python3
"""Benchmark: the cross-validation netlists (a)-(d) of netlists/xval in ngspice and in `emt sim`.

Each netlist runs three times in each of four set-ups, in turn, from a scratch directory:
  ngspice text  `ngspice -b` with the netlist's own .control block (`run`, then `wrdata` of the probes
                with 12 digits: the same rows and columns emt writes);
  ngspice run   the same netlist with the `wrdata` line removed (simulation only, nothing written);
  emt CSV       `emt sim -o x.csv` (the same probes, shortest exact round-trip text);
  emt COMTRADE  `emt sim -o x.cfg` (binary .dat, 16-bit scaled samples: the cheap output path).
The script prints the median wall times and the ratios text/text (ngspice text / emt CSV) and
run/binary (ngspice run / emt COMTRADE), and the same for the CPU time (user + system, all threads),
which is the fairer figure on a loaded machine. Targets (issue 9): >= 40x on (a), >= 30x on (b),
>= 20x on (d) (issue 3 asked 20x, 20x, 10x).

Usage: python3 tests/bench/xval_bench.py [--emt PATH] [--runs N] [--cases a,b,c,d] [--tstop S]
(build first: cargo build --release -p emt-cli; the default binary is target/release/emt, or
$CARGO_TARGET_DIR/release/emt when that variable is set).
"""
import os
import re
import statistics
import tempfile

from benchlib import ROOT, banner, check_tools, parser, timed

CASES = [
    ("a", "a_rl_load.cir", 40.0),
    ("b", "b_diode_bridge.cir", 30.0),
    ("c", "c_rl_fault.cir", None),
    ("d", "d_hbridge_pwm.cir", 20.0),
]




def main():
    ap = parser(__doc__)
    ap.add_argument("--cases", default="a,b,c,d")
    ap.add_argument("--tstop", type=float, default=None,
                    help="simulated time for every netlist, s (rewrites the .tran line; default: the netlist's 0.2 s)")
    a = ap.parse_args()
    a.emt = os.path.abspath(a.emt)
    check_tools(a.emt)
    banner(a.runs)
    print(f"{'case':<5} {'ngspice text':>12} {'emt CSV':>8} {'ratio':>7} | {'ngspice run':>11} {'emt cfg':>8} {'ratio':>7}"
          f" | {'target':>6} | cpu: {'ng text':>7} {'emt CSV':>7} {'ratio':>6} {'ng run':>7} {'emt cfg':>7} {'ratio':>6}")
    with tempfile.TemporaryDirectory() as tmp:
        for case, name, goal in CASES:
            if case not in a.cases.split(","):
                continue
            path = os.path.join(ROOT, "netlists", "xval", name)
            with open(path) as f:
                lines = f.readlines()
            if a.tstop is not None:
                # `.tran TSTEP TSTOP ...`: the same new stop time for both simulators
                lines = [re.sub(r"^(\.tran\s+\S+\s+)\S+", lambda m: m.group(1) + repr(a.tstop), ln, flags=re.I)
                         for ln in lines]
                path = os.path.join(tmp, name)
                with open(path, "w") as g:
                    g.write("".join(lines))
            quiet = os.path.join(tmp, "run_" + name)
            with open(quiet, "w") as g:
                g.write("".join(ln for ln in lines if not ln.lower().startswith("wrdata")))
            res = {k: [] for k in ("nt", "nr", "ec", "eb")}
            for _ in range(a.runs):
                res["nt"].append(timed(["ngspice", "-b", path], tmp))
                res["nr"].append(timed(["ngspice", "-b", quiet], tmp))
                res["ec"].append(timed([a.emt, "sim", path, "-o", os.path.join(tmp, "emt.csv")], tmp))
                res["eb"].append(timed([a.emt, "sim", path, "-o", os.path.join(tmp, "emt.cfg")], tmp))
            w = {k: statistics.median(x for x, _ in v) for k, v in res.items()}
            c = {k: statistics.median(y for _, y in v) for k, v in res.items()}
            goal_s = f">={goal:.0f}x" if goal else "-"
            print(f"({case})   {w['nt']:>12.3f} {w['ec']:>8.3f} {w['nt'] / w['ec']:>6.1f}x |"
                  f" {w['nr']:>11.3f} {w['eb']:>8.3f} {w['nr'] / w['eb']:>6.1f}x | {goal_s:>6} |"
                  f"      {c['nt']:>7.3f} {c['ec']:>7.3f} {c['nt'] / c['ec']:>5.1f}x"
                  f" {c['nr']:>7.3f} {c['eb']:>7.3f} {c['nr'] / c['eb']:>5.1f}x", flush=True)


if __name__ == "__main__":
    main()
