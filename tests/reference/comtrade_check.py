#!/usr/bin/env python3
"""Read our COMTRADE files with the `comtrade` package (PyPI) and compare them with the exact
values they were written from (tests/e2e/thd.rs runs this).

Usage: comtrade_check.py EXACT.csv FILE1.cfg=OURS1.csv [FILE2.cfg=OURS2.csv ...]

EXACT.csv: the waveform as written (time first); OURSn.csv: FILEn.cfg read back by emt's own
reader and written as CSV (exact). For each .cfg, prints one JSON line with, per channel, the
largest |python - exact| in units of the channel's quantisation step a/2 (`err_steps`, must be
<= 1 for integer formats), the largest |python - ours| (`vs_ours`, identical arithmetic a*raw+b:
expected 0), the time error, and the header fields python-comtrade saw.
"""
import csv
import json
import sys

import comtrade


def read_csv(path):
    with open(path) as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    head, data = rows[0], rows[1:]
    cols = list(zip(*[[float(v) for v in r] for r in data]))
    return head, cols


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    head, exact = read_csv(sys.argv[1])
    for arg in sys.argv[2:]:
        cfg, ours_csv = arg.split("=", 1)
        _, ours = read_csv(ours_csv)
        rec = comtrade.Comtrade(ignore_warnings=True, use_double_precision=True)
        rec.load(cfg)
        out = {
            "file": cfg,
            "rev_year": rec.rev_year,
            "ft": rec.ft,
            "station": rec.station_name,
            "channels": rec.analog_channel_ids,
            "units": [c.uu for c in rec.cfg.analog_channels],
            "samples": rec.total_samples,
            "time_err": max(abs(a - b) for a, b in zip(rec.time, exact[0])),
            "err_steps": [],
            "vs_ours": [],
        }
        for i, ch in enumerate(rec.cfg.analog_channels):
            py = rec.analog[i]
            step = abs(ch.a) / 2.0
            if rec.ft.upper() == "FLOAT32":
                # f32 rounding: half an ulp of the largest magnitude.
                big = max(abs(v) for v in exact[i + 1])
                step = big * 2.0**-24
            err = max(abs(a - b) for a, b in zip(py, exact[i + 1]))
            out["err_steps"].append(err / step if step > 0 else (0.0 if err == 0 else float("inf")))
            out["vs_ours"].append(max(abs(a - b) for a, b in zip(py, ours[i + 1])))
        print(json.dumps(out))


if __name__ == "__main__":
    main()
