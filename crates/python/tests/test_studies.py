"""Tests of design_*, tank cases, random and netlist sweeps and run_case's files, each against the
emt command line on the same input (same numbers, same files) or an analytic value. Needs the `emt`
binary: EMT_BIN, else target/release/emt."""

import csv
import json
import math

import numpy as np
import pytest

import emt
from test_emt import CASE1, ROOT, cli

TANK = ROOT / "cases" / "tank.toml"
RL3 = ROOT / "netlists" / "sweeps" / "rl3_load.cir"
SHORT = {"sim.t_stop": 0.45, "thd.cycles": 5}
SHORT_CLI = ["--set", "sim.t_stop=0.45", "--set", "thd.cycles=5"]


def cli_json(*args):
    p = cli(*args)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def no_wall(rows):
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


# --- design_imc & co. = `emt design ... --json`, and textbook values


@pytest.mark.parametrize(
    "num,den,lam,delay,order,proper",
    [
        ("1.6667e7", "1 333.33 1.6667e7", 1e-3, 0.0, None, 2),
        ("1.6667e7", "1 333.33 1.6667e7", 5e-4, 2e-4, 3, 3),
        ("2", "10 1", 2.0, 0.0, None, 1),
    ],
)
def test_design_imc_is_emt_design_imc(num, den, lam, delay, order, proper):
    args = ["design", "imc", "--plant-num", num, "--plant-den", den, "--lambda", lam, "--json"]
    args += ["--delay", delay] + (["--order", order] if order else [])
    want = cli_json(*args)
    got = emt.design_imc(num, [float(x) for x in den.split()], lam, delay=delay, order=order)
    assert got == want
    assert got["order"] == proper and got["delay_s"] == delay


def test_design_imc_of_a_first_order_plant_is_the_textbook_pi():
    # G = K/(tau s + 1), order 1: Gc = (tau s + 1)/(K lambda s), T = 1/(lambda s + 1)
    k, tau, lam = 2.0, 10.0, 2.0
    d = emt.design_imc([k], [tau, 1.0], lam)
    assert d["kc"] == pytest.approx(tau / (k * lam), rel=1e-12)
    assert d["tau_i_s"] == pytest.approx(tau, rel=1e-12)
    assert d["overshoot_percent"] == pytest.approx(0.0, abs=1e-6)
    assert d["rise_time_s"] == pytest.approx(lam * math.log(9.0), rel=5e-3)
    assert d["settling_time_s"] == pytest.approx(lam * math.log(50.0), rel=5e-3)
    assert d["closed_loop_stable"] is True


@pytest.mark.parametrize("form", ["pi", "pid", "pid-filter"])
def test_design_imc_pid_is_emt_design_imc_pid(form):
    k, tau, theta, lam = 2.688, 115.0, 40.0, 32.0
    want = cli_json("design", "imc-pid", "--k", k, "--tau", tau, "--theta", theta, "--lambda", lam, "--form", form, "--json")
    got = emt.design_imc_pid(k, tau, theta, lam, form=form)
    assert got == want
    if form == "pid":  # Rivera-Morari-Skogestad PID
        assert got["kc"] == pytest.approx((2 * tau + theta) / (k * (2 * lam + theta)), rel=1e-12)
        assert got["tau_i_s"] == pytest.approx(tau + theta / 2, rel=1e-12)
        assert got["tau_d_s"] == pytest.approx(tau * theta / (2 * tau + theta), rel=1e-12)


@pytest.mark.parametrize("form", ["pi", "pid"])
def test_design_cohen_coon_is_emt_design_cohen_coon(form):
    k, tau, theta = 2.688, 115.0, 40.0
    want = cli_json("design", "cohen-coon", "--k", k, "--tau", tau, "--theta", theta, "--form", form, "--json")
    got = emt.design_cohen_coon(k, tau, theta, form=form)
    assert got == want
    if form == "pi":  # Cohen-Coon PI (Seborg et al.)
        r = theta / tau
        assert got["kc"] == pytest.approx(tau / (k * theta) * (0.9 + r / 12), rel=1e-12)
        assert got["tau_i_s"] == pytest.approx(theta * (30 + 3 * r) / (9 + 20 * r), rel=1e-12)


def test_design_bad_input_is_a_value_error_as_the_cli_refuses_it():
    p = cli("design", "imc-pid", "--k", "1", "--tau", "-1", "--theta", "1", "--lambda", "1", "--json")
    assert p.returncode == 2
    with pytest.raises(ValueError):
        emt.design_imc_pid(1.0, -1.0, 1.0, 1.0)
    with pytest.raises(ValueError):
        emt.design_imc([1.0], [0.0, 0.0], 1.0)
    with pytest.raises(ValueError):
        emt.design_cohen_coon(1.0, 1.0, 1.0, form="pd")


# --- tank cases


@pytest.mark.parametrize("plant", ["fopdt", "state_space"])
def test_run_case_of_a_tank_case_is_emt_run(tmp_path, plant):
    p = cli("run", TANK, "--set", f"plant={plant}", "-o", tmp_path / "cli")
    assert p.returncode == 0, p.stderr
    cdir, pdir = tmp_path / "cli" / "tank", tmp_path / "py" / "tank"
    want = json.loads((cdir / "summary.json").read_text())
    got = emt.run_case(TANK, set={"plant": plant}, outdir=tmp_path / "py")
    w = got.pop("waveforms")
    assert got == want and got["plant"] == want["plant"]
    # the same files, byte for byte
    for f in ["summary.json", "traces.csv", "levels.png", "valves.png"]:
        assert (pdir / f).read_bytes() == (cdir / f).read_bytes(), f
    # the returned traces are the CLI's traces.csv (which keeps one point a second)
    with open(cdir / "traces.csv", newline="") as f:
        lines = [l for l in csv.reader(f) if not l[0].startswith("#")]
    head, rows = lines[0], np.array([[float(x) for x in l] for l in lines[1:]])
    step = int(round(1.0 / (w.time[1] - w.time[0])))
    assert np.array_equal(w.time[::step], rows[:, 0])
    for j, name in enumerate(head[2:], start=2):
        assert np.array_equal(w[name][::step], rows[:, j]), name
    # the level settles at the set point (PID and IMC-PID have integral action)
    assert abs(w["level_pid_cm"][-1] - got["setpoint_cm"]) < 0.05


def test_tank_cases_in_check_and_sweep_are_refused_as_by_the_cli(tmp_path):
    assert cli("check", TANK).returncode == 2
    with pytest.raises(emt.CaseError):
        emt.check([TANK])
    assert cli("sweep", TANK, "--param", "scenario.setpoint_cm=18,20", "-o", tmp_path).returncode == 2
    with pytest.raises(emt.CaseError):
        emt.sweep(TANK, {"scenario.setpoint_cm": [18, 20]})


# --- random sweeps and netlist sweeps = `emt sweep`


def test_random_case_sweep_is_emt_sweep(tmp_path):
    p = cli("sweep", CASE1, "--param", "fault.resistance=uniform:0.5:1.0", "--samples", "3", "--seed", "7", *SHORT_CLI, "-o", tmp_path, "--jobs", "2")
    assert p.returncode == 0, p.stderr
    want = json.loads((tmp_path / "sweep.json").read_text())
    got = emt.sweep(CASE1, {"fault.resistance": "uniform:0.5:1.0"}, set=SHORT, samples=3, seed=7, jobs=2)
    assert no_wall(got) == no_wall(want["rows"])
    assert got.samples == 3 and got.seed == 7
    assert got.statistics == want["statistics"]
    r = [row["fault.resistance"] for row in got]
    assert len(set(r)) == 3 and all(0.5 <= x <= 1.0 for x in r)


def test_netlist_sweeps_are_emt_sweep_and_the_phasor_solution(tmp_path):
    # grid: the measured current amplitude is the exact phasor one
    p = cli("sweep", RL3, "--param", "rl=2,5", "-o", tmp_path / "g", "--jobs", "2")
    assert p.returncode == 0, p.stderr
    want = json.loads((tmp_path / "g" / "sweep.json").read_text())
    got = emt.sweep(RL3, {"rl": [2, 5]}, jobs=2)
    assert no_wall(got) == no_wall(want["rows"] if isinstance(want, dict) else want)
    w = 2 * math.pi * 50
    for row in got:
        z = abs(complex(0.1 + row["rl"], w * (1e-3 + 10e-3)))
        assert row["ia"] == pytest.approx(400 * math.sqrt(2 / 3) / z, rel=1e-3)
    # random, with a fixed parameter
    p = cli("sweep", RL3, "--param", "rl=uniform:2:8", "--set", "ll=20m", "--samples", "4", "--seed", "3", "-o", tmp_path / "r")
    assert p.returncode == 0, p.stderr
    want = json.loads((tmp_path / "r" / "sweep.json").read_text())
    got = emt.sweep(RL3, {"rl": "uniform:2:8"}, set={"ll": 0.02}, samples=4, seed=3, as_frame=False)
    assert no_wall(got) == no_wall(want["rows"]) and got.statistics == want["statistics"]
    other = emt.sweep(RL3, {"rl": "uniform:2:8"}, set={"ll": 0.02}, samples=4, seed=4)
    assert [r["rl"] for r in other] != [r["rl"] for r in got]
    with pytest.raises(emt.CaseError):
        emt.sweep(RL3, {"no_such": [1, 2]})
    with pytest.raises(ValueError):
        emt.sweep(RL3, {"rl": [1, 2]}, seed=1)


# --- run_case(outdir=...) writes the files of `emt run`


def test_run_case_outdir_writes_the_files_of_emt_run(tmp_path):
    p = cli("run", CASE1, *SHORT_CLI, "-o", tmp_path / "cli")
    assert p.returncode == 0, p.stderr
    cdir, pdir = tmp_path / "cli" / "case1_sag_rl", tmp_path / "py" / "case1_sag_rl"
    got = emt.run_case(CASE1, set=SHORT, outdir=tmp_path / "py")
    files = sorted(f.name for f in cdir.iterdir())
    assert sorted(f.name for f in pdir.iterdir()) == files
    for f in ["load_voltage.png", "spectrum.png", "itic.png", "phase_a.png", "inverter_dc.png"]:
        assert f in files
    for f in files:
        if f == "summary.json":
            continue
        assert (pdir / f).read_bytes() == (cdir / f).read_bytes(), f
    want = json.loads((cdir / "summary.json").read_text())
    mine = json.loads((pdir / "summary.json").read_text())
    for s in (want, mine):
        s.pop("wall_time_s")
    assert mine == want
    # the returned waveforms are every row of waveforms.csv
    with open(cdir / "waveforms.csv", newline="") as f:
        lines = list(csv.reader(f))
    rows = np.array([[float(x) for x in l] for l in lines[1:]])
    w = got["waveforms"]
    assert ["time"] + w.names == lines[0]
    assert np.array_equal(w.time, rows[:, 0]) and np.array_equal(w["v(load_a)"], rows[:, 1 + w.names.index("v(load_a)")])
