#!/usr/bin/env python3
"""Benchmark: the Newton path (SPICE diodes, surge arresters, behavioural B current sources) in
`emt sim` against ngspice on the same netlists: netlists/behavioural/*.cir (B-source diode law,
multiplier, B source of time, soft limiter) and netlists/nonlinear/*.cir (half-wave and bridge
rectifiers and a zener clipper with SPICE diodes; the arrester, which emt runs as `.emt mov`
(arrester_bank.cir) and ngspice as the same law in a B source (arrester_bank_ng.cir)). For each:
median wall time of both, ngspice's Newton iterations per accepted time point (`rusage all` after
its `run`), emt's Newton iterations per solve and steps (`emt sim --stats`).

Usage: python3 tests/bench/nonlinear_bench.py [--emt PATH] [--runs N]
"""
import os
import re
import statistics
import subprocess
import tempfile

from benchlib import ROOT, banner, check_tools, parser, timed

CASES = [
    ("behavioural", "bdiode.cir", "bdiode.cir"),
    ("behavioural", "bmixer.cir", "bmixer.cir"),
    ("behavioural", "btime.cir", "btime.cir"),
    ("behavioural", "blimiter.cir", "blimiter.cir"),
    ("nonlinear", "halfwave.cir", "halfwave.cir"),
    ("nonlinear", "bridge.cir", "bridge.cir"),
    ("nonlinear", "zener_clipper.cir", "zener_clipper.cir"),
    ("nonlinear", "arrester_bank.cir", "arrester_bank_ng.cir"),
]


def ng_iterations(net, tmp):
    """ngspice's transient iterations and accepted time points (the netlist with `rusage all`)."""
    text = open(net).read()
    text = re.sub(r"(?m)^run\s*$", "run\nrusage all", text)
    path = os.path.join(tmp, "acct.cir")
    open(path, "w").write(text)
    r = subprocess.run(["ngspice", "-b", path], cwd=tmp, capture_output=True, text=True)
    out = r.stdout + r.stderr
    it = re.search(r"Transient iterations\s*=\s*(\d+)", out)
    tp = re.search(r"Accepted timepoints\s*=\s*(\d+)", out)
    return (int(it.group(1)), int(tp.group(1))) if it and tp else (None, None)


def main():
    a = parser(__doc__).parse_args()
    a.emt = os.path.abspath(a.emt)
    check_tools(a.emt)
    banner(a.runs)
    print(f"{'netlist':<22} {'ng wall s':>9} {'emt wall s':>10} {'ratio':>6} "
          f"{'ng it/pt':>8} {'ng pts':>7} {'emt it/solve':>12} {'emt max':>7} {'emt steps':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for folder, emt_name, ng_name in CASES:
            emt_net = os.path.join(ROOT, "netlists", folder, emt_name)
            ng_net = os.path.join(ROOT, "netlists", folder, ng_name)
            res = {"ng": [], "emt": []}
            for _ in range(a.runs):
                res["ng"].append(timed(["ngspice", "-b", ng_net], tmp)[0])
                res["emt"].append(timed([a.emt, "sim", emt_net, "-o", os.path.join(tmp, "e.csv")], tmp)[0])
            w = {k: statistics.median(v) for k, v in res.items()}
            it, pts = ng_iterations(ng_net, tmp)
            r = subprocess.run([a.emt, "sim", emt_net, "-o", os.path.join(tmp, "e.csv"), "--stats"],
                               capture_output=True, text=True)
            m = re.search(r"Newton \(nonlinear devices\): (\d+) iterations, ([\d.]+) per solve \(max (\d+)",
                          r.stderr)
            s = re.search(r"emt sim: (\d+) steps", r.stderr)
            ng_ratio = f"{it / pts:.2f}" if it else "?"
            print(f"{emt_name:<22} {w['ng']:>9.3f} {w['emt']:>10.3f} {w['ng'] / w['emt']:>5.1f}x "
                  f"{ng_ratio:>8} {pts or '?':>7} {m.group(2) if m else '?':>12} "
                  f"{m.group(3) if m else '?':>7} {s.group(1) if s else '?':>9}")


if __name__ == "__main__":
    main()
