#!/usr/bin/env python3
"""Benchmark: the saturable-inductor inrush (netlists/saturable/inrush.cir) in `emt sim` against
the same circuit in ngspice (netlists/saturable/inrush_ngspice.cir: a flux integrator and a B
source of the curve, pwl() over the flux), both 0.2 s at a 10 us maximum step, both writing their
waveforms as text. Prints the median wall and CPU times and their ratios, and emt's step
statistics (`emt sim --stats`: steps, re-solves at the knees, factorisations, cache hits).

Usage: python3 tests/bench/saturable_bench.py [--emt PATH] [--runs N]
"""
import os
import statistics
import subprocess
import tempfile

from benchlib import ROOT, banner, check_tools, parser, timed


def main():
    a = parser(__doc__).parse_args()
    a.emt = os.path.abspath(a.emt)
    check_tools(a.emt)
    banner(a.runs)
    emt_net = os.path.join(ROOT, "netlists", "saturable", "inrush.cir")
    ng_net = os.path.join(ROOT, "netlists", "saturable", "inrush_ngspice.cir")
    with tempfile.TemporaryDirectory() as tmp:
        res = {"ng": [], "emt": []}
        for _ in range(a.runs):
            res["ng"].append(timed(["ngspice", "-b", ng_net], tmp))
            res["emt"].append(timed([a.emt, "sim", emt_net, "-o", os.path.join(tmp, "e.csv")], tmp))
        w = {k: statistics.median(x for x, _ in v) for k, v in res.items()}
        c = {k: statistics.median(y for _, y in v) for k, v in res.items()}
        print(f"inrush 0.2 s: wall ngspice {w['ng']:.3f} s, emt {w['emt']:.3f} s, "
              f"ratio {w['ng'] / w['emt']:.1f}x | cpu ngspice {c['ng']:.3f} s, emt {c['emt']:.3f} s, "
              f"ratio {c['ng'] / c['emt']:.1f}x")
        r = subprocess.run([a.emt, "sim", emt_net, "-o", os.path.join(tmp, "e.csv"), "--stats"],
                           capture_output=True, text=True)
        print("\n".join(l for l in r.stderr.splitlines() if l.startswith("emt sim:")))


if __name__ == "__main__":
    main()
