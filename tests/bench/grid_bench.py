#!/usr/bin/env python3
"""Benchmark: the generated grid of issue 20 (tests/bench/gen_grid.py) at 20, 100, 400 and 2000 buses.

For each size, from a scratch directory, --runs times in turn:
  emt sim --threads 1            the split network, serial (CPU time = user + system, all threads);
  emt sim --threads 2            the same, two threads (wall time; the same bits, checked here);
  emt sim --split never          today's one engine (CPU time), for the cost of the split;
  emt sim at 10 steps            the fixed cost (parse, compile), subtracted from the CPU times;
and, for the sizes in --ngspice, ngspice -b on the same netlist with --ng-tstop (ngspice is slow on
T lines: it places breakpoints at every delayed edge) and a --ng-timeout. The script prints the
cost per bus-step (CPU time of the step loop / (buses x steps)), the 2-thread speed-up (wall,
median 1 thread / median 2 threads, and the median of each round's own ratio: the runs alternate,
so a round's two runs see about the same load), whether every round's two outputs are the same
bytes, and the ratio of ngspice's CPU time per simulated second to emt's. --split passes a split
mode (default auto); --no-one skips the one-engine runs.

The 2-thread target of issue 20 (400 buses, 40 ms at 1 us, >= 1.6x, same bits), on a quiet machine:
  python3 tests/bench/grid_bench.py --sizes 400 --runs 5 --ngspice "" --no-one
Nothing is asserted: the figures go to docs/performance.md. The machine is shared: wall-time
speed-ups are noisy (the load average is printed); the CPU times are the steadier figure.

Usage: python3 tests/bench/grid_bench.py [--emt PATH] [--runs N] [--sizes 20,100,400,2000]
       [--tstop S] [--ngspice 20,100] [--ng-tstop S] [--ng-timeout S] [--split MODE] [--no-one]
"""
import filecmp
import os
import statistics
import subprocess
import sys
import tempfile

from benchlib import banner, check_tools, cpu_children, parser, timed

sys.path.insert(0, os.path.dirname(__file__))
import gen_grid  # noqa: E402


def ngspice_cpu(path, cwd, timeout):
    """CPU time of ngspice -b on `path`, s, or None when it did not finish within `timeout` s."""
    c0 = cpu_children()
    try:
        subprocess.run(["ngspice", "-b", path], cwd=cwd, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, timeout=timeout, check=True)
    except subprocess.TimeoutExpired:
        return None
    return cpu_children() - c0


def main():
    ap = parser(__doc__)
    ap.add_argument("--sizes", default="20,100,400,2000")
    ap.add_argument("--tstop", type=float, default=40e-3)
    ap.add_argument("--ngspice", default="20,100")
    ap.add_argument("--ng-tstop", type=float, default=2e-3)
    ap.add_argument("--ng-timeout", type=float, default=600.0)
    ap.add_argument("--split", default="auto")
    ap.add_argument("--no-one", action="store_true")
    a = ap.parse_args()
    a.emt = os.path.abspath(a.emt)
    check_tools(a.emt, ngspice=bool(a.ngspice))
    banner(a.runs)
    steps = round(a.tstop / 1e-6)
    print(f"emt: {a.tstop * 1e3:g} ms at 1 us ({steps} steps); ngspice: {a.ng_tstop * 1e3:g} ms, fault at 1 ms")
    print(f"{'buses':>6} {'engines':>7} | {'ns/bus-step':>11} {'1-engine':>9} | {'1 thr s':>8} {'2 thr s':>8} "
          f"{'speed-up':>8} {'paired':>7} {'bits':>5} | {'ngspice s':>9} {'ng/emt':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for n in (int(x) for x in a.sizes.split(",")):
            path = os.path.join(tmp, f"grid{n}.cir")
            with open(path, "w") as f:
                f.write(gen_grid.grid(n, a.tstop, 10e-3))
            out = {k: os.path.join(tmp, f"{k}.csv") for k in ("t1", "t2", "one", "fix")}
            base = [a.emt, "sim", path, "--tstop", repr(a.tstop)]
            sim = base + ["--split", a.split]
            res = {k: [] for k in ("t1", "t2", "one", "fix")}
            same = True
            for _ in range(a.runs):
                res["fix"].append(timed([a.emt, "sim", path, "--tstop", "10u", "--threads", "1", "--split", a.split,
                                         "-o", out["fix"]], tmp))
                res["t1"].append(timed(sim + ["--threads", "1", "-o", out["t1"]], tmp))
                res["t2"].append(timed(sim + ["--threads", "2", "-o", out["t2"]], tmp))
                same = same and filecmp.cmp(out["t1"], out["t2"], shallow=False)
                if not a.no_one:
                    res["one"].append(timed(base + ["--threads", "1", "--split", "never", "-o", out["one"]], tmp))
            paired = statistics.median(x1 / x2 for (x1, _), (x2, _) in zip(res["t1"], res["t2"]))
            wall = {k: statistics.median(x for x, _ in v) for k, v in res.items() if v}
            cpu = {k: statistics.median(y for _, y in v) for k, v in res.items() if v}
            per = lambda k: (cpu[k] - cpu["fix"]) / (n * steps) * 1e9 if k in cpu else float("nan")  # noqa: E731
            st = subprocess.run([a.emt, "sim", path, "--tstop", "10u", "--stats", "--split", a.split, "-o", out["fix"]],
                                capture_output=True, text=True).stderr
            engines = next((ln.split()[3] for ln in st.splitlines() if "split at lines" in ln), "1")
            ng = "-"
            ratio = "-"
            if str(n) in a.ngspice.split(","):
                ng_path = os.path.join(tmp, f"grid{n}_ng.cir")
                with open(ng_path, "w") as f:
                    f.write(gen_grid.grid(n, a.ng_tstop, 1e-3))
                c = ngspice_cpu(ng_path, tmp, a.ng_timeout)
                if c is None:
                    ng = f">{a.ng_timeout:g}"
                else:
                    ng = f"{c:.2f}"
                    emt_per_s = (cpu["t1"] - cpu["fix"]) / a.tstop
                    ratio = f"{c / a.ng_tstop / emt_per_s:.0f}x"
            print(f"{n:>6} {engines:>7} | {per('t1'):>11.1f} {per('one'):>9.1f} | {wall['t1']:>8.3f} {wall['t2']:>8.3f} "
                  f"{wall['t1'] / wall['t2']:>7.2f}x {paired:>6.2f}x {str(same):>5} | {ng:>9} {ratio:>8}", flush=True)


if __name__ == "__main__":
    main()
