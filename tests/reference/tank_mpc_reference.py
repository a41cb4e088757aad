#!/usr/bin/env python3
"""Independent reference for the tank study's MPC closed loop on plant (b) (the source's state-space model).

Used by tests/e2e/tank.rs. Re-implements the controller defined in docs/tank.md from its definition, with
other numerical methods than emt's:
  * ZOH discretisation by scipy.linalg.expm of the block matrix;
  * the steady-state Kalman filter (model augmented with an integrating output disturbance) from
    scipy.linalg.solve_discrete_are (emt iterates the Riccati recursion);
  * the prediction matrices by simulating the model (emt forms C A^j B products);
  * the constrained QP rewritten in the input levels U (u(k+l) = u(k-1) + du(k) + ... + du(k+l)) as a
    bounded-variable least-squares problem, solved by scipy.optimize.lsq_linear(method="bvls") (emt uses its
    own active-set method on the move form).
The plant is model (b) itself or the FOPDT (a) discretised exactly at Ts (input held by the ZOH).
Prints one line per MPC sample: `t_s valve_percent` (valve = 30 % + 6.25 %/mA * u).
"""
import argparse
import numpy as np
from scipy.linalg import expm, solve_discrete_are
from scipy.optimize import lsq_linear

p = argparse.ArgumentParser()
p.add_argument("--ts", type=float, default=10.0)
p.add_argument("--p", type=int, default=30)
p.add_argument("--m", type=int, default=7)
p.add_argument("--w", type=float, default=0.0)
p.add_argument("--valve-min", type=float, default=25.0)
p.add_argument("--valve-max", type=float, default=75.0)
p.add_argument("--valve0", type=float, default=30.0)
p.add_argument("--per-unit", type=float, default=6.25)
p.add_argument("--setpoint", type=float, default=4.0, help="set-point step in deviation, cm")
p.add_argument("--t-end", type=float, default=1500.0)
p.add_argument("--q-process", type=float, default=1e-3)
p.add_argument("--q-disturbance", type=float, default=1.0)
p.add_argument("--r-measurement", type=float, default=1.0)
p.add_argument("--plant", choices=["state_space", "fopdt"], default="state_space",
               help="state_space: model (b) itself; fopdt: 2.688 e^-40s/(115 s + 1), exact at Ts (delay 40/Ts samples)")
a = p.parse_args()

Ac = np.array([[-0.0587, -0.0278], [0.0156, 0.0]])
Bc = np.array([[0.25], [0.0]])
C = np.array([[-0.0935, 0.2992]])
blk = np.zeros((3, 3))
blk[:2, :2] = Ac * a.ts
blk[:2, 2:] = Bc * a.ts
E = expm(blk)
A, B = E[:2, :2], E[:2, 2:]

# Kalman filter on z = [x; d], d an integrating output disturbance
Az = np.eye(3)
Az[:2, :2] = A
Bz = np.vstack([B, [[0.0]]])
Cz = np.hstack([C, [[1.0]]])
Q = np.diag([a.q_process, a.q_process, a.q_disturbance])
R = np.array([[a.r_measurement]])
Pk = solve_discrete_are(Az.T, Cz.T, Q, R)
K = Pk @ Cz.T @ np.linalg.inv(Cz @ Pk @ Cz.T + R)

u_lo = (a.valve_min - a.valve0) / a.per_unit
u_hi = (a.valve_max - a.valve0) / a.per_unit


def predict(x, d, levels):
    """Outputs y(k+1..k+P) for input levels u(k+l) (held after the last one)."""
    y = np.zeros(a.p)
    for j in range(a.p):
        u = levels[min(j, len(levels) - 1)]
        x = A @ x + B[:, 0] * u
        y[j] = (C @ x)[0] + d
    return y


x_plant = np.zeros(2)
nd = int(round(40.0 / a.ts))
assert abs(nd * a.ts - 40.0) < 1e-9, "the FOPDT delay must be a whole number of samples"
af = np.exp(-a.ts / 115.0)
y_fopdt = 0.0
u_hist = [0.0] * nd
z = np.zeros(3)
u_prev = 0.0
n = int(round(a.t_end / a.ts))
for k in range(n + 1):
    y = (C @ x_plant)[0] if a.plant == "state_space" else y_fopdt
    z = z + K[:, 0] * (y - (Cz @ z)[0])
    x, d = z[:2], z[2]
    # y = y0 + G U with U the M input levels; y0 = response with all levels zero
    y0 = predict(x, d, np.zeros(a.m))
    G = np.zeros((a.p, a.m))
    for l in range(a.m):
        lv = np.zeros(a.m)
        lv[l] = 1.0
        G[:, l] = predict(x, d, lv) - y0
    rows = [G]
    rhs = [a.setpoint - y0]
    if a.w > 0:
        # moves du = D U - u_prev e1
        D = np.eye(a.m) - np.eye(a.m, k=-1)
        rows.append(np.sqrt(a.w) * D)
        e1 = np.zeros(a.m)
        e1[0] = u_prev
        rhs.append(np.sqrt(a.w) * e1)
    sol = lsq_linear(np.vstack(rows), np.concatenate(rhs), bounds=(u_lo, u_hi), method="bvls", tol=1e-15)
    u = sol.x[0]
    print(f"{k * a.ts} {a.valve0 + a.per_unit * u:.15g}")
    z = Az @ z + Bz[:, 0] * u
    x_plant = A @ x_plant + B[:, 0] * u
    u_hist.append(u)
    y_fopdt = af * y_fopdt + 2.688 * (1.0 - af) * u_hist.pop(0)
    u_prev = u
