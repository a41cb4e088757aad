#!/usr/bin/env python3
"""Benchmark: a 300 km line energised open-ended, 40 ms at 1 us, in ngspice and in `emt sim`.

Two cases, both from netlists/xval/line_d_ltra.cir (the .tran stop time rewritten to --tstop):
  T     the lossless line, SPICE `T1 a 0 b 0 Z0=266.2 TD=1.0141m` (the same line without its
        resistance: Zc = sqrt(l/c), TD = len sqrt(l c));
  LTRA  the lossy line as written, `O1` with `.model LINE300 LTRA R= L= G=0 C= LEN=` (ngspice: the
        exact convolution, whose cost grows with the length of the history; emt: a Bergeron line
        with the resistance lumped, O(1) per step).
Each runs --runs times in each simulator, in turn, from a scratch directory: ngspice `-b` with the
netlist's own .control block (`wrdata` of the three probes with 12 digits) and `emt sim -o x.csv`
(the same probes). The script prints the median wall and CPU times (user + system, all threads) and
the ratios ngspice / emt. Nothing is asserted: the figures go to docs/performance.md.

Usage: python3 tests/bench/line_bench.py [--emt PATH] [--runs N] [--cases T,LTRA] [--tstop S]
(build first: cargo build --release -p emt-cli; the default binary is target/release/emt, or
$CARGO_TARGET_DIR/release/emt when that variable is set).
"""
import math
import os
import re
import statistics
import tempfile

from benchlib import ROOT, banner, check_tools, parser, timed

# the line of line_d_ltra.cir, per metre
R, L, C, LEN = 0.03e-3, 0.9e-6, 12.7e-12, 300e3


def netlists(tstop):
    """(case, netlist text): the LTRA netlist with the new stop time, and its lossless T twin."""
    with open(os.path.join(ROOT, "netlists", "xval", "line_d_ltra.cir")) as f:
        text = f.read()
    text = re.sub(r"^(\.tran\s+\S+\s+)\S+", lambda m: m.group(1) + repr(tstop), text, flags=re.I | re.M)
    z0, td = math.sqrt(L / C), LEN * math.sqrt(L * C)
    t = re.sub(r"^O1 .*$", f"T1 a 0 b 0 Z0={z0:.6g} TD={td:.6g}", text, flags=re.M)
    t = re.sub(r"^\.model LINE300 .*$", "", t, flags=re.M)
    assert t != text
    return [("T", t), ("LTRA", text)]


def main():
    ap = parser(__doc__)
    ap.add_argument("--cases", default="T,LTRA")
    ap.add_argument("--tstop", type=float, default=40e-3, help="simulated time, s (default 40 ms)")
    a = ap.parse_args()
    a.emt = os.path.abspath(a.emt)
    check_tools(a.emt)
    banner(a.runs)
    print(f"{a.tstop * 1e3:g} ms at 1 us ({round(a.tstop / 1e-6)} steps), 300 km line open at the far end")
    print(f"{'case':<5} {'ngspice s':>10} {'emt s':>8} {'ratio':>8} | cpu: {'ngspice':>8} {'emt':>7} {'ratio':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for case, text in netlists(a.tstop):
            if case not in a.cases.split(","):
                continue
            path = os.path.join(tmp, f"line_{case}.cir")
            with open(path, "w") as g:
                g.write(text)
            res = {"ng": [], "emt": []}
            for _ in range(a.runs):
                res["ng"].append(timed(["ngspice", "-b", path], tmp))
                res["emt"].append(timed([a.emt, "sim", path, "-o", os.path.join(tmp, "emt.csv")], tmp))
            w = {k: statistics.median(x for x, _ in v) for k, v in res.items()}
            c = {k: statistics.median(y for _, y in v) for k, v in res.items()}
            print(f"{case:<5} {w['ng']:>10.3f} {w['emt']:>8.3f} {w['ng'] / w['emt']:>7.1f}x |"
                  f"      {c['ng']:>8.3f} {c['emt']:>7.3f} {c['ng'] / c['emt']:>7.1f}x", flush=True)


if __name__ == "__main__":
    main()
