#!/usr/bin/env python3
"""Benchmark: DPsim 1.4 (EMT domain, KLU) and `emt sim` on the same two three-phase networks.

Networks (both 11 kV line-to-line, 50 Hz, cosine sources, zero initial state, 1 us steps):
  rl3   the source behind 0.5 ohm + 5 mH, a star load of 10 ohm + 20 mH per phase (the network of
        netlists/xval/a_rl_load.cir with a grounded star: balanced, so the neutral is at 0 V either way);
  line  the same source and source impedance, a 50 km nominal pi-section line (R 0.1 ohm/km,
        L 1.3 mH/km, C 9 nF/km, no coupling between phases: DPsim's PiLine takes per-phase matrices),
        the same RL load at its far end.
Set-ups, run in turn (alternated) `--runs` times each; the table has their medians:
  DPsim         `sim.run()` without a logger (import and set-up excluded, as DPsim's own timings are);
  DPsim log     the same with a logger of the three load voltages (DPsim writes a CSV);
  emt COMTRADE  the whole `emt sim -o x.cfg` process (parse, compile, run, write the three load voltages);
  emt CSV       the whole `emt sim -o x.csv` process;
  ngspice run   `ngspice -b` on the same netlist with a `.control` block that only runs it (the
                three load voltages kept in memory, nothing written: `ngspice_netlist`);
  ngspice text  the same, then `wrdata` of the three load voltages to a text file.
It also checks that both simulators computed the same thing: the RMS difference of the load voltage
of phase a against DPsim's logged one (after t = 0), relative to its RMS (printed; it is not a
pass/fail; DPsim logs 6 decimals). On the line network the first cycles differ by a few tenths of a
per cent (DPsim's PiLine starts its inner states from its own initialisation and adds 1e-6 S
shunts by default in some versions); the steady state agrees to about 5e-6 (measured over 0.3 s).

Targets of issue 24: emt at least 10x DPsim without output on rl3 (compare "DPsim" with
"emt COMTRADE", the emt process writing its output against DPsim writing nothing), and 60x ngspice
on rl3 (the "ng run/cfg" column: ngspice writing nothing against the emt process writing
COMTRADE; "ng text/CSV" is both writing text). `--no-ngspice` leaves ngspice out.

DPsim comes from PyPI (`pip install dpsim`, a 58 MB wheel); the script runs it in this Python, so
install it into a venv and run the script with that venv's python:
  python3 -m venv /tmp/dpv && /tmp/dpv/bin/pip install dpsim numpy
  /tmp/dpv/bin/python tests/bench/dpsim_bench.py [--emt PATH] [--runs N] [--tstop S]
(build first: cargo build --release -p emt-cli).
"""
import os
import statistics
import sys
import tempfile
import time

import numpy as np

from benchlib import banner, check_tools, parser, timed

F = 50.0
VLL = 11e3
RS, LS, RL, LL = 0.5, 5e-3, 10.0, 20e-3
KM, R_KM, L_KM, C_KM = 50.0, 0.1, 1.3e-3, 9e-9


def emt_netlist(net, tstop):
    """The emt netlist of `net` (plain SPICE: cosine = SIN with phase 90 degrees)."""
    vpk = VLL * (2.0 / 3.0) ** 0.5
    out = [f"dpsim bench {net}", f".param vpk={vpk!r}"]
    for ph, deg in zip("abc", (90, -30, 210)):
        out.append(f"VS{ph} s{ph} 0 SIN(0 {{vpk}} {F} 0 0 {deg})")
        out.append(f"RS{ph} s{ph} m{ph} {RS}")
        out.append(f"LS{ph} m{ph} {'l' if net == 'rl3' else 'p'}{ph} {LS}")
        if net == "line":
            r, l, c = R_KM * KM, L_KM * KM, C_KM * KM
            out.append(f"CP{ph} p{ph} 0 {c / 2!r}")
            out.append(f"RT{ph} p{ph} q{ph} {r!r}")
            out.append(f"LT{ph} q{ph} l{ph} {l!r}")
            out.append(f"CQ{ph} l{ph} 0 {c / 2!r}")
        out.append(f"RL{ph} l{ph} n{ph} {RL}")
        out.append(f"LL{ph} n{ph} 0 {LL}")
    out.append(f".tran 1u {tstop!r} 0 1u uic")
    out.append(".save v(la) v(lb) v(lc)")
    out.append(".end")
    return "\n".join(out) + "\n"


def ngspice_netlist(net, tstop, write=None):
    """`emt_netlist` for `ngspice -b`: a `.control` block that runs it (batch mode runs nothing
    without one or a `.print`), then, with `write`, writes the three load voltages there."""
    lines = emt_netlist(net, tstop).splitlines()[:-1]
    lines += [".control", "run"]
    if write:
        lines += ["set wr_singlescale", "option numdgt=12", f"wrdata {write} v(la) v(lb) v(lc)"]
    lines += ["quit 0", ".endc", ".end"]  # (without `quit` batch mode ends with status 1)
    return "\n".join(lines) + "\n"


def dpsim_run(dpsimpy, net, tstop, log_dir=None):
    """Build `net` in DPsim and run it; the wall time of `sim.run()`, s."""
    gnd = dpsimpy.emt.SimNode.gnd
    names = ["s", "m", "l", "n"] + (["p"] if net == "line" else [])
    n = {k: dpsimpy.emt.SimNode(k, dpsimpy.PhaseType.ABC) for k in names}
    m = dpsimpy.Math.single_phase_parameter_to_three_phase

    def comp(kind, name, value, a, b):
        c = getattr(dpsimpy.emt.ph3, kind)(name)
        c.set_parameters(m(value))
        c.connect([a, b])
        return c

    vs = dpsimpy.emt.ph3.VoltageSource("vs")
    vs.set_parameters(dpsimpy.Math.single_phase_variable_to_three_phase(complex(VLL, 0)), F)
    vs.connect([gnd, n["s"]])
    comps = [vs, comp("Resistor", "rs", RS, n["s"], n["m"])]
    if net == "rl3":
        comps.append(comp("Inductor", "ls", LS, n["m"], n["l"]))
    else:
        comps.append(comp("Inductor", "ls", LS, n["m"], n["p"]))
        line = dpsimpy.emt.ph3.PiLine("line")
        line.set_parameters(m(R_KM * KM), m(L_KM * KM), m(C_KM * KM))
        line.connect([n["p"], n["l"]])
        comps.append(line)
    comps += [comp("Resistor", "rl", RL, n["l"], n["n"]), comp("Inductor", "ll", LL, n["n"], gnd)]
    name = f"emtbench_{net}"
    sysm = dpsimpy.SystemTopology(F, list(n.values()), comps)
    sim = dpsimpy.Simulation(name, dpsimpy.LogLevel.off)
    sim.set_system(sysm)
    sim.set_domain(dpsimpy.Domain.EMT)
    sim.set_time_step(1e-6)
    sim.set_final_time(tstop)
    if log_dir is not None:
        lg = dpsimpy.Logger(name)
        lg.log_attribute("v_l", "v", n["l"])
        sim.add_logger(lg)
    t0 = time.perf_counter()
    sim.run()
    return time.perf_counter() - t0


def rel_rms_diff(emt_csv, dpsim_csv):
    """RMS of (emt v(la) - DPsim v_l_0) relative to DPsim's RMS: over all rows after t = 0 (DPsim's
    t = 0 row holds zeros, written before its first step; emt's holds the t = 0 solution), and over
    the last 20 ms (the steady state once the start-up has decayed)."""
    e = np.loadtxt(emt_csv, delimiter=",", skiprows=1, usecols=(0, 1))
    d = np.loadtxt(dpsim_csv, delimiter=",", skiprows=1, usecols=(0, 1))
    k = min(len(e), len(d))
    if k < 2 or np.max(np.abs(e[:k, 0] - d[:k, 0])) > 1e-9:
        return float("nan"), float("nan")

    def rel(a):
        diff = e[a:k, 1] - d[a:k, 1]
        return float(np.sqrt(np.mean(diff**2)) / np.sqrt(np.mean(d[a:k, 1] ** 2)))

    return rel(1), rel(max(1, k - 20000))


def main():
    ap = parser(__doc__)
    ap.add_argument("--tstop", type=float, default=1.0, help="simulated time, s (default 1)")
    ap.add_argument("--nets", default="rl3,line")
    ap.add_argument("--no-ngspice", action="store_true", help="leave ngspice out")
    a = ap.parse_args()
    a.emt = os.path.abspath(a.emt)
    ng = not a.no_ngspice
    check_tools(a.emt, ngspice=ng)
    try:
        import dpsimpy
    except ImportError:
        sys.exit("DPsim is needed in this Python: python3 -m venv /tmp/dpv && /tmp/dpv/bin/pip install dpsim numpy")
    banner(a.runs)
    print(f"{'net':<5} {'DPsim':>7} {'DPsim log':>9} {'emt cfg':>8} {'emt CSV':>8} | {'DPsim/cfg':>9}"
          f" {'log/CSV':>8} | {'emt cpu cfg':>11} | {'ng run':>7} {'ng text':>7} | {'ng run/cfg':>10}"
          f" {'ng text/CSV':>11} | v(la) rel RMS diff: all, last 20 ms")
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)  # DPsim writes logs/ into the working directory
        try:
            for net in a.nets.split(","):
                path = os.path.join(tmp, f"{net}.cir")
                with open(path, "w") as f:
                    f.write(emt_netlist(net, a.tstop))
                ng_run, ng_text = (os.path.join(tmp, f"ng_{k}_{net}.cir") for k in ("run", "text"))
                for p, w in ((ng_run, None), (ng_text, os.path.join(tmp, "ng.txt"))):
                    with open(p, "w") as f:
                        f.write(ngspice_netlist(net, a.tstop, w))
                t = {"dp": [], "dplog": [], "cfg": [], "csv": [], "cpu": [], "ngr": [], "ngt": []}
                for _ in range(a.runs):
                    # os.sync() before each timed run (outside its timing): every run starts with
                    # no other run's dirty pages in the write-back queue (emt syncs its result
                    # files before renaming them into place, and would otherwise wait behind the
                    # previous run's logs)
                    os.sync()
                    t["dp"].append(dpsim_run(dpsimpy, net, a.tstop))
                    os.sync()
                    t["dplog"].append(dpsim_run(dpsimpy, net, a.tstop, log_dir=tmp))
                    os.sync()
                    w, c = timed([a.emt, "sim", path, "-o", "x.cfg"], tmp)
                    t["cfg"].append(w)
                    t["cpu"].append(c)
                    os.sync()
                    w, _ = timed([a.emt, "sim", path, "-o", "x.csv"], tmp)
                    t["csv"].append(w)
                    if ng:
                        os.sync()
                        t["ngr"].append(timed(["ngspice", "-b", ng_run], tmp)[0])
                        os.sync()
                        t["ngt"].append(timed(["ngspice", "-b", ng_text], tmp)[0])
                md = {k: statistics.median(v) if v else float("nan") for k, v in t.items()}
                diff = rel_rms_diff(os.path.join(tmp, "x.csv"), os.path.join(tmp, "logs", f"emtbench_{net}.csv"))
                print(f"{net:<5} {md['dp']:7.3f} {md['dplog']:9.3f} {md['cfg']:8.3f} {md['csv']:8.3f} |"
                      f" {md['dp'] / md['cfg']:8.1f}x {md['dplog'] / md['csv']:7.1f}x | {md['cpu']:11.3f} |"
                      f" {md['ngr']:7.3f} {md['ngt']:7.3f} | {md['ngr'] / md['cfg']:9.1f}x"
                      f" {md['ngt'] / md['csv']:10.1f}x | {diff[0]:.2e} {diff[1]:.2e}")
        finally:
            os.chdir(cwd)


if __name__ == "__main__":
    main()
