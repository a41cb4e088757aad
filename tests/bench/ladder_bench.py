#!/usr/bin/env python3
"""Benchmark: a generated single-phase distribution ladder of N sections in ngspice and in `emt sim`.

Each section is a series R-L (10 mOhm, 10 uH) and a shunt C (1 uF) to ground; every 50th section (and
the last) carries a diode branch to ground (diode, then 10 ohm // 10 uF), so that the run switches.
A 50 Hz, 1 kV source with 0.1 ohm feeds section 1. Both simulators run the same netlist text
(`.tran 1u T 0 1u uic`, one probe: the far-end voltage, so that output costs nothing) from zero state;
ngspice through its `.control` block (`run`, `wrdata` of that one probe), emt with `emt sim -o x.csv`.

Printed per size: node count (ngspice's: 2N + diode-branch nodes + 2), simulated time, median wall and
CPU (user + system) times of each simulator, the cost per time step (wall / steps) and the ratio.
Large ladders run a shorter simulated time (ngspice at 10 000 sections would take minutes otherwise);
the cost per step is what compares across sizes. Targets (issue 9): cost per step growing no faster
than linearly with the node count up to 10 000 nodes, and >= 20x faster than ngspice at 2 000 sections.

Usage: python3 tests/bench/ladder_bench.py [--emt PATH] [--runs N] [--sections 10,100,1000,2000,10000]
       python3 tests/bench/ladder_bench.py --write N T > ladder.cir   (just the netlist)
(build first: cargo build --release -p emt-cli; the default binary is target/release/emt, or
$CARGO_TARGET_DIR/release/emt when that variable is set).
"""
import os
import statistics
import sys
import tempfile

from benchlib import banner, check_tools, parser, timed

# simulated time per size: 20 ms (1000 cycles of the step... 20 000 steps) up to 2000 sections, 2 ms above
DEFAULT_T = {10: 0.02, 100: 0.02, 1000: 0.02, 2000: 0.02, 10000: 0.002}


def ladder(n, tstop):
    """The netlist text of an n-section ladder simulated for tstop seconds."""
    out = [f"distribution ladder, {n} sections (R-L series, C shunt, diode branch every 50th), emt/ngspice benchmark"]
    out.append("VS src 0 SIN(0 1k 50 0 0 0)")
    out.append("RS src n0 0.1")
    for k in range(n):
        out.append(f"R{k} n{k} m{k} 10m")
        out.append(f"L{k} m{k} n{k + 1} 10u")
        out.append(f"C{k} n{k + 1} 0 1u")
        if (k + 1) % 50 == 0 or k + 1 == n:
            out.append(f"D{k} n{k + 1} d{k} DL")
            out.append(f"RD{k} d{k} 0 10")
            out.append(f"CD{k} d{k} 0 10u")
    out.append(".model DL D(Is=1e-12 N=1 Rs=10m vf=0.7)")
    out.append(f".tran 1u {tstop} 0 1u uic")
    out.append(f".save v(n{n})")
    out.append(".control")
    out.append("set wr_singlescale")
    out.append("option numdgt=12")
    out.append("run")
    out.append(f"wrdata ladder_ng.txt v(n{n})")
    out.append("quit")
    out.append(".endc")
    out.append(".end")
    return "\n".join(out) + "\n"


def nodes(n):
    """Non-ground nodes of the netlist: src, n0..n{n}, m0..m{n-1}, d-nodes."""
    nd = len([k for k in range(n) if (k + 1) % 50 == 0 or k + 1 == n])
    return 1 + (n + 1) + n + nd




def main():
    ap = parser(__doc__)
    ap.add_argument("--sections", default="10,100,1000,2000,10000")
    ap.add_argument("--tstop", type=float, default=None, help="simulated time for every size, s")
    ap.add_argument("--no-ngspice", action="store_true", help="emt only (for the largest sizes)")
    ap.add_argument("--write", nargs=2, metavar=("N", "T"), help="print the netlist and exit")
    a = ap.parse_args()
    a.emt = os.path.abspath(a.emt)
    if a.write:
        sys.stdout.write(ladder(int(a.write[0]), float(a.write[1])))
        return
    check_tools(a.emt, ngspice=not a.no_ngspice)
    banner(a.runs)
    print(f"{'sections':>8} {'nodes':>6} {'sim s':>6} {'steps':>6} | {'ngspice s':>9} {'cpu':>7} {'us/step':>8}"
          f" | {'emt s':>7} {'cpu':>7} {'us/step':>8} | {'ratio':>6} {'cpu ratio':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for n in [int(s) for s in a.sections.split(",")]:
            tstop = a.tstop or DEFAULT_T.get(n, 0.02 if n <= 2000 else 0.002)
            steps = round(tstop / 1e-6)
            path = os.path.join(tmp, f"ladder{n}.cir")
            with open(path, "w") as f:
                f.write(ladder(n, tstop))
            ng, em = [], []
            for _ in range(a.runs):
                if not a.no_ngspice:
                    ng.append(timed(["ngspice", "-b", path], tmp))
                em.append(timed([a.emt, "sim", path, "-o", os.path.join(tmp, "emt.csv")], tmp))
            me, ce = statistics.median(w for w, _ in em), statistics.median(c for _, c in em)
            if ng:
                mn, cn = statistics.median(w for w, _ in ng), statistics.median(c for _, c in ng)
                ngs = f"{mn:>9.3f} {cn:>7.3f} {1e6 * mn / steps:>8.2f}"
                rat = f"{mn / me:>5.1f}x {cn / ce:>8.1f}x"
            else:
                ngs = f"{'-':>9} {'-':>7} {'-':>8}"
                rat = f"{'-':>6} {'-':>9}"
            print(f"{n:>8} {nodes(n):>6} {tstop:>6.3f} {steps:>6} | {ngs} | {me:>7.3f} {ce:>7.3f}"
                  f" {1e6 * me / steps:>8.2f} | {rat}", flush=True)


if __name__ == "__main__":
    main()
