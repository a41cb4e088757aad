#!/usr/bin/env python3
"""Reference THD of an ngspice waveform with numpy's FFT (tests/e2e/thd.rs runs this).

Runs `ngspice -b rectifier.cir` in OUT_DIR, writes the bridge input voltage v(b) twice as CSV
for `emt thd` (uniform.csv: ngspice `linearize` onto the 50 us TSTEP grid; raw.csv: ngspice's own
variable time points), and writes reference.json with numpy's fundamental, phase, DC, THD and
harmonics for both files and both THD modes, using the definition in docs/analysis.md:

- window: CYCLES whole cycles of F0 from the last sample at or before START;
- samples per cycle M: T / dt when the steps are uniform (relative spread <= 1e-6) and T / dt is
  within 1e-6 of an integer; otherwise M = ceil(T / median step * (1 - 1e-6)) with the upper
  median of the steps between the window's first sample and the last sample at or before its end,
  and the data are resampled linearly (numpy.interp) onto t_s + j T / M;
- single-sided amplitude 2|X_k| / L (DC: X_0 / L, Nyquist: |X_k| / L), fundamental = bin CYCLES;
- powergui THD: all bins above the fundamental up to Nyquist; harmonic THD: bins h * CYCLES,
  h = 2..MAX_ORDER.

Usage: ngspice_thd.py OUT_DIR
"""
import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np

F0, START, CYCLES, MAX_ORDER = 50.0, 0.1, 5, 50
HERE = os.path.dirname(os.path.abspath(__file__))


def run_ngspice(out):
    shutil.copy(os.path.join(HERE, "rectifier.cir"), out)
    r = subprocess.run(["ngspice", "-b", "rectifier.cir"], cwd=out, capture_output=True, text=True, timeout=600)
    if r.returncode != 0 or not os.path.exists(os.path.join(out, "uniform.txt")):
        sys.exit(f"ngspice failed ({r.returncode}):\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}")


def load(path):
    d = np.loadtxt(path)
    t, x = d[:, 0], d[:, 1]
    # ngspice may print two time points that round to the same decimal; keep the later one.
    keep = np.append(np.diff(t) > 0, True)
    return t[keep], x[keep]


def write_csv(path, t, x):
    with open(path, "w") as f:
        f.write("# made by tests/reference/ngspice_thd.py from ngspice -b rectifier.cir\n")
        f.write("time,v(b)\n")
        for a, b in zip(t, x):
            f.write(f"{float(a)!r},{float(b)!r}\n")


def analyse(t, x):
    T = 1.0 / F0
    tol = 1e-12 * abs(START)
    k0 = int(np.searchsorted(t, START + tol, side="right")) - 1
    ts = t[k0]
    te = ts + CYCLES * T
    assert te <= t[-1] + 1e-9 * T, "window outside the data"
    tol_e = 1e-12 * abs(te)
    k1 = max(int(np.searchsorted(t, te + tol_e, side="right")) - 1, k0 + 1)
    steps = np.diff(t[k0 : k1 + 1])
    h = np.sort(steps)[len(steps) // 2]
    ratio = T / h
    uniform = steps.max() - steps.min() <= 1e-6 * steps.max()
    direct = uniform and abs(ratio - round(ratio)) <= 1e-6 * ratio
    M = int(round(ratio)) if direct else int(math.ceil(ratio - 1e-6 * ratio))
    L = CYCLES * M
    if direct:
        w = x[k0 : k0 + L]
    else:
        grid = ts + np.arange(L) * (T / M)
        w = np.interp(grid, t, x)
    X = np.fft.rfft(w)
    amp = 2.0 * np.abs(X) / L
    amp[0] = X[0].real / L
    if L % 2 == 0:
        amp[-1] = np.abs(X[-1]) / L
    n = CYCLES
    fund = amp[n]
    pg = math.sqrt(float(np.sum(amp[n + 1 :] ** 2))) / fund * 100.0
    hk = [h * n for h in range(2, MAX_ORDER + 1) if h * n < len(amp)]
    hm = math.sqrt(float(np.sum(amp[hk] ** 2))) / fund * 100.0
    harmonics = [
        {"order": h, "magnitude": float(amp[h * n]), "percent": float(amp[h * n] / fund * 100.0)}
        for h in range(1, MAX_ORDER + 1)
        if h * n < len(amp)
    ]
    return {
        "samples_per_cycle": M,
        "resampled": not direct,
        "window_start": float(ts),
        "fundamental": float(fund),
        "fundamental_phase_deg": float(np.degrees(np.angle(X[n]))),
        "dc": float(amp[0]),
        "thd_percent_powergui": pg,
        "thd_percent_harmonic": hm,
        "harmonics": harmonics,
    }


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    run_ngspice(out)
    ref = {"f0": F0, "start": START, "cycles": CYCLES, "max_order": MAX_ORDER}
    for name in ("uniform", "raw"):
        t, x = load(os.path.join(out, name + ".txt"))
        write_csv(os.path.join(out, name + ".csv"), t, x)
        ref[name] = analyse(t, x)
    with open(os.path.join(out, "reference.json"), "w") as f:
        json.dump(ref, f, indent=1)


if __name__ == "__main__":
    main()
