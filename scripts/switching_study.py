#!/usr/bin/env python3
"""Check and summarise the statistical switching study (docs/validation.md, "Statistical switching
study"): for each sweep folder written by `emt sweep netlists/studies/energisation_400kv_stat*.cir
--samples N --seed S --param ta=uniform:3e-3:23e-3 --param dtb=normal:0:1e-3:-3e-3:3e-3
--param dtc=normal:0:1e-3:-3e-3:3e-3 -o DIR`, independently of emt:
  * recompute mean, sd (ddof 1) and the 2 % / 98 % quantiles (numpy's default, type 7) of the
    per-run overvoltages from sweep.csv and compare them with sweep.json's statistics;
  * check the drawn closing instants against their distributions (bounds, Kolmogorov-Smirnov);
  * give a 95 % confidence interval of the 98 % quantile from the order statistics (binomial).
Usage: python3 scripts/switching_study.py DIR [DIR...]"""
import csv
import json
import sys

import numpy as np
from scipy.stats import binom, kstest, truncnorm, uniform


def main(dirs):
    for d in dirs:
        lines = [l for l in open(f"{d}/sweep.csv") if not l.startswith("#")]
        rows = list(csv.reader(lines))
        h, rows = rows[0], rows[1:]
        assert all(r[h.index("status")] == "ok" for r in rows), "failed runs"
        js = json.load(open(f"{d}/sweep.json"))
        stats = {s["measurement"]: s for s in js["statistics"]}
        col = lambda name: np.array([float(r[h.index(name)]) for r in rows])
        ta, dtb, dtc = col("ta"), col("dtb"), col("dtc")
        assert ta.min() >= 3e-3 and ta.max() < 23e-3
        assert all(abs(x).max() <= 3e-3 for x in (dtb, dtc))
        tn = truncnorm(-3, 3, scale=1e-3).cdf
        p = [kstest(ta, uniform(loc=3e-3, scale=20e-3).cdf).pvalue, kstest(dtb, tn).pvalue,
             kstest(dtc, tn).pvalue]
        print(f"{d}: {len(rows)} runs, seed {js['seed']}; KS p-values ta {p[0]:.2f}, dtb {p[1]:.2f}, dtc {p[2]:.2f}")
        print("| quantity | mean | sd | 2 % | 98 % | max | 98 % 95 % CI | numpy - emt (worst) |")
        print("|---|---|---|---|---|---|---|---|")
        for m in ["ua", "ub", "uc", "umax"]:
            x = col(m)
            s = stats[m]
            ours = [np.mean(x), np.std(x, ddof=1), np.quantile(x, 0.02), np.quantile(x, 0.98)]
            diff = max(abs(a - s[k]) for a, k in zip(ours, ["mean", "sd", "q02", "q98"]))
            assert diff < 1e-12, (m, diff)
            xs = np.sort(x)
            n = len(x)
            lo, hi = int(binom.ppf(0.025, n, 0.98)), int(binom.ppf(0.975, n, 0.98))
            print(f"| {m} | {s['mean']:.3f} | {s['sd']:.3f} | {s['q02']:.3f} | {s['q98']:.3f} | "
                  f"{s['max']:.3f} | {xs[lo - 1]:.3f}-{xs[min(hi, n) - 1]:.3f} | {diff:.1e} |")


if __name__ == "__main__":
    main(sys.argv[1:] or sys.exit(__doc__))
