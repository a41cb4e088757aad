#!/usr/bin/env python3
"""Benchmark: the cross-validation netlists (a)-(d) of netlists/xval in ngspice and in `emt sim`.

Each netlist runs three times in each simulator, in turn (ngspice -b with its own .control/wrdata block,
emt sim writing the same probes to a CSV file), both from a scratch directory; the script prints the
median wall times and the ratio ngspice/emt, and the same for the CPU time (user + system, all threads),
which is the fairer figure on a loaded machine. Targets (issue 3): >= 20x on (a) and (b), >= 10x on (d).

Usage: python3 tests/bench/xval_bench.py [--emt PATH] [--runs N]
(build first: cargo build --release -p emt-cli; the default binary is target/release/emt, or
$CARGO_TARGET_DIR/release/emt when that variable is set).
"""
import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CASES = [
    ("a", "a_rl_load.cir", 20.0),
    ("b", "b_diode_bridge.cir", 20.0),
    ("c", "c_rl_fault.cir", None),
    ("d", "d_hbridge_pwm.cir", 10.0),
]


def cpu_children():
    u = resource.getrusage(resource.RUSAGE_CHILDREN)
    return u.ru_utime + u.ru_stime


def wall(cmd, cwd):
    """Wall time and CPU time (user + system, all threads) of one run, s."""
    c0 = cpu_children()
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(cmd)}\n{r.stderr.decode(errors='replace')}")
    return dt, cpu_children() - c0


def main():
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--emt", default=os.path.join(target, "release", "emt"))
    ap.add_argument("--runs", type=int, default=3)
    a = ap.parse_args()
    if shutil.which("ngspice") is None:
        sys.exit("ngspice is needed: apt-get install ngspice")
    if not os.path.exists(a.emt):
        sys.exit(f"no emt binary at {a.emt}: cargo build --release -p emt-cli")
    print(f"load average before: {os.getloadavg()[0]:.2f} (on {os.cpu_count()} cores)")
    print(f"{'case':<5} {'netlist':<22} {'ngspice s':>10} {'emt s':>10} {'ratio':>8} {'target':>8}"
          f" | {'ngspice cpu':>11} {'emt cpu':>8} {'cpu ratio':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for case, name, goal in CASES:
            path = os.path.join(ROOT, "netlists", "xval", name)
            ng, em = [], []
            for _ in range(a.runs):
                ng.append(wall(["ngspice", "-b", path], tmp))
                em.append(wall([a.emt, "sim", path, "-o", os.path.join(tmp, "emt.csv")], tmp))
            mn, me = statistics.median(w for w, _ in ng), statistics.median(w for w, _ in em)
            cn, ce = statistics.median(c for _, c in ng), statistics.median(c for _, c in em)
            goal_s = f">={goal:.0f}x" if goal else "-"
            print(f"({case})   {name:<22} {mn:>10.3f} {me:>10.3f} {mn / me:>7.1f}x {goal_s:>8}"
                  f" | {cn:>11.3f} {ce:>8.3f} {cn / ce:>8.1f}x", flush=True)


if __name__ == "__main__":
    main()
