"""Run DVR case 1 (cases/case1_sag_rl.toml) from Python, print the load-voltage THD and draw the
load voltage (if matplotlib is installed). Run from the repository root after
`pip install ./crates/python`: python3 examples/python/case1.py"""

from pathlib import Path

import emt

root = Path(__file__).resolve().parents[2]
s = emt.run_case(root / "cases" / "case1_sag_rl.toml")
w = s["waveforms"]
print(f"{s['case']}: load-voltage THD {s['thd_percent']:.3f} % (emt's window), passed {s['passed']}")
r = emt.thd(w.time, w["v(load_a)"], f0=50.0, cycles=5, start=0.4)
print(f"phase a THD over 5 cycles from 0.4 s (decimated waveform): {r['thd_percent']:.3f} %")
try:
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib not installed: no figure")
else:
    for ph in "abc":
        plt.plot(w.time, w[f"v(load_{ph})"] / 1e3, label=f"v(load_{ph})")
    plt.xlabel("time (s)"), plt.ylabel("load voltage (kV)"), plt.legend()
    plt.savefig("case1_load_voltage.png", dpi=120)
    print("wrote case1_load_voltage.png")
