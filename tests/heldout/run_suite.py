#!/usr/bin/env python3
"""The held-out suite: public SPICE netlists written by others (origins in README.md), each run in
ngspice and in emt. Reports per netlist whether ngspice runs it (a transient analysis), whether emt
accepts it or refuses it (its first error, and whether the refused feature is outside EMT's scope),
and the % RMS difference on the node voltages both write (ngspice interpolated onto emt's rows).

Usage: python3 tests/heldout/run_suite.py [--emt target/release/emt] [--markdown] [--refine N]
       [--only SUBSTRING]
With --refine N, every accepted netlist is compared a second time against ngspice run with its
time step limited to TSTEP/N (TMAX, when that gives at most MAX_REFINED_POINTS points): a check
of whether ngspice's own result, the reference, has converged. The targets are counted on the
netlists as written (the first comparison). Needs ngspice on PATH. Deterministic (no randomness, fixed file order); not in CI.
"""

import argparse
import os
import re
import shutil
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


SUFFIX = {"t": 1e12, "g": 1e9, "meg": 1e6, "k": 1e3, "mil": 25.4e-6, "m": 1e-3, "u": 1e-6,
          "n": 1e-9, "p": 1e-12, "f": 1e-15}
MAX_REFINED_POINTS = 400_000


def spice_number(tok):
    """A SPICE number with its scale suffix (units after it ignored); None if it is none."""
    m = re.match(r"([+-]?(?:\d+\.?\d*|\.\d+)(?:e[+-]?\d+)?)([a-z]*)", tok.lower())
    if not m:
        return None
    x, tail = float(m.group(1)), m.group(2)
    for suf in ("meg", "mil"):
        if tail.startswith(suf):
            return x * SUFFIX[suf]
    return x * SUFFIX.get(tail[:1], 1.0) if tail else x


def refined(deck, div):
    """`deck` with its `.tran` step limited to TSTEP/div (TMAX; the smaller with a given TMAX),
    or None when that gives more than MAX_REFINED_POINTS points."""
    out = []
    for line in deck.splitlines():
        toks = line.split()
        if toks and toks[0].lower() == ".tran":
            nums = [t for t in toks[1:] if t.lower() != "uic"]
            tstep, tstop = spice_number(nums[0]), spice_number(nums[1])
            tstart = spice_number(nums[2]) if len(nums) > 2 else 0.0
            tmax = tstep / div
            if len(nums) > 3:
                tmax = min(tmax, spice_number(nums[3]))
            if (tstop - tstart) / tmax > MAX_REFINED_POINTS:
                return None
            uic = " uic" if any(t.lower() == "uic" for t in toks) else ""
            line = f".tran {nums[0]} {nums[1]} {tstart!r} {tmax!r}{uic}"
        out.append(line)
    return "\n".join(out) + "\n"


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
    """An ASCII ngspice raw file's transient plot: (names, values[points, vars]); its first plot
    when none is named a transient analysis (a deck with `.op` or `.ac` beside its `.tran` writes
    a plot for each, in the order ngspice runs them). Of several transient plots, the last:
    ngspice 39 runs a deck's `.tran` lines from the last written to the first (checked on an R-C
    deck with two), so its last plot is the first `.tran`'s, the one emt runs and the one a
    deck's `.control` commands after `run` show."""
    with open(path, errors="replace") as f:
        lines = f.read().splitlines()
    plots = []
    i, n, names, plotname = 0, 0, [], ""
    while i < len(lines):
        l = lines[i]
        if l.startswith("Plotname:"):
            plotname, names, n = l.split(":", 1)[1].strip().lower(), [], 0
        elif l.startswith("No. Variables:"):
            n = int(l.split(":")[1])
        elif l.startswith("Variables:"):
            for k in range(n):
                names.append(lines[i + 1 + k].split()[1].lower())
            i += n
        elif l.startswith("Values:"):
            vals = []
            i += 1
            while i < len(lines):
                l2 = lines[i]
                parts = l2.split()
                if parts and l2[0].isalpha():
                    break  # the header of a further plot
                if parts:
                    vals.append(float(parts[-1].split(",")[0]))
                i += 1
            rows = np.array(vals[: (len(vals) // n) * n]).reshape(-1, n) if n else np.array([])
            plots.append((plotname, names, rows))
            continue
        i += 1
    if not plots:
        return [], np.array([])
    tran = [p for p in plots if p[0].startswith("transient")]
    _, names, rows = tran[-1] if tran else plots[0]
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
    # an include file it cannot find: ngspice 39 prints the error, drops the including file's
    # lines and simulates what is left (often nothing but the time vector), with exit code 0
    missing = [l for l in (p.stdout + p.stderr).splitlines() if "Could not find include file" in l]
    if missing:
        return None, "failed: " + missing[0].strip()
    names, vals = read_raw(raw)
    if len(vals) == 0 or not names or names[0] != "time":
        return None, "no transient output"
    return (names, vals), None


def run_ngspice45(deck, tmp):
    """The deck in ngspice 45.2 (WebAssembly, `ngspice_wasm.mjs`): (names, values) or an error."""
    path = os.path.join(tmp, "ng45.cir")
    out = os.path.join(tmp, "ng45.csv")
    with open(path, "w") as f:
        f.write(deck)
    try:
        p = subprocess.run(["node", os.path.join(HERE, "ngspice_wasm.mjs"), path, out],
                           capture_output=True, text=True, timeout=120, cwd=tmp)
    except subprocess.TimeoutExpired:
        return None, "ngspice 45 timed out"
    if p.returncode != 0 or not os.path.exists(out):
        err = [l for l in p.stderr.splitlines() if l.strip()]
        return None, (err[0].strip() if err else f"exit {p.returncode}")
    with open(out) as f:
        names = f.readline().strip().split(",")
    if names[0] != "time":
        return None, "no transient output"
    try:
        vals = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
    except ValueError:
        return None, "unreadable output"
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


def signal_rms(t, y, rows):
    """RMS over time of ngspice's waveform (t, y) across the span of emt's rows (trapezoidal rule
    over ngspice's own points), the normaliser of the % RMS difference. Not the RMS of the samples
    at emt's rows: rows that all fall on a sine's zero crossings (a 50 Hz deck printed every 10 ms)
    would make that tens of mV and any difference look like 100 %. One row only: its value."""
    t0, t1 = rows[0], rows[-1]
    if len(rows) < 2 or t1 <= t0:
        return float(np.sqrt(np.mean(np.interp(rows, t, y) ** 2)))
    inside = (t > t0) & (t < t1)
    tt = np.concatenate(([t0], t[inside], [t1]))
    yy = np.interp(tt, t, y)
    trapezoid = getattr(np, "trapezoid", None) or np.trapz  # numpy < 2.0: trapz
    return float(np.sqrt(trapezoid(yy ** 2, tt) / (t1 - t0)))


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
        scale = max(signal_rms(t_ng, nv[:, k], t_em[keep]), 1e-9)
        err = 100.0 * np.sqrt(np.mean((got - ref) ** 2)) / scale
        common += 1
        if err >= worst:
            worst, which = err, name
    return (worst, which, common) if common else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--emt", default=os.path.join(HERE, "..", "..", "target", "release", "emt"))
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--refine", type=int, default=0,
                    help="also compare against ngspice with TMAX = TSTEP/N")
    ap.add_argument("--only", default="", help="run only the netlists whose name contains this")
    ap.add_argument("--ngspice45", action="store_true",
                    help="also compare against ngspice 45.2 (WebAssembly, see ngspice_wasm.mjs)")
    a = ap.parse_args()
    emt = os.path.abspath(a.emt)
    files = sorted(f for f in os.listdir(NETLISTS)
                   if re.search(r"\.(cir|sp|net|spice|spi)$", f) and a.only in f)
    # the sixth, seventh, eighth and ninth collections: decks in folders of their own, beside the
    # files they include
    for coll in ("esim", "kicad", "pess", "learn"):
        top = os.path.join(NETLISTS, coll)
        for d in sorted(os.listdir(top)) if os.path.isdir(top) else []:
            files += [f"{coll}/{d}/{f}" for f in sorted(os.listdir(os.path.join(top, d)))
                      if re.search(r"\.(cir|cir\.out|net)$", f) and a.only in f"{coll}/{d}/{f}"]
    rows = []
    for name in files:
        path = os.path.join(NETLISTS, name)
        with open(path, errors="replace") as f:
            text = f.read()
        with tempfile.TemporaryDirectory() as tmp:
            if "/" in name:
                # ngspice reads its copy of the deck from `tmp`: the included files beside it
                folder = os.path.dirname(path)
                for f in os.listdir(folder):
                    shutil.copy(os.path.join(folder, f), tmp)
            deck, has_tran = ngspice_deck(text)
            ng, ng_err = run_ngspice(deck, tmp) if has_tran else (None, "no transient analysis")
            row = {"name": name, "ngspice": ng_err or "ok"}
            ng45 = None
            if a.ngspice45:
                ng45, ng45_err = run_ngspice45(deck, tmp) if has_tran else (None, "no transient analysis")
                row["ngspice45"] = ng45_err or "ok"
                row["rms45"] = "-"
            if ng is None and ng45 is None:
                row.update(emt="-", scope="-", rms="-")
                rows.append(row)
                continue
            em, em_err = run_emt(emt, path, [], tmp)
            if em is None:
                row.update(emt="refused: " + em_err, scope=scope(em_err) or "in scope", rms="-")
                rows.append(row)
                continue
            # the node voltages ngspice writes at the top level, as emt probes (both references')
            volts = []
            for ref in (ng, ng45):
                for n in ref[0][1:] if ref else []:
                    if n.startswith("v(") and "." not in n and "#" not in n and n not in volts:
                        volts.append(n)
            em2, err2 = run_emt(emt, path, volts, tmp) if volts else (None, "no node voltages")
            if em2 is not None:
                em = em2
            c = compare(ng, em) if ng else None
            row.update(emt="accepted", scope="-",
                       rms="-" if c is None else f"{c[0]:.3g} ({c[1]}, {c[2]} probes)")
            row["err"] = None if c is None else c[0]
            if ng45 is not None:
                c45 = compare(ng45, em)
                row["rms45"] = "-" if c45 is None else f"{c45[0]:.3g} ({c45[1]})"
                row["err45"] = None if c45 is None else c45[0]
            if a.refine and c is not None:
                fine = refined(deck, a.refine)
                ngf = run_ngspice(fine, tmp)[0] if fine else None
                cf = compare(ngf, em) if ngf else None
                row["fine"] = "-" if cf is None else f"{cf[0]:.3g} ({cf[1]})"
            rows.append(row)
    fine = f" | ngspice at TMAX = TSTEP/{a.refine}" if a.refine else ""
    n45 = " | ngspice 45.2 | worst % RMS against ngspice 45.2" if a.ngspice45 else ""
    if a.markdown:
        print(f"| netlist | ngspice | emt | refused feature outside EMT's scope | worst % RMS (probe){fine}{n45} |")
        print("|---|---|---|---|---|" + ("---|" if a.refine else "") + ("---|---|" if a.ngspice45 else ""))
        for r in rows:
            extra = f" | {r.get('fine', '-')}" if a.refine else ""
            if a.ngspice45:
                extra += f" | {r['ngspice45']} | {r['rms45']}"
            print(f"| {r['name']} | {r['ngspice']} | {r['emt'].replace('|', '/')} | {r['scope']} | {r['rms']}{extra} |")
    else:
        for r in rows:
            extra = f"; against ngspice at TMAX = TSTEP/{a.refine}: {r.get('fine', '-')}" if a.refine else ""
            if a.ngspice45:
                extra += f"; ngspice 45.2 {r['ngspice45']}, rms {r['rms45']}"
            print(f"{r['name']}: ngspice {r['ngspice']}; emt {r['emt']}; scope {r['scope']}; rms {r['rms']}{extra}")
    print()
    summary(rows, "ngspice", "err", "ngspice")
    if a.ngspice45:
        summary(rows, "ngspice45", "err45", "ngspice 45.2")


def summary(rows, key, err, label):
    """The two targets' lines against the reference `key` (its verdict) and `err` (its RMS)."""
    ran = [r for r in rows if r.get(key) == "ok"]
    acc = [r for r in ran if r["emt"] == "accepted"]
    oos = [r for r in ran if r["emt"].startswith("refused") and r["scope"] != "in scope"]
    agree = [r for r in acc if r.get(err) is not None and r[err] <= 1.0]
    compared = [r for r in acc if r.get(err) is not None]
    n = max(len(ran), 1)
    print(f"{label} runs {len(ran)} of {len(rows)}; of those emt accepts {len(acc)} and refuses "
          f"{len(oos)} for features outside its scope: {100.0 * (len(acc) + len(oos)) / n:.0f} % "
          f"(target >= 90 %)")
    m = max(len(compared), 1)
    print(f"of {len(compared)} accepted with common probes, {len(agree)} agree within 1 % RMS: "
          f"{100.0 * len(agree) / m:.0f} % (target >= 90 %)")


if __name__ == "__main__":
    sys.exit(main())
