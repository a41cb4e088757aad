#!/usr/bin/env python3
"""Issue 21: the DVR cases with and without the release on the measured recovery
(`detector.release_step_pu`), for each controller and scheme; prints a markdown table.

    python3 scripts/dvr_release_study.py [--emt target/release/emt] [--jobs 2] [--out DIR]
        [--set KEY=VALUE ...] [--variants imc-delta,pi-delta,imc-ref,pi-ref,imc-delta-h]
        [--release 0,0.3] [--cases 1,2,3,4]

Per run (full `emt run cases/<case>.toml -o DIR --set ...`, read back from `summary.json`):
THD % (largest phase), load voltage pu (smallest phase fundamental in the THD window), response ms,
the worst ITIC margin pu, the peak = the largest load space-vector magnitude after the start-up at
every network step (the largest `extreme_pu` of the `sv` swells in `itic_events`; "at s": the start of
its excursion), the clearing peak (the same over the swells that start after `fault.end` - 1 ms), the deepest
space-vector dip after the fault's end (sags of `sv` starting after `fault.end`, with its duration
below 0.9 pu), and the waveform hash.
"""
import argparse
import concurrent.futures as cf
import json
import os
import subprocess
import sys
import tomllib

CASES = {
    1: "case1_sag_rl",
    2: "case2_sag_rectifier",
    3: "case3_interruption_rl",
    4: "case4_interruption_rectifier",
}
VARIANTS = {
    "imc-delta": [],
    "pi-delta": ["controller.kind=pi"],
    "imc-ref": ["controller.scheme=reference"],
    "pi-ref": ["controller.kind=pi", "controller.scheme=reference"],
    "imc-delta-h": ["controller.harmonics=5,7,11,13"],
}


def run_one(emt, root, out, case, variant, release, extra):
    tag = f"{case}_{variant}_r{release}"
    d = os.path.join(out, tag)
    sets = VARIANTS[variant] + [f"detector.release_step_pu={release}"] + extra
    cmd = [emt, "run", os.path.join(root, "cases", CASES[case] + ".toml"), "-o", d]
    for s in sets:
        cmd += ["--set", s]
    done = os.path.exists(os.path.join(d, CASES[case], "summary.json")) and os.environ.get("REUSE")
    p = None if done else subprocess.run(cmd, capture_output=True, text=True)
    if p is not None and p.returncode != 0:
        return tag, {"error": p.stderr.strip()[-300:]}
    with open(os.path.join(d, CASES[case], "summary.json")) as f:
        s = json.load(f)
    with open(os.path.join(root, "cases", CASES[case] + ".toml"), "rb") as f:
        ct = tomllib.load(f)
    t_end = ct["fault"]["end"]
    for kv in extra:
        if kv.startswith("fault.end="):
            t_end = float(kv.split("=", 1)[1])
    sv = [e for e in s["itic_events"] if e["signal"] == "sv"]
    swells = [e for e in sv if e["kind"] == "swell"]
    peak = max(swells, key=lambda e: e["extreme_pu"]) if swells else None
    clr = [e["extreme_pu"] for e in swells if e["start_s"] >= t_end - 1e-3]
    dips = [e for e in sv if e["kind"] == "sag" and e["start_s"] >= t_end - 1e-3]
    dip = min(dips, key=lambda e: e["extreme_pu"]) if dips else None
    itic = next(c for c in s["criteria"] if c["name"] == "itic")
    return tag, {
        "thd": s["thd_percent"],
        "load": s["load_voltage_pu"],
        "resp": s["response_time_ms"],
        "itic": itic["value"],
        "peak": peak["extreme_pu"] if peak else None,
        "peak_t": peak["start_s"] if peak else None,
        "clearing": max(clr) if clr else None,
        "dip": dip["extreme_pu"] if dip else None,
        "dip_ms": 1e3 * sum(e["duration_s"] for e in dips),
        "passed": s["passed"],
        "hash": s["waveform_hash"],
    }


def fmt(v, p):
    return "-" if v is None else f"{v:.{p}f}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--emt", default="target/release/emt")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="/tmp/dvr_release_study")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--variants", default="imc-delta,pi-delta,imc-ref,pi-ref,imc-delta-h")
    ap.add_argument("--release", default="0,0.3")
    ap.add_argument("--cases", default="1,2,3,4")
    a = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    emt = os.path.abspath(a.emt)
    variants = a.variants.split(",")
    releases = a.release.split(",")
    cases = [int(c) for c in a.cases.split(",")]
    jobs = [(c, v, r) for v in variants for c in cases for r in releases]
    res = {}
    with cf.ThreadPoolExecutor(a.jobs) as ex:
        futs = [ex.submit(run_one, emt, root, a.out, c, v, r, a.set) for c, v, r in jobs]
        for f in cf.as_completed(futs):
            tag, r = f.result()
            res[tag] = r
            print(tag, r, file=sys.stderr, flush=True)
    print("| case | variant | release_step_pu | THD % | load pu | response ms | peak pu (at s) "
          "| clearing peak pu | dip after clearing pu (ms below 0.9) | worst ITIC margin pu | passed | hash |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for c, v, r in jobs:
        x = res[f"{c}_{v}_r{r}"]
        if "error" in x:
            print(f"| {c} | {v} | {r} | error: {x['error']} |")
            continue
        print(f"| {c} | {v} | {r} | {fmt(x['thd'], 3)} | {fmt(x['load'], 4)} | {fmt(x['resp'], 2)} "
              f"| {fmt(x['peak'], 3)} ({fmt(x['peak_t'], 4)}) | {fmt(x['clearing'], 3)} | {fmt(x['dip'], 3)} ({x['dip_ms']:.1f}) "
              f"| {fmt(x['itic'], 3)} | {x['passed']} | {x['hash']} |")
    json.dump(res, open(os.path.join(a.out, "results.json"), "w"), indent=1)


if __name__ == "__main__":
    main()
