#!/usr/bin/env python3
"""Bit-identity check for a refactor: runs two emt binaries on the same inputs and compares what they
write, byte for byte.

- `emt sim` of every netlist under netlists/ and tests/bad-inputs/netlists/ (default probes, the
  netlist's own .tran; CSV and COMTRADE): the output files' bytes, the exit code and stderr;
- `emt run` of the DVR cases (short: --set to shorten them is not used, the cases run whole) when
  --cases is given: the waveforms.csv and summary.json's waveform_hash.

Exit 1 when an output file or exit code differs. A CSV whose number text differs but whose every
value reads back as the same double is listed as a text difference, counted only with --strict-text;
stderr differences are listed (messages may be reworded on purpose) but only counted with
--strict-stderr. Comment lines (`# incomplete: ...`) are compared as text.

    python3 scripts/compare_outputs.py OLD_EMT NEW_EMT [--cases] [--strict-stderr] [--strict-text]
"""
import glob
import json
import os
import pathlib
import re
import struct
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
# one run's limit (a binary that hangs on an input is reported, not waited for)
TIMEOUT_S = 120


def run(emt, args, cwd):
    try:
        p = subprocess.run([emt, *args], cwd=cwd, capture_output=True, timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return f"timeout after {TIMEOUT_S} s", ""
    err = p.stderr.decode("utf-8", "replace")
    # wall times and rates vary from run to run
    err = re.sub(r"[0-9.]+(e[-+]?[0-9]+)? s wall", "<t> s wall", err)
    err = re.sub(r"[0-9.]+ (steps/s|s per simulated second)", r"<t> \1", err)
    return p.returncode, err


def csv_values(data):
    """A CSV's header, comment lines and every field as the bits of its double (text otherwise)."""
    out = []
    for line in data.decode("utf-8", "replace").splitlines():
        if line.startswith("#") or not out:
            out.append(line)
            continue
        row = []
        for f in line.split(","):
            try:
                row.append(struct.pack("<d", float(f)))
            except ValueError:
                row.append(f)
        out.append(row)
    return out


def files(d):
    """Every file under `d` (subfolders too: `emt run` writes into `DIR/<case>/`), by relative path."""
    d = pathlib.Path(d)
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    if len(args) != 2:
        print(__doc__)
        return 2
    old, new = (os.path.abspath(a) for a in args)
    strict = "--strict-stderr" in sys.argv
    strict_text = "--strict-text" in sys.argv
    bad, notes, n = 0, 0, 0
    jobs = []
    for net in sorted(glob.glob(str(ROOT / "netlists/**/*.cir"), recursive=True)) + sorted(
        glob.glob(str(ROOT / "tests/bad-inputs/netlists/*.cir"))
    ):
        rel = os.path.relpath(net, ROOT)
        for ext in ("csv", "cfg"):
            jobs.append((rel + " ." + ext, lambda o, ext=ext, rel=rel: ["sim", rel, "-o", f"{o}/out.{ext}"]))
    if "--cases" in sys.argv:
        for case in sorted(glob.glob(str(ROOT / "cases/case*.toml"))):
            rel = os.path.relpath(case, ROOT)
            jobs.append((rel, lambda o, rel=rel: ["run", rel, "-o", o]))
    for name, mk in jobs:
        n += 1
        with tempfile.TemporaryDirectory() as a, tempfile.TemporaryDirectory() as b:
            ca, ea = run(old, mk(a), ROOT)
            cb, eb = run(new, mk(b), ROOT)
            fa, fb = files(a), files(b)
            for k in [k for k in fa if k.endswith("summary.json")]:
                if k not in fb:
                    continue
                sa, sb = json.loads(fa.pop(k)), json.loads(fb.pop(k))
                # summary.json holds wall times: every other key must be equal
                for key in sorted(set(sa) | set(sb)):
                    if "wall" in key or key in ("elapsed_s", "run_time_s"):
                        continue
                    if sa.get(key) != sb.get(key):
                        print(f"DIFF {name}: {k}: {key} {sa.get(key)!r:.80} -> {sb.get(key)!r:.80}")
                        bad += 1
            fa = {k: v for k, v in fa.items() if not k.endswith(".png") and not k.endswith(".svg")}
            fb = {k: v for k, v in fb.items() if not k.endswith(".png") and not k.endswith(".svg")}
            if ca != cb:
                print(f"DIFF {name}: exit {ca} -> {cb}")
                bad += 1
            if fa.keys() != fb.keys():
                print(f"DIFF {name}: files {sorted(fa)} -> {sorted(fb)}")
                bad += 1
            for k in fa.keys() & fb.keys():
                if fa[k] == fb[k]:
                    continue
                if k.endswith(".csv") and csv_values(fa[k]) == csv_values(fb[k]):
                    print(f"text {name}: {k}: other number text, the same values (bit for bit)")
                    notes += 1
                    if strict_text:
                        bad += 1
                    continue
                print(f"DIFF {name}: {k} differs ({len(fa[k])} vs {len(fb[k])} bytes)")
                bad += 1
            if ea != eb:
                print(f"stderr {name}:\n  old: {ea.strip()[:300]}\n  new: {eb.strip()[:300]}")
                notes += 1
                if strict:
                    bad += 1
    print(f"compare_outputs: {n} runs, {bad} differences in outputs/exit codes, {notes} in stderr")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
