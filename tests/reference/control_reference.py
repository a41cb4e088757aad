#!/usr/bin/env python3
"""Reference step metrics, margins, Ms and Mt from python-control for the `emt` control tests.

Run by tests/e2e/design.rs (CI pip-installs tests/requirements.txt): prints one JSON object with a
list of cases, each with its definition (so the Rust side needs no copy of the numbers) and the
reference values computed here:

* kind "loop": unity feedback around a rational L(s); python-control step_info (on a fine grid) and
  stability_margins; Ms = 1/sm (python-control's stability margin is min |1 + L|); Mt from a dense
  frequency sweep refined with scipy.
* kind "imc": IMC designed here independently (numpy roots for the factorisation, python-control
  algebra for Gc = q/(1 - q G)); dead time handled exactly: the nominal T = G+ e^{-theta s}/(lambda s+1)^n
  is the rational step shifted by theta, margins from an FRD of L = T/(1 - T).
* kind "imc-pid", "cohen-coon": the FOPDT loop with the exact dead time: time response by a
  sample-exact delay line around the ZOH-discretised rational loop (h = theta/20000), margins from an
  FRD of L0(jw) e^{-jw theta} with python-control's FRD stability_margins.

Usage: python3 control_reference.py [--pretty]
"""

import json
import sys

import numpy as np
import control as ct
from scipy.optimize import minimize_scalar
from scipy.signal import lfilter, residue

T_NUM = 60_001


def grid_for(roots, delay):
    mags = [abs(r) for r in roots if abs(r) > 0]
    if delay > 0:
        mags.append(1.0 / delay)
    if not mags:
        mags = [1.0]
    lo, hi = min(mags) * 1e-3, max(mags) * 1e3
    if delay > 0:
        # Beyond 20/theta the delay only adds phase-crossing copies with smaller |L| (the GM picked
        # is the one closest to 0 dB, always below this frequency for the loops tested here).
        hi = min(hi, 20.0 / delay)
    w = np.logspace(np.log10(lo), np.log10(hi), int(400 * np.log10(hi / lo)) + 1)
    if delay > 0:
        # keep the delay phase step below 0.05 rad
        extra = np.arange(lo, hi, 0.05 / delay)
        w = np.union1d(w, extra)
    return w


def peak(f, w):
    vals = f(w)
    k = int(np.argmax(vals))
    if 0 < k < len(w) - 1:
        res = minimize_scalar(lambda x: -f(np.array([np.exp(x)]))[0],
                              bounds=(np.log(w[k - 1]), np.log(w[k + 1])), method="bounded",
                              options={"xatol": 1e-12})
        return float(-res.fun), float(np.exp(res.x))
    return float(vals[k]), float(w[k])


def dc_peak(peak_w, dc):
    """Include the DC limit w = 0 in a peak search (|T(0)| = 1 for loops with integral action)."""
    value, w = peak_w
    return (abs(dc), 0.0) if np.isfinite(dc) and abs(dc) >= value else (value, w)


def db(x):
    return 20.0 * np.log10(x)


def margins_dict(gm, pm, wpc, wgc):
    return {
        "gain_margin_db": None if not np.isfinite(gm) else float(db(gm)),
        "phase_margin_deg": None if not np.isfinite(pm) else float(pm),
        "phase_crossover_rad_s": None if not np.isfinite(wpc) else float(wpc),
        "gain_crossover_rad_s": None if not np.isfinite(wgc) else float(wgc),
    }


def step_dict(info, delay=0.0):
    over = float(info["Overshoot"])
    return {
        "rise_time_s": float(info["RiseTime"]),
        "settling_time_s": float(info["SettlingTime"]) + delay,
        "overshoot_percent": over,
        "peak_time_s": (float(info["PeakTime"]) + delay) if over > 0 else None,
    }


def horizon(sys_cl):
    p = ct.poles(sys_cl)
    sigma = min(-np.real(p))
    return 15.0 / sigma


def rational_loop(num, den):
    L = ct.tf(num, den)
    T = ct.feedback(L, 1)
    t = np.linspace(0, horizon(T), T_NUM)
    info = ct.step_info(T, T=t)
    gm, pm, sm, wpc, wgc, wms = ct.stability_margins(L)
    w = grid_for(np.concatenate([ct.poles(L), ct.zeros(L)]), 0.0)
    dc = float(np.real(ct.dcgain(T)))
    mt, wmt = dc_peak(peak(lambda x: np.abs(T(1j * x)), w), dc)
    ms, _ = dc_peak(peak(lambda x: np.abs(1.0 / (1.0 + L(1j * x))), w), 1.0 - dc)
    check_ms(ms, sm)
    out = {"dt_s": float(t[1] - t[0])}
    out.update(step_dict(info))
    out.update(margins_dict(gm, pm, wpc, wgc))
    out.update({"ms_db": float(db(ms)), "mt_db": float(db(mt))})
    return out


def check_ms(ms, sm):
    """The dense-sweep Ms must agree with python-control's stability margin sm = 1/Ms when it has one."""
    if np.isfinite(sm) and sm > 0:
        assert abs(db(ms) - db(1.0 / sm)) < 1e-3, (ms, 1.0 / sm)


def imc_reference(num, den, delay, lam, order):
    G = ct.tf(num, den)
    z = np.roots(num) if len(num) > 1 else np.array([])
    bad = [r for r in z if np.real(r) >= 0]
    good = [r for r in z if np.real(r) < 0]
    # G+ = prod(1 - s/z) over non-invertible zeros (unit DC gain); G- = G / G+.
    pplus = np.array([1.0])
    for r in bad:
        pplus = np.polymul(pplus, np.array([-1.0 / r, 1.0]))
    pplus = np.real(pplus)
    kplus = np.real(np.prod([-1.0 / r for r in bad])) if bad else 1.0
    nminus = np.real(np.poly(good)) * (num[0] / kplus) if bad else np.array(num, dtype=float)
    Gminus = ct.tf(nminus, den)
    F = ct.tf([1.0], np.real(np.poly([-1.0 / lam] * order)) * lam ** order)
    q = ct.minreal(F / Gminus, verbose=False)
    Tn = ct.tf(pplus, np.real(np.poly([-1.0 / lam] * order)) * lam ** order)
    out = {}
    if delay == 0:
        Gc = ct.minreal(ct.feedback(q, G, sign=1), verbose=False)
        L = ct.minreal(Gc * G, verbose=False)
        T = ct.feedback(L, 1)
        t = np.linspace(0, horizon(T), T_NUM)
        info = ct.step_info(T, T=t)
        gm, pm, sm, wpc, wgc, wms = ct.stability_margins(L)
        w = grid_for(np.concatenate([ct.poles(L), ct.zeros(L)]), 0.0)
        dc = float(np.real(ct.dcgain(T)))
        mt, _ = dc_peak(peak(lambda x: np.abs(T(1j * x)), w), dc)
        ms, _ = dc_peak(peak(lambda x: np.abs(1.0 / (1.0 + L(1j * x))), w), 1.0 - dc)
        check_ms(ms, sm)
        out["dt_s"] = float(t[1] - t[0])
        out.update(step_dict(info))
        # Gc as an ideal PID times a first-order filter, when it is one.
        n, d = Gc.num[0][0], Gc.den[0][0]
        n = np.trim_zeros(n / d[0], "f")
        d = d / d[0]
        if len(d) <= 3 and abs(d[-1]) < 1e-9 * max(abs(d)) and len(n) <= 3:
            q0 = d[:-1]
            a1, a0 = (q0[0], q0[1]) if len(q0) == 2 else (0.0, q0[0])
            b = np.concatenate([np.zeros(3 - len(n)), n])
            out.update({"kc": b[1] / a0, "tau_i_s": b[1] / b[2], "tau_d_s": b[0] / b[1], "tau_f_s": a1 / a0})
    else:
        t = np.linspace(0, horizon(Tn), T_NUM)
        info = ct.step_info(Tn, T=t)
        out["dt_s"] = float(t[1] - t[0])
        out.update(step_dict(info, delay))
        w = grid_for(np.concatenate([ct.poles(Tn), ct.zeros(G), ct.poles(G)]), delay)
        Tw = Tn(1j * w) * np.exp(-1j * w * delay)
        Lw = Tw / (1 - Tw)
        gm, pm, sm, wpc, wgc, wms = ct.stability_margins(ct.frd(Lw, w))
        dc = float(np.real(ct.dcgain(Tn)))
        ms, _ = dc_peak(peak(lambda x: np.abs(1 - Tn(1j * x) * np.exp(-1j * x * delay)), w), 1.0 - dc)
        mt, _ = dc_peak(peak(lambda x: np.abs(Tn(1j * x)), w), dc)
        check_ms(ms, sm)
    out.update(margins_dict(gm, pm, wpc, wgc))
    out.update({"ms_db": float(db(ms)), "mt_db": float(db(mt))})
    return out


def imc_pid_tuning(k, tau, theta, lam, form):
    ti = tau + theta / 2
    td = tau * theta / (2 * tau + theta)
    if form == "pi":
        return (2 * tau + theta) / (2 * k * lam), ti, 0.0, 0.0
    if form == "pid":
        return (2 * tau + theta) / (k * (2 * lam + theta)), ti, td, 0.0
    return (2 * tau + theta) / (2 * k * (lam + theta)), ti, td, lam * theta / (2 * (lam + theta))


def cohen_coon_tuning(k, tau, theta, form):
    r = theta / tau
    g = tau / (k * theta)
    if form == "pi":
        return g * (0.9 + r / 12), theta * (30 + 3 * r) / (9 + 20 * r), 0.0, 0.0
    return g * (4 / 3 + r / 4), theta * (32 + 6 * r) / (13 + 8 * r), 4 * theta / (11 + 2 * r), 0.0


def fopdt_loop(k, tau, theta, tuning):
    kc, ti, td, tf = tuning
    C = ct.tf([kc * ti * td, kc * ti, kc], np.polymul([ti, 0.0], [tf, 1.0]) if tf > 0 else [ti, 0.0])
    L0 = C * ct.tf([k], [tau, 1.0])
    # Time domain: ZOH-discretised rational loop + an exact delay line of nd samples. Within one block
    # of nd samples the loop output is already known (it is the block before, delayed), so each block
    # is one vectorised lfilter call with the filter state carried over.
    nd = 20000
    h = theta / nd
    t_end = 30.0 * (tau + theta)
    blocks = int(np.ceil(t_end / theta))
    # ZOH of L0 as a parallel sum of first-order sections (partial fractions, simple poles): one
    # well-conditioned one-pole filter per pole instead of an ill-conditioned high-order polynomial.
    num = np.asarray(L0.num[0][0], dtype=float)
    den = np.asarray(L0.den[0][0], dtype=float)
    res, poles, direct = residue(num, den)
    sections = []
    for r, p in zip(res, poles):
        a = np.exp(p * h)
        bcoef = r * h * (1.0 + p * h / 2.0) if abs(p * h) < 1e-8 else r * (a - 1.0) / p
        sections.append((np.array([0.0, bcoef]), np.array([1.0, -a]), np.zeros(1, dtype=complex)))
    dterm = float(np.real(direct[0])) if len(direct) else 0.0
    y = np.zeros(blocks * nd + 1)
    w_prev = np.zeros(nd)
    for blk in range(blocks):
        y[blk * nd:(blk + 1) * nd] = w_prev
        e = 1.0 - w_prev
        w = dterm * e
        for i, (bs, as_, zi) in enumerate(sections):
            out, zf = lfilter(bs, as_, e.astype(complex), zi=zi)
            sections[i] = (bs, as_, zf)
            w = w + np.real(out)
        w_prev = w
    y[blocks * nd] = w_prev[0]
    t = np.arange(blocks * nd + 1) * h
    info = ct.step_info(y, T=t, yfinal=1.0)
    w = grid_for(np.concatenate([ct.poles(L0), ct.zeros(L0)]), theta)
    Lw = L0(1j * w) * np.exp(-1j * w * theta)
    gm, pm, sm, wpc, wgc, wms = ct.stability_margins(ct.frd(Lw, w))
    Lf = lambda x: L0(1j * x) * np.exp(-1j * x * theta)
    # Integral action: T(0) = 1, S(0) = 0.
    ms, _ = dc_peak(peak(lambda x: np.abs(1.0 / (1.0 + Lf(x))), w), 0.0)
    mt, _ = dc_peak(peak(lambda x: np.abs(Lf(x) / (1.0 + Lf(x))), w), 1.0)
    check_ms(ms, sm)
    out = {"dt_s": h, "kc": kc, "tau_i_s": ti, "tau_d_s": td, "tau_f_s": tf}
    out.update(step_dict(info))
    out.update(margins_dict(gm, pm, wpc, wgc))
    out.update({"ms_db": float(db(ms)), "mt_db": float(db(mt))})
    return out


def main():
    cases = []
    loops = {
        "third_order_type1": ([4.0], [1.0, 3.0, 2.0, 0.0]),
        "second_order_zeta_0_3": ([100.0], [1.0, 6.0, 0.0]),
        "lead_compensated": ([5.0, 10.0], [0.05, 1.05, 1.0, 0.0]),
        "pi_on_first_order_biproper": ([2.0, 1.0], [1.0, 1.0, 0.0]),
        "fourth_order": ([8.0, 4.0], [1.0, 6.0, 11.0, 6.0, 0.0]),
    }
    for name, (num, den) in loops.items():
        c = {"name": name, "kind": "loop", "num": num, "den": den}
        c["reference"] = rational_loop(num, den)
        cases.append(c)
    L, R, C = 3e-3, 1.0, 20e-6
    lc_num, lc_den = [1.0 / (L * C)], [1.0, R / L, 1.0 / (L * C)]
    imc_cases = [("lc_filter_lambda_%g" % lam, lc_num, lc_den, 0.0, lam, 2) for lam in (1e-4, 5e-4, 1e-3, 3e-3)]
    imc_cases += [
        ("rhp_zero_plant", [-2.0, 1.0], [3.0, 4.0, 1.0], 0.0, 0.5, 2),
        ("first_order_with_delay", [2.0], [5.0, 1.0], 1.0, 1.0, 1),
        ("second_order_with_delay_n2", [1.0], [2.0, 3.0, 1.0], 0.5, 0.8, 2),
    ]
    for name, num, den, delay, lam, order in imc_cases:
        c = {"name": name, "kind": "imc", "num": num, "den": den, "delay": delay, "lambda": lam, "order": order}
        c["reference"] = imc_reference(num, den, delay, lam, order)
        cases.append(c)
    k, tau, theta = 2.688, 115.0, 40.0
    for form, lam in (("pid", 32.0), ("pid-filter", 20.0), ("pi", 70.0)):
        c = {"name": "tank_imc_pid_%s" % form, "kind": "imc-pid", "k": k, "tau": tau, "theta": theta,
             "lambda": lam, "form": form}
        c["reference"] = fopdt_loop(k, tau, theta, imc_pid_tuning(k, tau, theta, lam, form))
        cases.append(c)
    for form in ("pi", "pid"):
        c = {"name": "tank_cohen_coon_%s" % form, "kind": "cohen-coon", "k": k, "tau": tau, "theta": theta,
             "form": form}
        c["reference"] = fopdt_loop(k, tau, theta, cohen_coon_tuning(k, tau, theta, form))
        cases.append(c)
    doc = {
        "generated_by": "tests/reference/control_reference.py",
        "python_control": ct.__version__,
        "numpy": np.__version__,
        "cases": cases,
    }
    print(json.dumps(doc, indent=1 if "--pretty" in sys.argv else None))


if __name__ == "__main__":
    main()
