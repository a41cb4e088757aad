#!/usr/bin/env python3
"""The T2 energisation study of docs/inrush.md (issue 18): the DVR test system's 115/11 kV feeder-1
transformer T2 energised with residual flux, its saturable core (netlists/studies/t2_inrush.inc).
Runs `emt sim` on three variants (residual flux +0.8/-0.4/-0.4 pu; no residual flux; the linear
core of the DVR system as the baseline of the same start), the second harmonic of the inrush with
`emt thd --mode harmonic --json` (one-cycle windows), and the PCC voltage's one-cycle RMS against
the baseline. Prints the markdown tables of docs/inrush.md; optionally draws the figure.

    python3 scripts/t2_inrush.py [--emt target/release/emt] [--tstop 1] [--dt 10u]
        [--figure docs/img/inrush/t2_inrush.png]

pu: HV line current, of the rated peak sqrt(2) * 15 MVA / (sqrt(3) * 115 kV) = 106.5 A; PCC voltage,
of the nominal 11 kV / sqrt(3) rms. Needs numpy (and matplotlib for --figure).
"""
import argparse
import csv
import json
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
INC = ROOT / "netlists" / "studies" / "t2_inrush.inc"
I_PU = np.sqrt(2.0) * 15e6 / (np.sqrt(3.0) * 115e3)
V_PU = 11e3 / np.sqrt(3.0)
F0 = 50.0
VARIANTS = {
    "residual": "sat=1 ph=0 phi0a=0.8 phi0b=-0.4 phi0c=-0.4",
    "no residual": "sat=1 ph=0 phi0a=0 phi0b=0 phi0c=0",
    "linear core": "sat=0 ph=0 phi0a=0 phi0b=0 phi0c=0",
}
CURRENTS = ["i(xl1.ra)", "i(xl1.rb)", "i(xl1.rc)"]
PCC = ["v(pcc_a)", "v(pcc_b)", "v(pcc_c)"]
FLUX = ["phi(t2.a.sat)", "phi(t2.b.sat)", "phi(t2.c.sat)"]


def simulate(emt, tmp, name, params, tstop, dt):
    """Run one variant; return (csv path, columns by name, emt's --stats text, wall time)."""
    net = tmp / f"{name.replace(' ', '_')}.cir"
    net.write_text(f"T2 inrush variant\n.param {params}\n.include \"{INC}\"\n.end\n")
    out = tmp / f"{name.replace(' ', '_')}.csv"
    probes = CURRENTS + PCC + (FLUX if "sat=1" in params else [])
    cmd = [str(emt), "sim", str(net), "-o", str(out), "--stats", "--tstop", tstop, "--dt", dt]
    for p in probes:
        cmd += ["--probe", p]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"emt sim failed for {name}:\n{r.stderr}")
    with open(out) as f:
        rows = csv.reader(f)
        head = next(rows)
        data = np.array([[float(x) for x in row] for row in rows])
    return out, {h: data[:, k] for k, h in enumerate(head)}, r.stderr, wall


def thd(emt, path, signal, start):
    """`emt thd` of one cycle from `start`: (fundamental, 2nd, DC) magnitudes."""
    cmd = [str(emt), "thd", str(path), "--signal", signal, "--start", str(start),
           "--cycles", "1", "--mode", "harmonic", "--max-order", "5", "--json"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"emt thd failed: {r.stderr}")
    j = json.loads(r.stdout)
    h2 = next(h["magnitude"] for h in j["harmonics"] if h["order"] == 2)
    return j["fundamental"], h2, j["dc"]


def cycle_rms(t, x, starts):
    """One-cycle RMS of x over [s, s + 1/F0) for each start s."""
    out = []
    for s in starts:
        m = (t >= s - 1e-9) & (t < s + 1.0 / F0 - 1e-9)
        out.append(np.sqrt(np.mean(x[m] ** 2)))
    return np.array(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--emt", default=str(ROOT / "target" / "release" / "emt"))
    ap.add_argument("--tstop", default="1")
    ap.add_argument("--dt", default="10u")
    ap.add_argument("--figure")
    a = ap.parse_args()
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="t2_inrush_"))
    runs = {n: simulate(a.emt, tmp, n, p, a.tstop, a.dt) for n, p in VARIANTS.items()}
    t = runs["residual"][1]["time"]
    tstop = t[-1]
    starts = np.arange(0.0, tstop - 1.0 / F0 + 1e-9, 1.0 / F0)

    print("### Inrush (HV line currents into T2, pu of 106.5 A)\n")
    print("| variant | peak a | peak b | peak c | cycle 10 peak (max phase) | last cycle peak |")
    print("|---|---|---|---|---|---|")
    for n, (_, c, _, _) in runs.items():
        pk = [np.abs(c[s][t < 1.0 / F0]).max() / I_PU for s in CURRENTS]
        def cyc(s0):
            m = (t >= s0 - 1e-9) & (t < s0 + 1.0 / F0 - 1e-9)
            return max(np.abs(c[s][m]).max() for s in CURRENTS) / I_PU
        print(f"| {n} | {pk[0]:.3f} | {pk[1]:.3f} | {pk[2]:.3f} | {cyc(9 / F0):.3f} | "
              f"{cyc(starts[-1]):.3f} |")

    print("\n### Second harmonic (one-cycle windows, `emt thd --mode harmonic`), % of the fundamental\n")
    win = [0.0, 0.1, 0.2, 0.5, float(starts[-1])]
    print("| variant | phase | " + " | ".join(f"from {w:g} s" for w in win) + " |")
    print("|---|---|" + "---|" * len(win))
    h2_series = {}
    for n in ("residual", "no residual"):
        path = runs[n][0]
        for s in CURRENTS:
            vals = []
            for w in win:
                f1, h2, _ = thd(a.emt, path, s, w)
                vals.append(100.0 * h2 / f1)
            print(f"| {n} | {s} | " + " | ".join(f"{v:.1f}" for v in vals) + " |")
        # phase a per cycle, for the figure
        h2_series[n] = [100.0 * (lambda r: r[1] / r[0])(thd(a.emt, path, CURRENTS[0], s))
                        for s in starts[::5]]

    print("\n### PCC voltage (one-cycle RMS, pu of 11 kV / sqrt(3))\n")
    base = {s: cycle_rms(t, runs["linear core"][1][s], starts) for s in PCC}
    print("| variant | phase | min (at s) | baseline there | deficit | < 0.9 pu for | "
          "deficit > 1 % until | at the end (baseline) |")
    print("|---|---|---|---|---|---|---|---|")
    rms_series = {}
    for n in ("residual", "no residual"):
        for s in PCC:
            r = cycle_rms(t, runs[n][1][s], starts) / V_PU
            b = base[s] / V_PU
            rms_series[(n, s)] = r
            k = int(np.argmin(r))
            below = np.sum(r < 0.9) / F0
            deficit = b - r
            last = np.nonzero(deficit > 0.01)[0]
            until = f"{starts[last[-1]] + 1.0 / F0:.2f} s" if len(last) else "never"
            print(f"| {n} | {s} | {r[k]:.4f} ({starts[k]:.2f}) | {b[k]:.4f} | "
                  f"{100 * (b[k] - r[k]):.2f} % | {below:.2f} s | {until} | "
                  f"{r[-1]:.4f} ({b[-1]:.4f}) |")

    print("\n### Cost (`emt sim --stats`)\n")
    for n, (_, _, stats, wall) in runs.items():
        first = next(l for l in stats.splitlines() if l.startswith("emt sim:"))
        print(f"- {n}: {first[len('emt sim: '):]} (script wall {wall:.2f} s)")

    if a.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        c = runs["residual"][1]
        fig, ax = plt.subplots(4, 1, figsize=(9, 12))
        for s in CURRENTS:
            ax[0].plot(t * 1e3, c[s] / I_PU, lw=0.7, label=s)
        ax[0].set_xlim(0, 200)
        ax[0].set_ylabel("HV line current (pu)")
        ax[0].set_title("T2 energised with residual flux +0.8 / -0.4 / -0.4 pu (first 200 ms)")
        ax[0].legend(loc="upper right")
        for s in FLUX:
            ax[1].plot(t * 1e3, c[s] / (np.sqrt(2.0) * 115e3 / (2 * np.pi * F0)), lw=0.7, label=s)
        ax[1].set_xlim(0, 200)
        ax[1].set_ylabel("core flux (pu)")
        ax[1].legend(loc="upper right")
        for n, ls in (("residual", "-"), ("no residual", "--")):
            for s in PCC:
                ax[2].plot(starts + 0.5 / F0, rms_series[(n, s)], ls=ls, lw=0.9,
                           label=f"{s} {n}")
        for s in PCC:
            ax[2].plot(starts + 0.5 / F0, base[s] / V_PU, ls=":", lw=0.9, color="k")
        ax[2].set_ylabel("PCC one-cycle RMS (pu)")
        ax[2].set_title("PCC voltage (dotted: linear-core baseline of the same start)")
        ax[2].legend(loc="lower right", fontsize=7, ncol=2)
        for n, ls in (("residual", "-"), ("no residual", "--")):
            ax[3].plot(starts[::5] + 0.5 / F0, h2_series[n], ls=ls, marker=".", label=n)
        ax[3].set_ylabel("2nd harmonic, phase a (% of fund.)")
        ax[3].set_xlabel("time (s)" if True else "")
        ax[3].legend(loc="upper right")
        for x in ax[:2]:
            x.set_xlabel("time (ms)")
        ax[2].set_xlabel("time (s)")
        for x in ax:
            x.grid(alpha=0.3)
        fig.tight_layout()
        pathlib.Path(a.figure).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(a.figure, dpi=110)
        print(f"\nfigure: {a.figure}", file=sys.stderr)


if __name__ == "__main__":
    main()
