"""Tests of the Python package against the emt command line (same bits), analytic values, and the
error, threading and Ctrl-C behaviour. Needs the `emt` binary: EMT_BIN, else target/release/emt."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import emt

ROOT = Path(__file__).resolve().parents[3]
EMT = os.environ.get("EMT_BIN", str(ROOT / "target" / "release" / "emt"))
RL = ROOT / "netlists" / "xval" / "a_rl_load.cir"
CASE1 = ROOT / "cases" / "case1_sag_rl.toml"

RC = """rc charge
V1 in 0 DC 1
R1 in out 1k
C1 out 0 1u
.tran 1u 5m 0 1u uic
"""


def cli(*args, **kw):
    assert Path(EMT).is_file(), f"{EMT} missing: cargo build --release --bin emt"
    return subprocess.run([EMT, *map(str, args)], capture_output=True, text=True, **kw)


def read_csv(path):
    import csv

    with open(path, newline="") as f:
        lines = list(csv.reader(f))
    rows = np.array([[float(x) for x in l] for l in lines[1:]])
    return lines[0], rows


def test_simulate_gives_the_bits_of_emt_sim(tmp_path):
    out = tmp_path / "a.csv"
    p = cli("sim", RL, "--tstop", "20m", "-o", out)
    assert p.returncode == 0, p.stderr
    names, rows = read_csv(out)
    r = emt.simulate(RL, tstop=0.02)
    assert ["time"] + r.names == names
    assert r.time.dtype == np.float64 and len(r) == rows.shape[0]
    assert np.array_equal(r.time, rows[:, 0])
    for k, n in enumerate(r.names):
        assert np.array_equal(r[n], rows[:, k + 1]), n
    assert r.stats["steps"] == 20000 and r.stats["factorisations"] >= 1


def test_a_tran_without_uic_starts_from_the_operating_point_as_in_the_cli(tmp_path):
    # the RC of netlists/dcop: its DC operating point is not rest, so a zero start would differ
    net = ROOT / "netlists" / "dcop" / "rc_step.cir"
    out = tmp_path / "op.csv"
    p = cli("sim", net, "-o", out)
    assert p.returncode == 0, p.stderr
    assert "DC operating point" in p.stderr
    names, rows = read_csv(out)
    r = emt.simulate(net)
    assert ["time"] + r.names == names
    for k, n in enumerate(r.names):
        assert np.array_equal(r[n], rows[:, k + 1]), n
    rest = cli("sim", net, "--init", "rest", "-o", tmp_path / "rest.csv")
    assert rest.returncode == 0, rest.stderr
    _, rows0 = read_csv(tmp_path / "rest.csv")
    assert not np.array_equal(rows0, rows), "the operating point equals rest: not a test"


def test_probes_dt_params_and_tstart_as_the_cli(tmp_path):
    out = tmp_path / "b.csv"
    p = cli("sim", RL, "--tstop", "5m", "--dt", "2u", "--probe", "i(rla)", "--probe", "v(la,lb)", "-o", out)
    assert p.returncode == 0, p.stderr
    names, rows = read_csv(out)
    r = emt.simulate(str(RL), probes=["i(rla)", "v(la,lb)"], tstop=5e-3, dt=2e-6)
    assert r.names == ["i(rla)", "v(la,lb)"] == names[1:]
    assert np.array_equal(np.column_stack([r.time, r["i(rla)"], r["v(la,lb)"]]), rows)
    # a parameter override changes the load current; load() + Netlist.simulate is the same run
    hi = emt.simulate(RL, probes=["i(rla)"], tstop=5e-3, params={"rl": 20.0})
    nl = emt.load(RL)
    assert "la" in nl.nodes and "rla" in nl.elements and nl.tran["tstop"] == 0.2
    again = nl.simulate(probes=["i(rla)"], tstop=5e-3, params={"rl": 20.0})
    assert np.array_equal(hi["i(rla)"], again["i(rla)"])
    assert np.abs(hi["i(rla)"]).max() < 0.8 * np.abs(r["i(rla)"]).max()


def test_rc_from_text_init_and_pandas():
    r = emt.simulate(RC, probes=["v(out)"])
    t, v = r.time, r["v(out)"]
    # trapezoidal RC charge: within 1e-5 V of 1 - exp(-t/RC) at dt = RC/1000
    assert np.max(np.abs(v - (1 - np.exp(-t / 1e-3)))) < 1e-5
    # init= is `.ic` (UIC): the same bits as the netlist with the `.ic` line, and the analytic charge
    r0 = emt.simulate(RC, probes=["v(out)"], init={"out": 0.5})
    ic = emt.simulate(RC.replace(".tran", ".ic v(out)=0.5\n.tran"), probes=["v(out)"])
    assert np.array_equal(r0["v(out)"], ic["v(out)"])
    assert np.max(np.abs(r0["v(out)"][1:] - (1 - 0.5 * np.exp(-t[1:] / 1e-3)))) < 1e-5
    with pytest.raises(emt.NetlistError, match="already has an initial voltage"):
        emt.simulate(RC.replace(".tran", ".ic v(out)=0.5\n.tran"), init={"out": 0.2})
    with pytest.raises(emt.NetlistError, match="no such node"):
        emt.simulate(RC, init={"nowhere": 1.0})
    pd = pytest.importorskip("pandas")
    df = r.to_pandas()
    assert list(df.columns) == ["v(out)"] and df.index.name == "time" and len(df) == len(t)


def test_rows_that_alias_are_warned_and_every_step_writes_them_all(tmp_path):
    # eSim's rectifier `.tran`: a row every 10 ms on a 50 Hz sine, each a zero crossing
    hw = "hw\nv1 in gnd sine(0 20 50 0 0)\nr1 in gnd 1k\n.tran 10e-03 100e-03 0e-03\n"
    with pytest.warns(UserWarning, match="2.000 rows per period of the SIN source v1"):
        r = emt.simulate(hw, probes=["v(in)"])
    assert len(r) == 11 and np.max(np.abs(r["v(in)"])) < 1e-12
    net = tmp_path / "hw.cir"
    net.write_text(hw)
    out = tmp_path / "hw.csv"
    p = cli("sim", net, "--probe", "v(in)", "--every-step", "-o", out)
    assert p.returncode == 0, p.stderr
    names, rows = read_csv(out)
    r = emt.simulate(hw, probes=["v(in)"], every_step=True)
    assert len(r) == rows.shape[0] == 1001
    assert np.array_equal(r["v(in)"], rows[:, 1])


def test_netlist_errors_carry_positions():
    with pytest.raises(emt.NetlistError) as e:
        emt.simulate("bad\nR1 a\nC2 a 0 xyz\n.tran 1u 1m\n")
    assert isinstance(e.value, ValueError)
    errs = [d for d in e.value.diagnostics if d["severity"] == "error"]
    assert [(d["line"], d["col"]) for d in errs][:1] == [(2, 1)]
    assert "<string>:2:1" in str(e.value)
    with pytest.raises(emt.NetlistError, match="unknown node `zz`"):
        emt.simulate(RL, probes=["v(zz)"])
    with pytest.raises(emt.NetlistError, match="cannot read netlist"):
        emt.simulate("/no/such/file.cir")
    with pytest.raises(ValueError, match="positive time"):
        emt.simulate(RL, tstop=-1)


def test_failed_simulation_says_when_and_where():
    # the bad-input catalogue's "finite-current-overflow": `emt sim` exits 1 naming time and element
    bad = ROOT / "tests" / "bad-inputs" / "netlists" / "finite_current_overflow.cir"
    p = cli("sim", bad)
    assert p.returncode == 1 and "non-finite value at element r1" in p.stderr
    with pytest.raises(emt.SimulationError) as e:
        emt.simulate(bad)
    assert isinstance(e.value, RuntimeError)
    assert e.value.where == "r1" and e.value.time is not None and e.value.time >= 0
    assert "t = " in str(e.value) and "r1" in str(e.value)


def test_progress_and_a_raising_callback():
    seen = []
    emt.simulate(RL, tstop=0.2, progress=lambda t, stop: seen.append((t, stop)))
    assert seen and seen[-1] == (0.2, 0.2)

    def boom(t, stop):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        emt.simulate(RL, tstop=5.0, progress=boom)


def test_two_threads_simulate_at_once():
    spans = {}

    def run(k):
        marks = []
        emt.simulate(RL, tstop=0.6, progress=lambda t, s: marks.append(time.perf_counter()))
        spans[k] = (marks[0], marks[-1])

    ts = [threading.Thread(target=run, args=(k,)) for k in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    (a0, a1), (b0, b1) = spans[0], spans[1]
    # with the GIL held for a whole run the runs would not overlap: one would end before the other began
    assert a0 < b1 and b0 < a1, spans


def test_ctrl_c_raises_keyboard_interrupt_quickly():
    code = (
        "import emt, os, signal, threading, time, sys\n"
        # Python keeps SIGINT ignored when it starts with it ignored (a CI job started in the
        # background of a non-interactive shell): the handler Ctrl-C raises through
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "def hit():\n"
        "    global t0\n"
        "    t0 = time.perf_counter(); os.kill(os.getpid(), signal.SIGINT)\n"
        "threading.Timer(0.5, hit).start()\n"
        "try:\n"
        f"    emt.simulate({str(RL)!r}, tstop=100.0)\n"
        "except KeyboardInterrupt:\n"
        "    print(time.perf_counter() - t0); sys.exit(0)\n"
        "sys.exit(3)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert float(p.stdout) < 0.3, p.stdout


def test_thd_of_a_known_signal():
    t = np.arange(0, 0.1, 1e-5)
    v = np.sin(2 * np.pi * 50 * t) + 0.05 * np.sin(2 * np.pi * 250 * t) + 0.02 * np.sin(2 * np.pi * 350 * t)
    r = emt.thd(t, v, f0=50.0, cycles=2, start=0.02, mode="harmonic")
    assert abs(r["thd_percent"] - 100 * np.hypot(0.05, 0.02)) < 1e-6
    assert abs(r["fundamental"] - 1.0) < 1e-9
    with pytest.raises(ValueError):
        emt.thd(t, v[:-1])


def test_run_case_gives_the_summary_of_emt_run(tmp_path):
    sets = {"sim.t_stop": 0.45, "thd.cycles": 5}
    p = cli("run", CASE1, "--set", "sim.t_stop=0.45", "--set", "thd.cycles=5", "-o", tmp_path / "cli")
    assert p.returncode == 0, p.stderr
    want = json.loads((tmp_path / "cli" / "case1_sag_rl" / "summary.json").read_text())
    got = emt.run_case(CASE1, set=sets, outdir=tmp_path / "py")
    w = got.pop("waveforms")
    for s in (want, got):
        s.pop("wall_time_s")
    assert got == want and got["waveform_hash"].startswith("0x")
    assert "v(load_a)" in w.names and len(w["v(load_a)"]) == len(w.time)
    # the files written equal the cli's
    cli_csv = (tmp_path / "cli" / "case1_sag_rl" / "waveforms.csv").read_text()
    assert (tmp_path / "py" / "case1_sag_rl" / "waveforms.csv").read_text() == cli_csv
    # THD of the load voltage in the case's window, from the returned waveform, as a sanity check
    r = emt.thd(w.time, w["v(load_a)"], f0=50.0, cycles=5, start=0.34)
    assert r["fundamental"] > 0
    with pytest.raises(emt.CaseError):
        emt.run_case(CASE1, set={"no.such_key": 1})


def test_sweep_and_check_as_the_cli(tmp_path):
    base = {"sim.t_stop": 0.45, "thd.cycles": 5}
    rows = emt.sweep(CASE1, {"fault.resistance": [0.5, 1.0]}, set=base, jobs=2)
    assert len(rows) == 2
    p = cli("sweep", CASE1, "--param", "fault.resistance=0.5,1.0", "--set", "sim.t_stop=0.45", "--set", "thd.cycles=5", "-o", tmp_path, "--jobs", "1")
    assert p.returncode == 0, p.stderr
    want = json.loads((tmp_path / "sweep.json").read_text())
    strip = lambda rs: [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rs]
    assert strip(rows) == strip(want)
    crit = emt.check([CASE1], set=base)
    assert crit and all(c["case"] == "case1_sag_rl" for c in crit)
