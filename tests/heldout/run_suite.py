#!/usr/bin/env python3
"""The held-out suite: public SPICE netlists written by others (origins in README.md), each run in
ngspice and in emt. Reports per netlist whether ngspice runs it (a transient analysis), whether emt
accepts it or refuses it (its first error, and whether the refused feature is outside EMT's scope),
and the % RMS difference on the node voltages both write (ngspice interpolated onto emt's rows).

Usage: python3 tests/heldout/run_suite.py [--emt target/release/emt] [--markdown]
Needs ngspice on PATH. Deterministic (no randomness, fixed file order); not in CI.
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
NETLISTS = os.path.join(HERE, "netlists")

# refusals of features outside EMT's scope: (pattern in emt's error, the feature)
# (matched on the message without its file:line:col)
OUT_OF_SCOPE = [
    (r"element type `[MQJZ]`|MOSFET|BJT|JFET", "semiconductor devices (M, Q, J, Z)"),
    (r"XSPICE|`A` element", "XSPICE code models (A)"),
    (r"element type `[YUP]`|TXL|CPL", "lossy/coupled RLGC lines (Y/TXL, U, P/CPL)"),
    (r"transient noise|TRNOISE|TRRANDOM", "noise sources"),
]


def ngspice_deck(text):
    """The netlist for ngspice in batch mode: `.control` blocks removed (a `tran` command in them
    becomes a `.tran` line when the netlist has none)."""
    out, tran, inside = [], None, False
    for line in text.splitlines():
        low = line.strip().lower()
        if low.startswith(".control"):
            inside = True
            continue
        if low.startswith(".endc"):
            inside = False
            continue
        if inside:
            m = re.match(r"tran\s+(.*)", low)
            if m and tran is None:
                tran = ".tran " + m.group(1).split(";")[0]
            continue
        out.append(line)
    has_tran = any(l.strip().lower().startswith(".tran") for l in out)
    if not has_tran and tran:
        end = next((i for i, l in enumerate(out) if l.strip().lower() == ".end"), len(out))
        out.insert(end, tran)
        has_tran = True
    return "\n".join(out) + "\n", has_tran


def read_raw(path):
    """An ASCII ngspice raw file: (names, values[points, vars])."""
    names, rows, n = [], [], 0
    with open(path, errors="replace") as f:
        lines = f.read().splitlines()
    i = 0
    while i < len(lines):
        l = lines[i]
        if l.startswith("No. Variables:"):
            n = int(l.split(":")[1])
        elif l.startswith("Variables:"):
            for k in range(n):
                names.append(lines[i + 1 + k].split()[1].lower())
            i += n
        elif l.startswith("Values:"):
            vals = []
            for l2 in lines[i + 1:]:
                parts = l2.split()
                if not parts:
                    continue
                if l2[0].isalpha():
                    break  # the header of a further plot (e.g. a `.pss` after the `.tran`)
                vals.append(float(parts[-1].split(",")[0]))
            rows = np.array(vals[: (len(vals) // n) * n]).reshape(-1, n)
            break
        i += 1
    return names, rows


def run_ngspice(deck, tmp):
    path = os.path.join(tmp, "ng.cir")
    raw = os.path.join(tmp, "ng.raw")
    with open(path, "w") as f:
        f.write(deck)
    env = dict(os.environ, SPICE_ASCIIRAWFILE="1")
    try:
        p = subprocess.run(["ngspice", "-b", "-r", raw, path], capture_output=True, text=True,
                           timeout=120, env=env, cwd=tmp)
    except subprocess.TimeoutExpired:
        return None, "ngspice timed out"
    if not os.path.exists(raw):
        err = [l for l in (p.stdout + p.stderr).splitlines() if "rror" in l]
        return None, (err[0] if err else "no output")
    # a run that stopped on the way (e.g. "Timestep too small") leaves a partial raw file
    aborted = [l for l in (p.stdout + p.stderr).splitlines()
               if "aborted" in l or "too small" in l]
    if p.returncode != 0 and aborted:
        return None, "failed: " + aborted[0].strip()
    names, vals = read_raw(raw)
    if len(vals) == 0 or not names or names[0] != "time":
        return None, "no transient output"
    return (names, vals), None


def run_emt(emt, path, probes, tmp):
    out = os.path.join(tmp, "emt.csv")
    cmd = [emt, "sim", path, "-o", out]
    for p in probes:
        cmd += ["--probe", p]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=os.path.dirname(path))
    except subprocess.TimeoutExpired:
        return None, "emt timed out"
    if p.returncode != 0:
        err = [l for l in p.stderr.splitlines() if "error" in l.lower()] or p.stderr.splitlines()
        return None, (err[0].strip() if err else f"exit {p.returncode}")
    with open(out) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
    return ([h.strip().lower() for h in header], data), None


def scope(reason):
    reason = re.sub(r"^(error: )?\S+:\d+:\d+: ", "", reason)
    for pat, what in OUT_OF_SCOPE:
        if re.search(pat, reason, re.IGNORECASE):
            return what
    return None


def compare(ng, em):
    """Worst % RMS difference over the node voltages both have (relative to ngspice's RMS)."""
    (nn, nv), (en, ev) = ng, em
    worst, which, common = 0.0, None, 0
    t_ng, t_em = nv[:, 0], ev[:, 0]
    keep = t_em <= t_ng[-1] * (1 + 1e-9)
    for j, name in enumerate(en):
        if j == 0 or name not in nn or not name.startswith("v("):
            continue
        k = nn.index(name)
        ref = np.interp(t_em[keep], t_ng, nv[:, k])
        got = ev[keep, j]
        scale = max(np.sqrt(np.mean(ref ** 2)), 1e-9)
        err = 100.0 * np.sqrt(np.mean((got - ref) ** 2)) / scale
        common += 1
        if err >= worst:
            worst, which = err, name
    return (worst, which, common) if common else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--emt", default=os.path.join(HERE, "..", "..", "target", "release", "emt"))
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args()
    emt = os.path.abspath(a.emt)
    files = sorted(f for f in os.listdir(NETLISTS) if re.search(r"\.(cir|sp|net|spice|spi)$", f))
    rows = []
    for name in files:
        path = os.path.join(NETLISTS, name)
        with open(path, errors="replace") as f:
            text = f.read()
        with tempfile.TemporaryDirectory() as tmp:
            deck, has_tran = ngspice_deck(text)
            ng, ng_err = run_ngspice(deck, tmp) if has_tran else (None, "no transient analysis")
            row = {"name": name, "ngspice": ng_err or "ok"}
            if ng is None:
                row.update(emt="-", scope="-", rms="-")
                rows.append(row)
                continue
            em, em_err = run_emt(emt, path, [], tmp)
            if em is None:
                row.update(emt="refused: " + em_err, scope=scope(em_err) or "in scope", rms="-")
                rows.append(row)
                continue
            # the node voltages ngspice writes at the top level, as emt probes
            volts = [n for n in ng[0][1:] if n.startswith("v(") and "." not in n and "#" not in n]
            em2, err2 = run_emt(emt, path, volts, tmp) if volts else (None, "no node voltages")
            if em2 is not None:
                em = em2
            c = compare(ng, em)
            row.update(emt="accepted", scope="-",
                       rms="-" if c is None else f"{c[0]:.3g} ({c[1]}, {c[2]} probes)")
            row["err"] = None if c is None else c[0]
            rows.append(row)
    ran = [r for r in rows if r["ngspice"] == "ok"]
    acc = [r for r in ran if r["emt"] == "accepted"]
    oos = [r for r in ran if r["emt"].startswith("refused") and r["scope"] != "in scope"]
    agree = [r for r in acc if r.get("err") is not None and r["err"] <= 1.0]
    compared = [r for r in acc if r.get("err") is not None]
    if a.markdown:
        print("| netlist | ngspice | emt | refused feature outside EMT's scope | worst % RMS (probe) |")
        print("|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['name']} | {r['ngspice']} | {r['emt'].replace('|', '/')} | {r['scope']} | {r['rms']} |")
    else:
        for r in rows:
            print(f"{r['name']}: ngspice {r['ngspice']}; emt {r['emt']}; scope {r['scope']}; rms {r['rms']}")
    print()
    n = max(len(ran), 1)
    print(f"ngspice runs {len(ran)} of {len(rows)}; of those emt accepts {len(acc)} and refuses "
          f"{len(oos)} for features outside its scope: {100.0 * (len(acc) + len(oos)) / n:.0f} % "
          f"(target >= 90 %)")
    m = max(len(compared), 1)
    print(f"of {len(compared)} accepted with common probes, {len(agree)} agree within 1 % RMS: "
          f"{100.0 * len(agree) / m:.0f} % (target >= 90 %)")


if __name__ == "__main__":
    sys.exit(main())
