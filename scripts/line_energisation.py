#!/usr/bin/env python3
"""The 400 kV, 150 km line energisation study of issue 17 (netlists/lines/energisation_400kv.inc):
receiving-end overvoltages in pu, Bergeron line against coupled pi-section cascades of growing
section count, without and with closing resistors; optionally a figure of the receiving-end
voltages. Prints the markdown tables of docs/validation.md ("Line energisation study").

    python3 scripts/line_energisation.py [--sections 10,20,40,80,160,320,640,1280,2560] [--dt 1u]
        [--emt target/release/emt] [--figure docs/img/lines/energisation_400kv.png]

pu: the peak phase-to-ground voltage of the rated voltage, sqrt(2/3) * 400 kV = 326.6 kV.
Peak: max |v| of each receiving-end phase over the whole run (0-60 ms). RMS error of a waveform
against a reference: rms(v - v_ref) / rms(v_ref) over the run, per phase (the worst phase given).
Needs numpy (and matplotlib for --figure).
"""
import argparse
import pathlib
import subprocess
import sys
import tempfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
INC = ROOT / "netlists" / "lines" / "energisation_400kv.inc"
PU = 400e3 * np.sqrt(2.0 / 3.0)
PHASES = ("a", "b", "c")


def simulate(emt, tmp, usepi, pir, nsec=160, dt=None):
    """Run the study circuit; return (t, [v_a, v_b, v_c] at the receiving end)."""
    name = f"e_{usepi}_{pir}_{nsec}_{dt}"
    net = tmp / f"{name}.cir"
    net.write_text(
        f"line study variant\n.param usepi={usepi} nsec={nsec} pir={pir}\n"
        f'.include "{INC}"\n.end\n'
    )
    out = tmp / f"{name}.csv"
    cmd = [str(emt), "sim", str(net), "-o", str(out)]
    if dt is not None:
        cmd += ["--dt", dt]
    for p in PHASES:
        cmd += ["--probe", f"v(rcv_{p})"]
    subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
    d = np.loadtxt(out, delimiter=",", skiprows=1)
    return d[:, 0], d[:, 1:4]


def peaks(v):
    """Max |v| per phase, pu."""
    return np.abs(v).max(axis=0) / PU


def rms_err(v, ref):
    """Per-phase RMS error of v against ref, relative to ref's RMS."""
    return np.sqrt(((v - ref) ** 2).mean(axis=0) / (ref**2).mean(axis=0))


def fmt(xs, spec="{:.3f}"):
    return " | ".join(spec.format(x) for x in xs)


def convergence(emt, tmp, sections, dt, pir):
    """The table of pi cascades against the finest, and the Bergeron line against each."""
    tb, vb = simulate(emt, tmp, 0, pir, dt=dt)
    runs = {n: simulate(emt, tmp, 1, pir, n, dt) for n in sections}
    for t, _ in runs.values():
        assert np.array_equal(t, tb), "time grids differ"
    nf = sections[-1]
    vf = runs[nf][1]
    print(f"\npir={pir}, dt={dt or 'netlist'}; reference: pi {nf} sections")
    print("| model | peak a | peak b | peak c (pu) | max peak diff to pi "
          f"{nf} | RMS diff to pi {nf} (worst phase) | RMS diff to previous | "
          "Bergeron peak diff | Bergeron RMS diff (worst phase) |")
    print("|---|---|---|---|---|---|---|---|---|")
    prev = None
    for n in sections:
        v = runs[n][1]
        pk = peaks(v)
        dpk = np.abs(pk / peaks(vf) - 1).max() * 100
        e = rms_err(v, vf).max() * 100
        ep = rms_err(v, prev).max() * 100 if prev is not None else float("nan")
        bp = np.abs(peaks(vb) / pk - 1).max() * 100
        be = rms_err(vb, v).max() * 100
        print(f"| pi {n} | {fmt(pk)} | {dpk:.2f} % | {e:.2f} % | {ep:.2f} % | "
              f"{bp:.2f} % | {be:.2f} % |")
        prev = v
    pk = peaks(vb)
    print(f"| Bergeron | {fmt(pk)} | {np.abs(pk / peaks(vf) - 1).max() * 100:.2f} % | "
          f"{rms_err(vb, vf).max() * 100:.2f} % | | | |")
    return tb, vb, runs


def segmented(emt, tmp, ref, nf):
    """The Bergeron line split into n equal segments (each with its R lumped R/4, R/2, R/4)
    against the finest pi cascade `ref` (no closing resistors): the single line's difference
    is the lumping of its resistance, halved by each doubling of n."""
    src = INC.read_text()
    old = next(x for x in src.splitlines() if x.startswith(".emt line L1") and "model=pi" not in x)
    data = "r1={r1} l1={l1} c1={c1} r0={r0} l0={l0} c0={c0}"
    print(f"\nBergeron line in n segments against pi {nf} (no closing resistors)")
    print("| segments | peak a | peak b | peak c (pu) | max peak diff | RMS diff (worst phase) |")
    print("|---|---|---|---|---|---|")
    for n in (1, 2, 4, 8):
        segs = []
        for k in range(n):
            a = [f"snd_{p}" if k == 0 else f"j{k}_{p}" for p in PHASES]
            b = [f"rcv_{p}" if k == n - 1 else f"j{k + 1}_{p}" for p in PHASES]
            segs.append(f".emt line L1s{k} {' '.join(a)} {' '.join(b)} {data} length={{km*1k/{n}}}")
        inc = tmp / f"seg{n}.inc"
        inc.write_text(src.replace(old, "\n".join(segs)))
        net = tmp / f"seg{n}.cir"
        net.write_text(f'segments\n.param usepi=0 nsec=1 pir=0\n.include "{inc}"\n.end\n')
        out = tmp / f"seg{n}.csv"
        cmd = [str(emt), "sim", str(net), "-o", str(out)]
        for p in PHASES:
            cmd += ["--probe", f"v(rcv_{p})"]
        subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
        v = np.loadtxt(out, delimiter=",", skiprows=1)[:, 1:4]
        pk = peaks(v)
        dpk = np.abs(pk / peaks(ref) - 1).max() * 100
        print(f"| {n} | {fmt(pk)} | {dpk:.2f} % | {rms_err(v, ref).max() * 100:.2f} % |")


def steady_state(emt, tmp):
    """The 50 Hz receiving-end amplitude 0.56-0.6 s after energisation (Bergeron line, no
    resistors) against the phasor solution of the source behind the exact distributed line."""
    net = tmp / "steady.cir"
    net.write_text(f'steady state\n.param usepi=0 nsec=1 pir=0\n.include "{INC}"\n.end\n')
    out = tmp / "steady.csv"
    cmd = [str(emt), "sim", str(net), "--tstop", "0.6", "-o", str(out)]
    cmd += ["--probe", "v(rcv_a)", "--probe", "v(snd_a)"]
    subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
    d = np.loadtxt(out, delimiter=",", skiprows=1)
    t, w = d[:, 0], 2 * np.pi * 50
    m = (t >= 0.56 - 1e-9) & (t < 0.6 - 1e-9)  # two whole cycles
    amp = [abs(2 * np.mean(d[m, k] * np.exp(-1j * w * t[m]))) / PU for k in (1, 2)]
    # the netlist's data: line per metre, source 10 GVA at X/R 15 (uncoupled, so X0 = X1)
    z, y, length = 0.03e-3 + 1j * w * 0.93e-6, 1j * w * 12.5e-12, 150e3
    g, zc = np.sqrt(z * y), np.sqrt(z / y)
    zin = zc / np.tanh(g * length)
    zs = 400e3**2 / 10e9 / np.sqrt(1 + 15**2) * (1 + 15j)
    vs = zin / (zs + zin)
    vr = vs / np.cosh(g * length)
    print("\nsteady state (phase a, pu): | end | emt (0.56-0.6 s, 50 Hz DFT) | phasor |")
    print(f"| receiving | {amp[0]:.5f} | {abs(vr):.5f} |")
    print(f"| sending | {amp[1]:.5f} | {abs(vs):.5f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--emt", default=str(ROOT / "target" / "release" / "emt"))
    ap.add_argument("--sections", default="10,20,40,80,160,320,640,1280,2560")
    ap.add_argument("--dt", default=None, help="time step (default: the netlist's 1 us)")
    ap.add_argument("--pir", default="0,1", help="closing-resistor variants to run")
    ap.add_argument("--figure", default=None, help="PNG of the receiving-end voltages")
    a = ap.parse_args()
    sections = [int(x) for x in a.sections.split(",")]
    results = {}
    with tempfile.TemporaryDirectory() as d:
        tmp = pathlib.Path(d)
        for pir in [int(x) for x in a.pir.split(",")]:
            results[pir] = convergence(a.emt, tmp, sections, a.dt, pir)
        if 0 in results and a.dt is None:
            segmented(a.emt, tmp, results[0][2][sections[-1]][1], sections[-1])
        steady_state(a.emt, tmp)
    if a.figure:
        figure(a.figure, results, sections[-1])
    return 0


def figure(path, results, nf):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 1, figsize=(9, 3.4 * len(results)), squeeze=False)
    for ax, (pir, (t, vb, runs)) in zip(axes[:, 0], sorted(results.items())):
        vf = runs[nf][1]
        for k, p in enumerate(PHASES):
            (line,) = ax.plot(t * 1e3, vb[:, k] / PU, lw=0.9, label=f"{p}: Bergeron")
            ax.plot(t * 1e3, vf[:, k] / PU, lw=0.6, ls="--", color=line.get_color(),
                    label=f"{p}: pi {nf}")
        what = "with 400 ohm closing resistors" if pir else "without closing resistors"
        ax.set_title(f"Receiving-end voltages, 150 km 400 kV line energised {what}")
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("v / (sqrt(2/3) 400 kV)")
        ax.set_xlim(0, 40)
        ax.grid(alpha=0.3)
        ax.legend(ncol=3, fontsize=8, loc="lower right")
    fig.tight_layout()
    pathlib.Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"\nfigure: {path}")


if __name__ == "__main__":
    sys.exit(main())
