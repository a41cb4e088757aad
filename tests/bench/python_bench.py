"""emt.simulate against `emt sim -o out.cfg` (COMTRADE) on the three-phase RL netlist
(netlists/xval/a_rl_load.cir): medians of N runs each, and the ratio. Needs the package installed
(pip install ./crates/python) and target/release/emt. Run: python3 tests/bench/python_bench.py [N]"""

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import emt

root = Path(__file__).resolve().parents[2]
net = root / "netlists" / "xval" / "a_rl_load.cir"
exe = root / "target" / "release" / "emt"
n = int(sys.argv[1]) if len(sys.argv) > 1 else 7
py, cli = [], []
with tempfile.TemporaryDirectory() as d:
    for _ in range(n):
        t0 = time.perf_counter()
        emt.simulate(net)
        py.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        subprocess.run([exe, "sim", net, "-o", Path(d) / "o.cfg"], check=True, capture_output=True)
        cli.append(time.perf_counter() - t0)
mp, mc = statistics.median(py), statistics.median(cli)
print(f"emt.simulate {mp:.4f} s, emt sim -o .cfg {mc:.4f} s (medians of {n}); ratio {mp / mc:.3f}")
