#!/usr/bin/env python3
"""Independent reference for the saturable-inductor inrush (tests/e2e/saturable.rs).

A sinusoidal source vp*sin(2*pi*f*t) energises, through a resistor R, an inductor whose flux
linkage phi and current i follow an odd-symmetric piecewise-linear curve given for i >= 0 (the
origin implied, the last slope continued). The circuit is the ODE

    dphi/dt = vp*sin(2*pi*f*t) - R*i(phi),   phi(0) = phi0,

solved with scipy's solve_ivp (DOP853, rtol 1e-12, atol 1e-12 Wb-turns) segment by segment: on
each linear segment of the curve the right-hand side is smooth, an event stops the integration
where the flux reaches the segment's end (the knee located to the solver's tolerance) and the
integration restarts on the next segment. The current is the curve's at the solved flux. No MNA,
no companion model: nothing of emt's. Output: CSV `time,i,phi` on the grid k*dt, k = 0..tstop/dt.

usage: saturable_ode.py --vp 100 --f 50 --r 2 --curve 0.3,0.3,1,0.35,10,0.45 --phi0 0 \
                        --tstop 0.2 --dt 1e-5
"""

import argparse
import sys

import numpy as np
from scipy.integrate import solve_ivp


def curve_current(pts, phi):
    """Current at flux `phi` on the odd-symmetric curve `pts` ((i, phi) for i >= 0, origin first)."""
    ii = np.array([p[0] for p in pts])
    ff = np.array([p[1] for p in pts])
    s, a = np.sign(phi), abs(phi)
    if a <= ff[-1]:
        return s * float(np.interp(a, ff, ii))
    # the last slope continued
    slope = (ii[-1] - ii[-2]) / (ff[-1] - ff[-2])
    return s * (ii[-1] + (a - ff[-1]) * slope)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--vp", type=float, required=True)
    ap.add_argument("--f", type=float, required=True)
    ap.add_argument("--r", type=float, required=True)
    ap.add_argument("--curve", required=True, help="i1,phi1,i2,phi2,... for i >= 0")
    ap.add_argument("--phi0", type=float, default=0.0)
    ap.add_argument("--tstop", type=float, required=True)
    ap.add_argument("--dt", type=float, required=True)
    a = ap.parse_args()
    v = [float(x) for x in a.curve.split(",")]
    pts = list(zip(v[0::2], v[1::2]))
    if pts[0] != (0.0, 0.0):
        pts.insert(0, (0.0, 0.0))
    w = 2.0 * np.pi * a.f

    # the knees' fluxes over both signs, ascending (the origin is no knee: one slope through it)
    knees = sorted({p[1] for p in pts[1:-1]} | {-p[1] for p in pts[1:-1]})
    n = int(round(a.tstop / a.dt))
    t_eval = np.arange(n + 1) * a.dt
    phi_out = np.empty(n + 1)
    t0, phi = 0.0, a.phi0
    done, pieces = 0, 0
    while True:
        # the segment holding phi
        lo = max([k for k in knees if k < phi], default=-np.inf)
        hi = min([k for k in knees if k > phi], default=np.inf)
        # its linear law i = i_m + (phi - phi_m) / L from two points inside it
        if np.isfinite(lo) and np.isfinite(hi):
            pa, pb = lo + 0.25 * (hi - lo), lo + 0.75 * (hi - lo)
        elif np.isfinite(lo):
            pa, pb = lo + 1.0, lo + 2.0
        elif np.isfinite(hi):
            pa, pb = hi - 2.0, hi - 1.0
        else:
            pa, pb = -1.0, 1.0
        ia, ib = curve_current(pts, pa), curve_current(pts, pb)
        inv_l = (ib - ia) / (pb - pa)

        def rhs(t, y, ia=ia, pa=pa, inv_l=inv_l):
            return [a.vp * np.sin(w * t) - a.r * (ia + (y[0] - pa) * inv_l)]

        def up(t, y, hi=hi):
            return y[0] - hi

        def down(t, y, lo=lo):
            return y[0] - lo

        up.terminal, up.direction = True, 1
        down.terminal, down.direction = True, -1
        sol = solve_ivp(rhs, (t0, t_eval[-1]), [phi], method="DOP853", rtol=1e-12,
                        atol=1e-12, dense_output=True, events=[up, down])
        if sol.status < 0:
            sys.exit(f"solve_ivp failed: {sol.message}")
        t1 = sol.t[-1]
        while done <= n and t_eval[done] <= t1:
            phi_out[done] = sol.sol(t_eval[done])[0]
            done += 1
        if sol.status == 0 or done > n:
            break
        # at a knee: continue from it on the next segment
        pieces += 1
        if pieces > 100000:
            sys.exit("more than 100000 knee crossings")
        # (just inside it, so that the event back through the same knee starts from a non-zero
        # value: solve_ivp would take a zero at the start for a crossing)
        t0 = t1
        if len(sol.t_events[0]) > 0:
            phi = hi + 1e-13 * max(1.0, abs(hi))
        else:
            phi = lo - 1e-13 * max(1.0, abs(lo))
    out = sys.stdout
    out.write("time,i,phi\n")
    for t, ph in zip(t_eval, phi_out):
        out.write(f"{float(t)!r},{float(curve_current(pts, ph))!r},{float(ph)!r}\n")
    print(f"saturable_ode: {pieces} knee crossings", file=sys.stderr)


if __name__ == "__main__":
    main()
