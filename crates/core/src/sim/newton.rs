//! The Newton-Raphson iteration of a solve with nonlinear devices, by compensation: the linear
//! network (each device as its constant conductance `g0`) is solved as for every other network;
//! its response to a unit current through each device, `Z` (one column per device, all MNA
//! indices), is computed once per switching state from the cached factorisation; the devices'
//! remaining currents `u = i(v) - g0 v` then solve the small dense system of the devices' ports,
//!
//! ```text
//! v = v0 + W u,    u_j = i_j(v*_j) - g0_j v*_j + (g_j(v*_j) - g0_j) (v_j - v*_j),
//! ```
//!
//! (`W` the port rows of `Z`) by Newton's method with SPICE's junction limiting, and the solution
//! is `x = x0 + Z u`. Every iterate is the full-system Newton iterate of SPICE's companion
//! linearisation (the linear part is eliminated exactly), without a factorisation per iteration.
//! A junction's charge `q(v)` adds its companion `2/dt (q(v) - q_n) - i_n` (trapezoidal; without
//! `i_n`, backward Euler over half a step) to `i_j(v)` and `2/dt dq/dv` to its conductance, in a
//! separate instance of the iteration (`iterate::<true>`) used only when some junction stores
//! charge. Used only when the circuit has nonlinear devices; allocates nothing after the first
//! solve.

use super::{Engine, Method};
use crate::behav::DdtIo;
use crate::elements::nonlinear::{Law, Nonlinear};
use crate::elements::supernode::Supernodes;
use crate::solver::Factor;
use crate::SimError;

/// Relative tolerance of the device voltages and currents between iterates (SPICE's `RELTOL` is
/// 1e-3; tighter, since the quadratic convergence makes the last digits cheap).
pub(crate) const RELTOL: f64 = 1e-6;
/// Absolute voltage tolerance, V (SPICE's `VNTOL` 1e-6).
pub(crate) const VNTOL: f64 = 1e-9;
/// Absolute current tolerance, A (SPICE's `ABSTOL`).
pub(crate) const ABSTOL: f64 = 1e-12;
/// SPICE's default tolerances (`RELTOL` 1e-3, `VNTOL` 1e-6 V), accepted when the iteration makes
/// no more progress (its changes at the rounding floor of an ill-conditioned port system).
pub(crate) const FLOOR_RELTOL: f64 = 1e-3;
/// See [`FLOOR_RELTOL`], V.
pub(crate) const FLOOR_VNTOL: f64 = 1e-6;
/// Iterations of one solve before it fails ([`SimError::NoConvergence`]).
pub(crate) const MAX_ITER: u32 = 100;

/// The nonlinear devices and the work of their iteration.
#[derive(Debug, Clone, Default)]
pub(crate) struct Newton {
    /// The devices.
    pub dev: Nonlinear,
    /// `Z`: device `k`'s column at `k * ntot` (the MNA response to a unit current a -> b through it).
    z: Vec<f64>,
    /// `W`, row-major `m x m`: `W[j][k] = Z_k[a_j] - Z_k[b_j]`.
    w: Vec<f64>,
    /// The switching key `z` was computed for, when `z_ok`.
    key: Vec<u64>,
    /// Whether `z` and `w` hold the active factorisation's response.
    z_ok: bool,
    /// A column's right-hand side (all MNA indices).
    col: Vec<f64>,
    /// The Jacobian `I - D W` (row-major) and right-hand side, then the solution `u`.
    jac: Vec<f64>,
    u: Vec<f64>,
    /// Port voltages of the linear solution, the linearisation point, the new iterate.
    v0: Vec<f64>,
    vs: Vec<f64>,
    vn: Vec<f64>,
    /// Current and conductance at the linearisation point.
    is: Vec<f64>,
    gs: Vec<f64>,
    /// The linearised device currents at the new iterate.
    ih: Vec<f64>,
    /// The run's first failure: (device, iterations, last voltage change).
    pub failed: Option<(usize, u32, f64)>,
    /// The charges' companion of the present solve (with junction charge only): `2 / dt`, each
    /// device's charge at the solve's start and the trapezoidal rule's previous charge current
    /// (0 for backward Euler at half a step).
    alpha: f64,
    qp: Vec<f64>,
    qi: Vec<f64>,
    /// Behavioural sources (multi-port rows): device `j`'s sensed voltages are
    /// `soff[j]..soff[j + 1]` (empty for a two-terminal device) of the MNA pairs `sab`.
    soff: Vec<usize>,
    sab: Vec<(u32, u32)>,
    /// `S`, row-major `ns x m`: `S[l][k] = Z_k[p_l] - Z_k[q_l]`.
    s: Vec<f64>,
    /// Sensed voltages of the linear solution, at the linearisation point, the new iterate;
    /// the partial derivatives of the source's current at the linearisation point.
    y0: Vec<f64>,
    ys: Vec<f64>,
    yn: Vec<f64>,
    jy: Vec<f64>,
    /// Device `j`'s `ddt()` occurrences are `ddt_off[j]..ddt_off[j + 1]` of the state's `dd_x`.
    ddt_off: Vec<usize>,
    /// An expression's inputs, partials and stack.
    xin: Vec<f64>,
    grad: Vec<f64>,
    stack: Vec<f64>,
}

/// Solve `a x = b` in place (`a` row-major `m x m`, destroyed; `b` becomes `x`) by Gaussian
/// elimination with partial pivoting on rows scaled to a largest entry in [1, 2); false when a
/// pivot vanishes. The rows' scales differ by many decades (a device's row is `1 - (g - g0) W`:
/// an off junction behind 1e12 ohm has a diagonal of 1e-8 beside a conducting one's 1e4), and
/// unscaled pivoting lets the large row swamp the small one's equation in rounding: a 2-cycle of
/// the iteration behind a 1e12 ohm switch, `netlists/spice/junction_behind_open_switch.cir`.
fn dense_solve(m: usize, a: &mut [f64], b: &mut [f64]) -> bool {
    for r in 0..m {
        let row = &mut a[r * m..(r + 1) * m];
        let s = row.iter().fold(0.0f64, |s, x| s.max(x.abs()));
        if s > 0.0 && s.is_finite() {
            // a power of two: the scaling itself rounds nothing
            let inv = (-s.log2().floor()).exp2();
            row.iter_mut().for_each(|x| *x *= inv);
            b[r] *= inv;
        }
    }
    for c in 0..m {
        let mut p = c;
        for r in c + 1..m {
            if a[r * m + c].abs() > a[p * m + c].abs() {
                p = r;
            }
        }
        let piv = a[p * m + c];
        if piv == 0.0 || !piv.is_finite() {
            return false;
        }
        if p != c {
            for k in 0..m {
                a.swap(c * m + k, p * m + k);
            }
            b.swap(c, p);
        }
        for r in c + 1..m {
            let f = a[r * m + c] / piv;
            if f != 0.0 {
                for k in c..m {
                    a[r * m + k] -= f * a[c * m + k];
                }
                b[r] -= f * b[c];
            }
        }
    }
    for c in (0..m).rev() {
        let mut s = b[c];
        for k in c + 1..m {
            s -= a[c * m + k] * b[k];
        }
        b[c] = s / a[c * m + c];
    }
    true
}

impl Newton {
    /// Forget the response columns (after a snapshot load): the next solve recomputes them from
    /// the active factorisation.
    pub(crate) fn invalidate(&mut self) {
        self.z_ok = false;
    }

    /// The devices `dev` with their work buffers for `ntot` MNA indices and switching keys of
    /// `nwords` words.
    pub(crate) fn new(dev: Nonlinear, ntot: usize, nwords: usize) -> Newton {
        let mut s = Newton {
            dev,
            ..Default::default()
        };
        s.prepare(ntot, nwords);
        s.prepare_behav();
        if s.dev.has_charge() {
            s.qp = vec![0.0; s.dev.len()];
            s.qi = vec![0.0; s.dev.len()];
        }
        s
    }

    /// The sensed-voltage tables of the behavioural sources (all empty without them).
    fn prepare_behav(&mut self) {
        let m = self.dev.len();
        self.soff = vec![0; m + 1];
        self.ddt_off = vec![0; m + 1];
        let (mut nin, mut nst) = (0, 0);
        for j in 0..m {
            self.ddt_off[j + 1] = self.ddt_off[j];
            if let Law::Behav { expr, sense } = &self.dev.law[j] {
                self.sab.extend_from_slice(sense);
                nin = nin.max(expr.inputs());
                nst = nst.max(expr.stack_len());
                self.ddt_off[j + 1] += expr.ddts();
            }
            self.soff[j + 1] = self.sab.len();
        }
        let ns = self.sab.len();
        self.s = vec![0.0; ns * m];
        for v in [&mut self.y0, &mut self.ys, &mut self.yn, &mut self.jy] {
            *v = vec![0.0; ns];
        }
        self.xin = vec![0.0; nin];
        self.grad = vec![0.0; nin];
        self.stack = vec![0.0; nst];
    }

    fn prepare(&mut self, ntot: usize, nwords: usize) {
        let m = self.dev.len();
        self.z = vec![0.0; m * ntot];
        self.w = vec![0.0; m * m];
        self.key = vec![u64::MAX; nwords];
        self.col = vec![0.0; ntot];
        self.jac = vec![0.0; m * m];
        for v in [
            &mut self.u,
            &mut self.v0,
            &mut self.vs,
            &mut self.vn,
            &mut self.is,
            &mut self.gs,
            &mut self.ih,
        ] {
            *v = vec![0.0; m];
        }
    }

    /// `Z` and `W` of factorisation `f` (switching key `key`) unless they are current.
    fn refresh(
        &mut self,
        f: &Factor,
        key: &[u64],
        (nu, sn): (usize, &Supernodes),
        ysc: &mut [f64],
    ) {
        if self.z_ok && self.key == key {
            return;
        }
        let ntot = self.col.len();
        let ng = ntot - 1;
        let m = self.dev.len();
        for k in 0..m {
            self.col.fill(0.0);
            let (a, b) = (self.dev.a[k] as usize, self.dev.b[k] as usize);
            if a < ng {
                self.col[a] -= 1.0;
            }
            if b < ng {
                self.col[b] += 1.0;
            }
            sn.fold_rows(&mut self.col);
            let z = &mut self.z[k * ntot..(k + 1) * ntot];
            z.fill(0.0);
            f.solve(&self.col[..nu], ysc, &mut z[..nu]);
            sn.set_voltages(z);
        }
        for j in 0..m {
            let (a, b) = (self.dev.a[j] as usize, self.dev.b[j] as usize);
            for k in 0..m {
                let z = &self.z[k * ntot..(k + 1) * ntot];
                self.w[j * m + k] = z[a] - z[b];
            }
        }
        for (l, &(p, q)) in self.sab.iter().enumerate() {
            for k in 0..m {
                let z = &self.z[k * ntot..(k + 1) * ntot];
                self.s[l * m + k] = z[p as usize] - z[q as usize];
            }
        }
        self.key.copy_from_slice(key);
        self.z_ok = true;
    }

    /// Iterate from the device voltages `guess` (with the currents `guess_i` of the same solve)
    /// to the solution at time `t`; `x` holds the linear solution and becomes the full one; the
    /// devices' voltages and currents go to `v_out`, `i_out`. `dd`: the `ddt()` arguments at the
    /// previous point, this solve's (out, at the solution), and `1 / h` of the solve. `Q`: with
    /// the junctions' charge (its companion in `alpha`, `qp`, `qi`). Returns the iterations, or
    /// the failing device with the iterations and its last change.
    fn iterate<const Q: bool>(
        &mut self,
        x: &mut [f64],
        t: f64,
        (guess, guess_i): (&[f64], &[f64]),
        (v_out, i_out): (&mut [f64], &mut [f64]),
        dd: (&[f64], &mut [f64], f64),
    ) -> Result<u32, (usize, u32, f64)> {
        let (dd_prev, dd_out, inv_h) = dd;
        let m = self.dev.len();
        let ntot = self.col.len();
        for j in 0..m {
            self.v0[j] = x[self.dev.a[j] as usize] - x[self.dev.b[j] as usize];
            self.vs[j] = guess[j];
        }
        // sensed voltages: this solve's linear response to the previous solve's device currents
        for (l, &(p, q)) in self.sab.iter().enumerate() {
            let mut y = x[p as usize] - x[q as usize];
            for k in 0..m {
                y += self.s[l * m + k] * (guess_i[k] - self.dev.g0[k] * guess[k]);
            }
            self.y0[l] = x[p as usize] - x[q as usize];
            self.ys[l] = y;
        }
        let mut worst = (0usize, 0.0f64);
        for it in 1..=MAX_ITER {
            for j in 0..m {
                if let Law::Behav { expr, .. } = &self.dev.law[j] {
                    let (l0, l1) = (self.soff[j], self.soff[j + 1]);
                    let n = 1 + l1 - l0;
                    self.xin[0] = t;
                    self.xin[1..n].copy_from_slice(&self.ys[l0..l1]);
                    let (d0, d1) = (self.ddt_off[j], self.ddt_off[j + 1]);
                    let mut io = DdtIo {
                        prev: &dd_prev[d0..d1],
                        arg: &mut dd_out[d0..d1],
                        inv_h,
                    };
                    let xs = &self.xin[..n];
                    let f = expr.eval_grad_ddt(xs, &mut self.stack, &mut self.grad[..n], &mut io);
                    self.is[j] = f;
                    self.jy[l0..l1].copy_from_slice(&self.grad[1..n]);
                    let row = &mut self.jac[j * m..(j + 1) * m];
                    row.fill(0.0);
                    let mut rhs = f;
                    for l in l0..l1 {
                        let g = self.jy[l];
                        if g != 0.0 {
                            for (r, sk) in row.iter_mut().zip(&self.s[l * m..(l + 1) * m]) {
                                *r -= g * sk;
                            }
                            rhs += g * (self.y0[l] - self.ys[l]);
                        }
                    }
                    row[j] += 1.0;
                    self.u[j] = rhs;
                    continue;
                }
                let (i, g) = if Q {
                    let c = (self.alpha, self.qp[j], self.qi[j]);
                    self.dev.eval_charged(j, self.vs[j], c)
                } else {
                    self.dev.law[j].eval(self.vs[j])
                };
                self.is[j] = i;
                self.gs[j] = g;
                let d = g - self.dev.g0[j];
                for k in 0..m {
                    self.jac[j * m + k] = -d * self.w[j * m + k];
                }
                self.jac[j * m + j] += 1.0;
                self.u[j] = i - g * self.vs[j] + d * self.v0[j];
            }
            if !dense_solve(m, &mut self.jac, &mut self.u) {
                return Err((worst.0, it, f64::NAN));
            }
            let mut conv = true;
            let mut floor = true;
            let prev = worst.1;
            worst = (0, 0.0);
            for j in 0..m {
                let mut v = self.v0[j];
                for k in 0..m {
                    v += self.w[j * m + k] * self.u[k];
                }
                self.vn[j] = v;
                if matches!(self.dev.law[j], Law::Behav { .. }) {
                    let (d0, d1) = (self.ddt_off[j], self.ddt_off[j + 1]);
                    let mut io = DdtIo {
                        prev: &dd_prev[d0..d1],
                        arg: &mut dd_out[d0..d1],
                        inv_h,
                    };
                    let (dv, ok, ok_floor) =
                        (self.behav_update(j, t, &mut io)).map_err(|(j, _, d)| (j, it, d))?;
                    if dv > worst.1 {
                        worst = (j, dv);
                    }
                    conv &= ok;
                    floor &= ok_floor;
                    self.vs[j] = v;
                    continue;
                }
                let vs = self.vs[j];
                let dv = (v - vs).abs();
                if !dv.is_finite() {
                    return Err((j, it, dv));
                }
                if dv > worst.1 {
                    worst = (j, dv);
                }
                let ok_v = dv <= RELTOL * v.abs().max(vs.abs()) + VNTOL;
                // the current of the linearised device against the law at the new iterate
                let ihat = self.is[j] + self.gs[j] * (v - vs);
                self.ih[j] = ihat;
                let (inew, _) = if Q {
                    let c = (self.alpha, self.qp[j], self.qi[j]);
                    self.dev.eval_charged(j, v, c)
                } else {
                    self.dev.law[j].eval(v)
                };
                let ok_i = (inew - ihat).abs() <= RELTOL * inew.abs().max(ihat.abs()) + ABSTOL;
                let (vl, limited) = self.dev.law[j].limit(v, vs);
                conv &= ok_v && ok_i && !limited;
                let ok_floor = dv <= FLOOR_RELTOL * v.abs().max(vs.abs()) + FLOOR_VNTOL;
                floor &= ok_floor && ok_i && !limited;
                self.vs[j] = vl;
            }
            // at the rounding floor of an ill-conditioned port system (e.g. an island behind
            // reverse-biased junctions only): no progress, but within SPICE's own tolerances
            conv |= floor && it >= 3 && worst.1 >= 0.5 * prev;
            if conv {
                // KCL-consistent: the linearised device at the solution
                v_out.copy_from_slice(&self.vn);
                i_out.copy_from_slice(&self.ih);
                for k in 0..m {
                    let uk = self.u[k];
                    let z = &self.z[k * ntot..(k + 1) * ntot];
                    for (xi, zi) in x.iter_mut().zip(z) {
                        *xi += zi * uk;
                    }
                }
                return Ok(it);
            }
        }
        Err((worst.0, MAX_ITER, worst.1))
    }

    /// The update of behavioural source `j` after a port solve: its sensed voltages at the new
    /// iterate (a step whose expression is not finite there is halved, up to 60 times, and the
    /// iteration goes on), its linearised current; returns the largest sensed-voltage change and
    /// whether it converged at the tight and at the floor tolerances; `Err` when no finite
    /// point is found. `dd`: the source's `ddt()` state (its arguments at the new iterate out).
    fn behav_update(
        &mut self,
        j: usize,
        t: f64,
        dd: &mut DdtIo,
    ) -> Result<(f64, bool, bool), (usize, u32, f64)> {
        let m = self.dev.len();
        let Law::Behav { expr, .. } = &self.dev.law[j] else {
            return Ok((0.0, true, true));
        };
        let (l0, l1) = (self.soff[j], self.soff[j + 1]);
        let n = 1 + l1 - l0;
        let (mut dmax, mut ok_v, mut ok_f) = (0.0f64, true, true);
        let mut ihat = self.is[j];
        for l in l0..l1 {
            let mut y = self.y0[l];
            for k in 0..m {
                y += self.s[l * m + k] * self.u[k];
            }
            self.yn[l] = y;
            let (ys, dy) = (self.ys[l], (y - self.ys[l]).abs());
            if !dy.is_finite() {
                return Err((j, 0, dy));
            }
            dmax = dmax.max(dy);
            ok_v &= dy <= RELTOL * y.abs().max(ys.abs()) + VNTOL;
            ok_f &= dy <= FLOOR_RELTOL * y.abs().max(ys.abs()) + FLOOR_VNTOL;
            ihat += self.jy[l] * (y - ys);
        }
        self.ih[j] = ihat;
        self.xin[0] = t;
        self.xin[1..n].copy_from_slice(&self.yn[l0..l1]);
        let (xs, g) = (&self.xin[..n], &mut self.grad[..n]);
        let mut inew = expr.eval_grad_ddt(xs, &mut self.stack, g, dd);
        let mut halved = 0;
        while !inew.is_finite() && halved < 60 {
            for l in l0..l1 {
                self.yn[l] = 0.5 * (self.yn[l] + self.ys[l]);
            }
            self.xin[1..n].copy_from_slice(&self.yn[l0..l1]);
            let (xs, g) = (&self.xin[..n], &mut self.grad[..n]);
            inew = expr.eval_grad_ddt(xs, &mut self.stack, g, dd);
            halved += 1;
        }
        if !inew.is_finite() {
            return Err((j, 0, dmax));
        }
        let ok_i = (inew - ihat).abs() <= RELTOL * inew.abs().max(ihat.abs()) + ABSTOL;
        self.ys[l0..l1].copy_from_slice(&self.yn[l0..l1]);
        let limited = halved > 0;
        Ok((dmax, ok_v && ok_i && !limited, ok_f && ok_i && !limited))
    }
}

impl Newton {
    /// Whether device `j` is a behavioural source without `ddt()` (its value a function of the
    /// time and its sensed voltages alone).
    pub(crate) fn is_algebraic_behav(&self, j: usize) -> bool {
        matches!(self.dev.law[j], Law::Behav { .. }) && self.ddt_off[j] == self.ddt_off[j + 1]
    }

    /// The value of algebraic behavioural source `j` (see [`Newton::is_algebraic_behav`]) at time
    /// `t` with the MNA values `node(i)`. Allocates nothing.
    pub(crate) fn behav_at(&mut self, j: usize, t: f64, node: impl Fn(usize) -> f64) -> f64 {
        let Law::Behav { expr, sense } = &self.dev.law[j] else {
            return f64::NAN;
        };
        let n = 1 + sense.len();
        self.xin[0] = t;
        for (l, &(p, q)) in sense.iter().enumerate() {
            self.xin[1 + l] = node(p as usize) - node(q as usize);
        }
        let (xs, g) = (&self.xin[..n], &mut self.grad[..n]);
        expr.eval_grad(xs, &mut self.stack, g)
    }
}

impl Newton {
    /// The `ddt()` arguments of every behavioural source at the MNA values `x` (time 0) into
    /// `out` (the state's `dd_x`).
    pub(crate) fn ddt_args(&mut self, x: &[f64], out: &mut [f64]) {
        for j in 0..self.dev.len() {
            let (d0, d1) = (self.ddt_off[j], self.ddt_off[j + 1]);
            let Law::Behav { expr, .. } = &self.dev.law[j] else {
                continue;
            };
            if d0 == d1 {
                continue;
            }
            let (l0, l1) = (self.soff[j], self.soff[j + 1]);
            let n = 1 + l1 - l0;
            self.xin[0] = 0.0;
            for (l, &(p, q)) in self.sab[l0..l1].iter().enumerate() {
                self.xin[1 + l] = x[p as usize] - x[q as usize];
            }
            let mut io = DdtIo {
                prev: &[],
                arg: &mut out[d0..d1],
                inv_h: 0.0,
            };
            let (xs, g) = (&self.xin[..n], &mut self.grad[..n]);
            expr.eval_grad_ddt(xs, &mut self.stack, g, &mut io);
        }
    }
}

impl Engine {
    /// The Newton iteration of the present solve (`next.x` holds the linear solution): devices'
    /// voltages, currents and absorbed energies into `next`; a failure is recorded in
    /// `nl.failed` (the step loop reports it).
    pub(super) fn newton(&mut self, t_cur: f64, t_to: f64, method: Method) {
        let f = &self.fact.cache.factors[self.fact.active];
        let key = &self.fact.active_key;
        self.nl
            .refresh(f, key, (self.nu, &self.supernodes), &mut self.ysc);
        if t_cur == 0.0 && self.step == 0 && !self.cur.dd_x.is_empty() {
            // the `ddt()` arguments at the start (whatever set the state at t = 0)
            self.nl.ddt_args(&self.cur.x, &mut self.cur.dd_x);
        }
        let next = &mut self.next;
        let h = t_to - t_cur;
        let inv_h = if h > 0.0 { 1.0 / h } else { 0.0 };
        let guess = (&self.cur.nl_v[..], &self.cur.nl_i[..]);
        let out = (&mut next.nl_v[..], &mut next.nl_i[..]);
        let dd = (&self.cur.dd_x[..], &mut next.dd_x[..], inv_h);
        let r = if self.cur.nl_q.is_empty() {
            self.nl.iterate::<false>(&mut next.x, t_to, guess, out, dd)
        } else {
            // the charges' companion: the trapezoidal rule over the step, backward Euler over
            // half a step (the capacitors' rules, `elements/capacitor.rs`): the same 2 / dt
            let nl = &mut self.nl;
            nl.alpha = 2.0 / self.dt;
            nl.qp.copy_from_slice(&self.cur.nl_q);
            if method == Method::Trap {
                nl.qi.copy_from_slice(&self.cur.nl_iq);
            } else {
                nl.qi.fill(0.0);
            }
            let r = nl.iterate::<true>(&mut next.x, t_to, guess, out, dd);
            for j in 0..nl.qp.len() {
                let q = nl.dev.charge_at(j, next.nl_v[j]);
                next.nl_q[j] = q;
                next.nl_iq[j] = nl.alpha * (q - nl.qp[j]) - nl.qi[j];
            }
            r
        };
        match r {
            Ok(it) => {
                self.stats.newton_iterations += it as u64;
                self.stats.max_newton_iterations = self.stats.max_newton_iterations.max(it);
                let cur = &self.cur;
                for j in 0..next.nl_e.len() {
                    let p = cur.nl_v[j] * cur.nl_i[j] + next.nl_v[j] * next.nl_i[j];
                    next.nl_e[j] = cur.nl_e[j] + 0.5 * h * p;
                }
            }
            Err(e) => {
                if self.nl.failed.is_none() {
                    self.nl.failed = Some(e);
                }
            }
        }
    }

    /// The error of a failed Newton iteration at `t`.
    pub(super) fn newton_error(
        &self,
        t: f64,
        (dev, iterations, dv): (usize, u32, f64),
    ) -> SimError {
        SimError::NoConvergence {
            t,
            element: self.elem_names[self.nl.dev.owner[dev] as usize].clone(),
            iterations,
            dv,
        }
    }
}
