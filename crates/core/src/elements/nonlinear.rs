//! The nonlinear two-terminal devices (SPICE junction diodes, surge arresters): their laws
//! `i(v)` with the derivative, the voltage limiting of one Newton update (SPICE's `pnjlim` for
//! junctions, the same rule on `log |v|` for arresters), a junction's charge (depletion and
//! diffusion, [`Charge`]), and their compile (a constant
//! conductance `g0` in the matrix, the rest of the current compensated by the Newton iteration of
//! `sim/newton.rs`). No I/O; knows no other family.

use crate::sim::compile::stamps::Stamper;
use crate::{ArresterLaw, NlDevice, SpiceDiode};

/// SPICE's `gmin` across every junction, S.
pub(crate) const GMIN: f64 = 1e-12;

/// The constant conductance a junction puts into the matrix (its current beyond it is compensated;
/// the choice affects only the conditioning), S.
const G0_JUNCTION: f64 = 1e-3;

/// One device's law with its precomputed constants.
#[derive(Debug, Clone)]
pub(crate) enum Law {
    /// A SPICE junction (ngspice `dioload.c` at the device's temperature).
    Junction {
        /// Saturation current, A.
        is: f64,
        /// `N Vt`, V.
        vte: f64,
        /// `NBV Vt`, V.
        vtebrk: f64,
        /// The breakdown voltage matched to `IBV` (ngspice `DIOtBrkdwnV`), V; infinite without `BV`.
        tbv: f64,
        /// `Vcrit = N Vt ln(N Vt / (sqrt 2 Is))`, V.
        vcrit: f64,
        /// The sidewall current with its own emission coefficient: `(ISW, NS Vt)`.
        sw: Option<(f64, f64)>,
        /// The knees and the recombination current (`None` without `IKF`, `IKR` and `ISR`).
        hi: Option<Box<HighLevel>>,
    },
    /// `i = iref sgn(v) |v / vref|^alpha`.
    Power {
        /// Reference voltage, V.
        vref: f64,
        /// Reference current, A.
        iref: f64,
        /// Exponent.
        alpha: f64,
    },
    /// Log-log interpolated V-I points (`ln v`, `ln i`, the slope of the segment from each point;
    /// the last slope continues, the first continues down to 0).
    Table {
        /// `ln v` of the points.
        lv: Vec<f64>,
        /// `ln i` of the points.
        li: Vec<f64>,
        /// The segments' slopes `d ln i / d ln v` (one fewer than the points).
        s: Vec<f64>,
    },
    /// A behavioural current source: its expression over `time` and the voltages `x[p] - x[q]`
    /// of `sense` (MNA indices, filled by [`Nonlinear::compile`]); solved by the multi-port rows
    /// of the Newton iteration, not by [`Law::eval`] of its own voltage.
    Behav {
        /// The expression (input 0 the time, input `k` the sensed voltage `k - 1`).
        expr: crate::behav::Expr,
        /// The sensed MNA index pairs.
        sense: Vec<(u32, u32)>,
    },
}

/// ngspice's breakdown voltage matched to `ibv` at `bv` (`diotemp.c`, `CKTreltol` 1e-3).
fn matched_breakdown(d: &SpiceDiode, bv: f64) -> f64 {
    let vt = d.vt;
    let nbv = d.nbv;
    let cbv = d.ibv;
    if cbv < d.is * bv / vt {
        // ngspice raises the breakdown current to `is bv / vt` and keeps `bv`
        return bv;
    }
    let tol = 1e-3 * cbv;
    let mut xbv = bv - nbv * vt * (1.0 + cbv / d.is).ln();
    for _ in 0..25 {
        xbv = bv - nbv * vt * (cbv / d.is + 1.0 - xbv / vt).ln();
        let xcbv = d.is * (((bv - xbv) / (nbv * vt)).exp() - 1.0 + xbv / vt);
        if (xcbv - cbv).abs() <= tol {
            break;
        }
    }
    xbv
}

/// A junction's knees and recombination current (ngspice 39's `dioload.c`), beside the basic law.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct HighLevel {
    /// `IKF` (times the area), A.
    ikf: Option<f64>,
    /// `IKR` (times the area), A.
    ikr: Option<f64>,
    /// The recombination current: `ISR` (times the area, at the temperature, A), `NR Vt` (V), `VJ`
    /// (V) and `M` (at the temperature).
    rec: Option<[f64; 4]>,
}

impl HighLevel {
    /// Those of `d`; `None` when it has none.
    fn new(d: &SpiceDiode) -> Option<Box<HighLevel>> {
        let rec = (d.isr != 0.0).then_some([d.isr, d.nr * d.vt, d.vj, d.m]);
        if d.ikf.is_none() && d.ikr.is_none() && rec.is_none() {
            return None;
        }
        Some(Box::new(HighLevel {
            ikf: d.ikf,
            ikr: d.ikr,
            rec,
        }))
    }

    /// The recombination current (A) and its derivative (S) at `v`:
    /// `ISR (exp(v/(NR Vt)) - 1) g(v)` with the generation factor `g = ((1 - v/VJ)^2 + 0.005)^(M/2)`
    /// (ngspice's `gen_fac`). The derivative is the exact one: ngspice 39's `gdb_rec` multiplies
    /// the factor's derivative by the current already times the factor and leaves out its `1/VJ`,
    /// which changes its Jacobian only, not the converged current.
    #[inline]
    fn recombination(&self, v: f64) -> (f64, f64) {
        let Some([isr, vtr, vj, m]) = self.rec else {
            return (0.0, 0.0);
        };
        let e = (v / vtr).exp();
        let u = 1.0 - v / vj;
        let t1 = u * u + 0.005;
        let gen = t1.powf(m / 2.0);
        let dgen = -m / vj * u * t1.powf(m / 2.0 - 1.0);
        let c = isr * (e - 1.0);
        (c * gen, isr * e / vtr * gen + c * dgen)
    }

    /// The knee of the total current `cd` (conductance `gd`) at a forward (`v >= -3 N Vt`) or
    /// reverse voltage: `cd / (1 + sqrt(cd / IKF))` for `cd > 1e-18 A`, `cd / (1 + sqrt(-cd / IKR))`
    /// for `cd < -1e-18 A`, with their exact derivatives (ngspice's).
    #[inline]
    fn knee(&self, forward: bool, cd: f64, gd: f64) -> (f64, f64) {
        match (forward, self.ikf, self.ikr) {
            (true, Some(ik), _) if cd > 1e-18 => {
                let s = (cd / ik).sqrt();
                let g = ((1.0 + s) * gd - cd * gd / (2.0 * s * ik)) / (1.0 + 2.0 * s + cd / ik);
                (cd / (1.0 + s), g)
            }
            (false, _, Some(ik)) if cd < -1e-18 => {
                let s = (cd / -ik).sqrt();
                let g = ((1.0 + s) * gd + cd * gd / (2.0 * s * ik)) / (1.0 + 2.0 * s - cd / ik);
                (cd / (1.0 + s), g)
            }
            _ => (cd, gd),
        }
    }
}

/// The junction current (A, without `gmin`) and its derivative (S) at `v` (ngspice's `cdb`, `gdb`):
/// `(is, vte, vtebrk, tbv)` as in [`Law::Junction`].
#[inline(always)]
fn junction(v: f64, (is, vte, vtebrk, tbv): (f64, f64, f64, f64)) -> (f64, f64) {
    if v >= -3.0 * vte {
        let e = (v / vte).exp();
        (is * (e - 1.0), is * e / vte)
    } else if v >= -tbv {
        let a = 3.0 * vte / (v * std::f64::consts::E);
        let a = a * a * a;
        (-is * (1.0 + a), is * 3.0 * a / v)
    } else {
        let e = (-(tbv + v) / vtebrk).exp();
        (-is * e, is * e / vtebrk)
    }
}

/// The charge of a SPICE junction (ngspice `dioload.c`, `diotemp.c`, its parameters at the device's temperature):
/// the depletion charge of `CJO`, `VJ`, `M`, continued above `FC VJ` by its linear capacitance
/// extension, plus `TT` times the junction current.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Charge {
    /// `CJO` (times the area), F.
    cz: f64,
    /// `VJ`, V.
    vj: f64,
    /// `M`.
    m: f64,
    /// `TT`, s.
    tt: f64,
    /// `FC VJ` (ngspice `DIOtDepCap`), V.
    dep: f64,
    /// `VJ (1 - (1 - FC)^(1 - M)) / (1 - M)` (`DIOtF1`), V.
    f1: f64,
    /// `(1 - FC)^(1 + M)` (`DIOtF2`).
    f2: f64,
    /// `1 - FC (1 + M)` (`DIOtF3`).
    f3: f64,
    /// The sidewall's depletion charge: `CJSW` (times `PJ`), `PHP`, `MJSW`, `FCS PHP`
    /// (`DIOtDepSWCap`), `(1 - FCS)^(1 + MJSW)` (`DIOtF2SW`), `1 - FCS (1 + MJSW)` (`DIOtF3SW`).
    sw: Option<[f64; 6]>,
}

impl Charge {
    /// The charge of diode `d`; `None` without `CJO` and `TT`.
    pub(crate) fn new(d: &SpiceDiode) -> Option<Charge> {
        if !d.has_charge() {
            return None;
        }
        let xfc = (1.0 - d.fc).ln();
        Some(Charge {
            cz: d.cjo,
            vj: d.vj,
            m: d.m,
            tt: d.tt,
            dep: d.fc * d.vj,
            f1: d.vj * (1.0 - ((1.0 - d.m) * xfc).exp()) / (1.0 - d.m),
            f2: ((1.0 + d.m) * xfc).exp(),
            f3: 1.0 - d.fc * (1.0 + d.m),
            sw: d.sw.filter(|s| s.cj != 0.0).map(|s| {
                let xfcs = (1.0 - s.fc).ln();
                [
                    s.cj,
                    s.vj,
                    s.m,
                    s.fc * s.vj,
                    ((1.0 + s.m) * xfcs).exp(),
                    1.0 - s.fc * (1.0 + s.m),
                ]
            }),
        })
    }

    /// The small-signal capacitance of diode `d` at zero voltage (`CJO + TT gd(0)`, `gd(0)` the
    /// junction's conductance without `gmin`: `IS / (N Vt)` for the bottom junction alone), F.
    pub(crate) fn zero_bias(d: &SpiceDiode) -> f64 {
        let gd = Law::new(&NlDevice::Junction(*d)).0.junction_dc(0.0).1;
        Charge::new(d).map_or(0.0, |c| c.eval(0.0, 0.0, gd).1)
    }

    /// The charge (C) and the capacitance `dq/dv` (F) at `v`, with the junction current `cdb` and
    /// its derivative `gdb` at `v` (without `gmin`).
    #[inline]
    pub(crate) fn eval(&self, v: f64, cdb: f64, gdb: f64) -> (f64, f64) {
        let (cz, vj, m) = (self.cz, self.vj, self.m);
        let (qd, cd) = if v < self.dep {
            let arg = 1.0 - v / vj;
            let sarg = (-m * arg.ln()).exp();
            (vj * cz * (1.0 - arg * sarg) / (1.0 - m), cz * sarg)
        } else {
            let czof2 = cz / self.f2;
            let dep = self.dep;
            let q = cz * self.f1
                + czof2 * (self.f3 * (v - dep) + (m / (vj + vj)) * (v * v - dep * dep));
            (q, czof2 * (self.f3 + m * v / vj))
        };
        let Some([cz, vj, m, dep, f2, f3]) = self.sw else {
            return (self.tt * cdb + qd, self.tt * gdb + cd);
        };
        // ngspice 39's sidewall charge: its linear extension starts from the bottom's `F1`
        let (qs, cs) = if v < dep {
            let arg = 1.0 - v / vj;
            let sarg = (-m * arg.ln()).exp();
            (vj * cz * (1.0 - arg * sarg) / (1.0 - m), cz * sarg)
        } else {
            let czof2 = cz / f2;
            let q = cz * self.f1 + czof2 * (f3 * (v - dep) + (m / (vj + vj)) * (v * v - dep * dep));
            (q, czof2 * (f3 + m * v / vj))
        };
        (self.tt * cdb + qd + qs, self.tt * gdb + cd + cs)
    }
}

/// SPICE's `pnjlim`: limit the new junction voltage `vnew` against the previous `vold`
/// (`vt` the emission voltage, `vcrit` the critical voltage); returns it and whether it was limited.
pub(crate) fn pnjlim(vnew: f64, vold: f64, vt: f64, vcrit: f64) -> (f64, bool) {
    if vnew > vcrit && (vnew - vold).abs() > vt + vt {
        if vold > 0.0 {
            let arg = 1.0 + (vnew - vold) / vt;
            if arg > 0.0 {
                (vold + vt * arg.ln(), true)
            } else {
                (vcrit, true)
            }
        } else {
            (vt * (vnew / vt).ln(), true)
        }
    } else if vnew < 0.0 {
        let arg = if vold > 0.0 {
            -vold - 1.0
        } else {
            2.0 * vold - 1.0
        };
        if vnew < arg {
            (arg, true)
        } else {
            (vnew, false)
        }
    } else {
        (vnew, false)
    }
}

impl Law {
    /// The law of device `dev`, and its matrix conductance `g0`.
    pub(crate) fn new(dev: &NlDevice) -> (Law, f64) {
        match dev {
            NlDevice::Junction(d) => {
                let vte = d.n * d.vt;
                let tbv = d.bv.map_or(f64::INFINITY, |bv| matched_breakdown(d, bv));
                let vcrit = vte * (vte / (std::f64::consts::SQRT_2 * d.is)).ln();
                // ngspice: a sidewall current without NS joins the bottom's saturation current
                // (after Vcrit and the breakdown match, which are the bottom's)
                let (is, sw) = match d.sw {
                    Some(s) if s.is != 0.0 => match s.ns {
                        Some(ns) => (d.is, Some((s.is, ns * d.vt))),
                        None => (d.is + s.is, None),
                    },
                    _ => (d.is, None),
                };
                let law = Law::Junction {
                    is,
                    vte,
                    vtebrk: d.nbv * d.vt,
                    tbv,
                    vcrit,
                    sw,
                    hi: HighLevel::new(d),
                };
                (law, G0_JUNCTION)
            }
            NlDevice::Arrester(ArresterLaw::Power { vref, iref, alpha }) => (
                Law::Power {
                    vref: *vref,
                    iref: *iref,
                    alpha: *alpha,
                },
                iref / vref,
            ),
            NlDevice::Arrester(ArresterLaw::Table(pts)) => {
                let lv: Vec<f64> = pts.iter().map(|p| p.0.ln()).collect();
                let li: Vec<f64> = pts.iter().map(|p| p.1.ln()).collect();
                let s = (1..pts.len())
                    .map(|k| (li[k] - li[k - 1]) / (lv[k] - lv[k - 1]))
                    .collect();
                let g0 = pts[0].1 / pts[0].0;
                (Law::Table { lv, li, s }, g0)
            }
            // no conductance: its current does not follow its own voltage
            NlDevice::Behavioural(b) => (
                Law::Behav {
                    expr: b.expr.clone(),
                    sense: Vec::new(),
                },
                0.0,
            ),
        }
    }

    /// The current (a -> b, A) and its derivative (S) at voltage `v`.
    #[inline]
    pub(crate) fn eval(&self, v: f64) -> (f64, f64) {
        match self {
            Law::Junction { .. } => {
                let (cd, gd) = self.junction_dc(v);
                (cd + GMIN * v, gd + GMIN)
            }
            Law::Power { vref, iref, alpha } => {
                let r = v.abs() / vref;
                if r == 0.0 {
                    return (0.0, if *alpha <= 1.0 { iref / vref } else { 0.0 });
                }
                let p = r.powf(alpha - 1.0);
                (iref * r * p * v.signum(), iref * alpha * p / vref)
            }
            Law::Table { lv, li, s } => {
                let av = v.abs();
                if av == 0.0 {
                    return (
                        0.0,
                        if s[0] <= 1.0 {
                            li[0].exp() / lv[0].exp()
                        } else {
                            0.0
                        },
                    );
                }
                let w = av.ln();
                // the segment: the last point at or below w (the first below the table)
                let k = lv[1..lv.len() - 1].iter().take_while(|&&x| x <= w).count();
                let sk = s[k];
                let i = (li[k] + sk * (w - lv[k])).exp();
                (i * v.signum(), sk * i / av)
            }
            // not a function of its own voltage (the Newton rows evaluate the expression)
            Law::Behav { .. } => (0.0, 0.0),
        }
    }

    /// A junction's current without `gmin` (A) and its derivative (S) at `v`; `(0, 0)` for the
    /// other laws.
    #[inline]
    fn junction_dc(&self, v: f64) -> (f64, f64) {
        match self {
            Law::Junction {
                is,
                vte,
                vtebrk,
                tbv,
                sw,
                hi,
                ..
            } => {
                let (mut cd, mut gd) = junction(v, (*is, *vte, *vtebrk, *tbv));
                let forward = v >= -3.0 * vte;
                if let Some(h) = hi {
                    if forward {
                        let (c, g) = h.recombination(v);
                        (cd, gd) = (cd + c, gd + g);
                    }
                }
                if let Some((isw, vtesw)) = sw {
                    let (c, g) = junction(v, (*isw, *vtesw, *vtebrk, *tbv));
                    (cd, gd) = (cd + c, gd + g);
                }
                match hi {
                    None => (cd, gd),
                    Some(h) => h.knee(forward, cd, gd),
                }
            }
            _ => (0.0, 0.0),
        }
    }

    /// The limited update from `vold` to `vnew`, and whether it was limited.
    #[inline]
    pub(crate) fn limit(&self, vnew: f64, vold: f64) -> (f64, bool) {
        match self {
            Law::Junction {
                vte,
                vtebrk,
                tbv,
                vcrit,
                ..
            } => {
                if tbv.is_finite() && vnew < (-tbv + 10.0 * vtebrk).min(0.0) {
                    let (t, lim) = pnjlim(-(vnew + tbv), -(vold + tbv), *vtebrk, *vcrit);
                    (-(t + tbv), lim)
                } else {
                    pnjlim(vnew, vold, *vte, *vcrit)
                }
            }
            Law::Power { vref, alpha, .. } => log_limit(vnew, vold, *vref, *alpha),
            Law::Table { lv, s, .. } => {
                let smax = s.iter().fold(1.0f64, |m, &x| m.max(x));
                log_limit(vnew, vold, lv[0].exp(), smax)
            }
            Law::Behav { .. } => (vnew, false),
        }
    }
}

/// `pnjlim` on `ln |v|` for a law `i ~ |v|^alpha` (a growth of `ln i` by at most about
/// `ln(1 + alpha d)` for a step `d` of `ln |v|` beyond `2 / alpha`), from a knee `vk` up; a change
/// of sign beyond the knee stops at the knee.
fn log_limit(vnew: f64, vold: f64, vk: f64, alpha: f64) -> (f64, bool) {
    let (an, ao) = (vnew.abs(), vold.abs());
    if an <= vk || an <= ao {
        return (vnew, false);
    }
    if vnew * vold <= 0.0 {
        return (vk * vnew.signum(), true);
    }
    let d = an.ln() - ao.max(vk).ln();
    if d <= 2.0 / alpha {
        return (vnew, false);
    }
    let w = ao.max(vk).ln() + (1.0 + alpha * d).ln() / alpha;
    (w.exp() * vnew.signum(), true)
}

/// The nonlinear devices, struct-of-arrays.
#[derive(Debug, Clone, Default)]
pub(crate) struct Nonlinear {
    /// Terminal a (MNA index).
    pub a: Vec<u32>,
    /// Terminal b (MNA index).
    pub b: Vec<u32>,
    /// The conductance each puts into the matrix, S.
    pub g0: Vec<f64>,
    /// The laws.
    pub law: Vec<Law>,
    /// The circuit element of each device.
    pub owner: Vec<u32>,
    /// The charge of each device (a SPICE junction with `CJO` or `TT`).
    pub q: Vec<Option<Charge>>,
}

impl Nonlinear {
    /// Number of `ddt()` occurrences over the behavioural sources (in device order).
    pub(crate) fn ddts(&self) -> usize {
        self.law
            .iter()
            .map(|l| match l {
                Law::Behav { expr, .. } => expr.ddts(),
                _ => 0,
            })
            .sum()
    }

    /// Whether some device stores charge.
    pub(crate) fn has_charge(&self) -> bool {
        self.q.iter().any(Option::is_some)
    }

    /// Device `k`'s charge at its voltage `v`, C (0 without one).
    pub(crate) fn charge_at(&self, k: usize, v: f64) -> f64 {
        match &self.q[k] {
            Some(c) => {
                let (cd, gd) = self.law[k].junction_dc(v);
                c.eval(v, cd, gd).0
            }
            None => 0.0,
        }
    }

    /// Device `k`'s current (A) and conductance (S) at `v` with its charge's companion (SPICE's
    /// `NIintegrate`): `alpha (q(v) - qp) - qi` and `alpha dq/dv` added to the junction's
    /// (`alpha` 2/h, `qp` the charge at the solve's start, `qi` the trapezoidal rule's previous
    /// charge current or 0 for backward Euler); the law alone without a charge.
    #[inline]
    pub(crate) fn eval_charged(
        &self,
        k: usize,
        v: f64,
        (alpha, qp, qi): (f64, f64, f64),
    ) -> (f64, f64) {
        match &self.q[k] {
            Some(c) => {
                let (cd, gd) = self.law[k].junction_dc(v);
                let (q, cq) = c.eval(v, cd, gd);
                (
                    cd + GMIN * v + (alpha * (q - qp) - qi),
                    gd + GMIN + alpha * cq,
                )
            }
            None => self.law[k].eval(v),
        }
    }

    /// Number of devices.
    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.a.len()
    }

    /// No devices.
    #[inline]
    pub(crate) fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// Device `k`'s current (a -> b, A) at its voltage `v` (V) and the MNA values `x` at t = 0
    /// (a behavioural source's sensed voltages).
    pub(crate) fn current_at(&self, k: usize, v: f64, x: &[f64]) -> f64 {
        match &self.law[k] {
            Law::Behav { expr, sense } => {
                let mut xin = vec![0.0; 1 + sense.len()];
                for (l, &(p, q)) in sense.iter().enumerate() {
                    xin[1 + l] = x[p as usize] - x[q as usize];
                }
                expr.eval(&xin)
            }
            law => law.eval(v).0,
        }
    }

    /// Compile device `dev` of element `ei` between `a` and `b`: its constant conductance and
    /// topology edge; returns its index.
    pub(crate) fn compile(
        &mut self,
        st: &mut Stamper,
        ei: usize,
        (a, b): (u32, u32),
        dev: &NlDevice,
        map: &dyn Fn(crate::NodeId) -> u32,
    ) -> u32 {
        let (mut law, g0) = Law::new(dev);
        if let (Law::Behav { sense, .. }, NlDevice::Behavioural(b)) = (&mut law, dev) {
            *sense = b.sense.iter().map(|&(p, q)| (map(p), map(q))).collect();
        } else {
            st.conductance(a, b, g0);
            st.edges.push((a, b));
        }
        let k = self.a.len() as u32;
        self.a.push(a);
        self.b.push(b);
        self.g0.push(g0);
        self.law.push(law);
        self.owner.push(ei as u32);
        self.q.push(match dev {
            NlDevice::Junction(d) => Charge::new(d),
            _ => None,
        });
        k
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::VT_27C;

    /// The 1N4148 model's charge (`CJO` 4 pF, `M` 0.4, `TT` 20 ns, `VJ` 1 V, `FC` 0.5).
    fn d1n4148() -> (Law, Charge) {
        let d = SpiceDiode {
            is: 2.52e-9,
            n: 1.752,
            cjo: 4e-12,
            m: 0.4,
            tt: 20e-9,
            ..Default::default()
        };
        (Law::new(&NlDevice::Junction(d)).0, Charge::new(&d).unwrap())
    }

    fn q_c(law: &Law, c: &Charge, v: f64) -> (f64, f64) {
        let (cd, gd) = law.junction_dc(v);
        c.eval(v, cd, gd)
    }

    #[test]
    fn the_charge_is_zero_at_zero_continuous_at_fc_vj_and_its_derivative_is_the_capacitance() {
        let (law, c) = d1n4148();
        let (q0, c0) = q_c(&law, &c, 0.0);
        let want = 4e-12 + 20e-9 * 2.52e-9 / (1.752 * VT_27C);
        assert!(q0 == 0.0 && (c0 - want).abs() <= 1e-12 * want, "{q0} {c0}");
        // the linear extension joins at FC VJ = 0.5 V: charge and capacitance continuous
        let (below, above) = (q_c(&law, &c, 0.5 - 1e-12), q_c(&law, &c, 0.5));
        assert!(
            (below.0 - above.0).abs() <= 1e-9 * above.0.abs(),
            "{below:?} {above:?}"
        );
        assert!(
            (below.1 - above.1).abs() <= 1e-6 * above.1,
            "{below:?} {above:?}"
        );
        // dq/dv by central differences in reverse bias, below and above FC VJ, forward
        for v in [-20.0, -1.0, -0.01, 0.3, 0.49, 0.51, 0.6, 0.75] {
            let h = 1e-6;
            let fd = (q_c(&law, &c, v + h).0 - q_c(&law, &c, v - h).0) / (2.0 * h);
            let cap = q_c(&law, &c, v).1;
            assert!((fd - cap).abs() <= 1e-5 * cap, "v {v}: {fd} vs {cap}");
        }
        // the depletion capacitance CJO (1 - v/VJ)^-M in reverse bias (the diffusion part ~0)
        let cap = q_c(&law, &c, -3.0).1;
        assert!((cap - 4e-12 * 4f64.powf(-0.4)).abs() <= 1e-6 * cap, "{cap}");
        // no charge without CJO and TT
        assert!(Charge::new(&SpiceDiode::default()).is_none());
    }

    #[test]
    fn the_sidewall_adds_its_current_and_its_depletion_charge() {
        let sw = crate::Sidewall {
            is: 3e-14,
            ns: Some(1.3),
            cj: 2e-12,
            vj: 0.9,
            m: 0.25,
            fc: 0.95,
        };
        let d = SpiceDiode {
            cjo: 1e-12,
            sw: Some(sw),
            ..Default::default()
        };
        let law = Law::new(&NlDevice::Junction(d)).0;
        let c = Charge::new(&d).unwrap();
        let vt = VT_27C;
        for v in [-2.0, -0.05, 0.3, 0.6] {
            let (cd, _) = law.junction_dc(v);
            let want = 1e-14 * ((v / vt).exp() - 1.0) + 3e-14 * ((v / (1.3 * vt)).exp() - 1.0);
            // above -3 N Vt the exponential (below it ngspice's cubic reverse law)
            if v > -3.0 * vt {
                assert!((cd - want).abs() <= 1e-12 * want.abs(), "{v}: {cd} {want}");
            }
            // dq/dv by central differences is the capacitance; at -2 V CJSW (1 + 2/0.9)^-0.25
            let h = 1e-6;
            let q = |v: f64| {
                let (cd, gd) = law.junction_dc(v);
                c.eval(v, cd, gd)
            };
            let fd = (q(v + h).0 - q(v - h).0) / (2.0 * h);
            assert!((fd - q(v).1).abs() <= 1e-5 * q(v).1, "{v}: {fd} {}", q(v).1);
        }
        let (cd, gd) = law.junction_dc(-2.0);
        let cap = c.eval(-2.0, cd, gd).1;
        let want = 1e-12 * 3f64.powf(-0.5) + 2e-12 * (1.0f64 + 2.0 / 0.9).powf(-0.25);
        assert!((cap - want).abs() <= 1e-9 * want, "{cap} {want}");
        // without NS the sidewall's current joins IS
        let merged = SpiceDiode {
            sw: Some(crate::Sidewall { ns: None, ..sw }),
            ..d
        };
        let (cd, _) = Law::new(&NlDevice::Junction(merged)).0.junction_dc(0.5);
        let want = 4e-14 * ((0.5 / vt).exp() - 1.0);
        assert!((cd - want).abs() <= 1e-12 * want, "{cd} {want}");
    }

    /// A diode with both knees, recombination current and breakdown (and an own-`NS` sidewall).
    fn high_level() -> SpiceDiode {
        SpiceDiode {
            is: 1e-14,
            n: 1.05,
            bv: Some(12.0),
            ibv: 1e-4,
            ikf: Some(0.05),
            ikr: Some(2e-3),
            isr: 2e-10,
            nr: 2.1,
            vj: 0.75,
            m: 0.4,
            sw: Some(crate::Sidewall {
                is: 1e-15,
                ns: Some(1.2),
                cj: 0.0,
                vj: 1.0,
                m: 0.33,
                fc: 0.5,
            }),
            ..Default::default()
        }
    }

    #[test]
    fn the_knees_and_recombination_follow_ngspice_s_law_and_their_conductance_is_the_derivative() {
        let d = high_level();
        let law = Law::new(&NlDevice::Junction(d)).0;
        let vt = VT_27C;
        let vte = d.n * vt;
        // every region: breakdown (below -BV'), cubic reverse, -3 N Vt .. 0, low and high forward
        for v in [
            -14.0, -12.5, -11.0, -5.0, -0.2, -0.05, -0.01, 0.0, 0.1, 0.3, 0.55, 0.7, 0.8, 0.95, 1.2,
        ] {
            let (i, g) = law.eval(v);
            let h = 1e-7 * v.abs().max(1.0);
            let fd = (law.eval(v + h).0 - law.eval(v - h).0) / (2.0 * h);
            assert!(
                (fd - g).abs() <= 1e-6 * g.abs() + 1e-15,
                "v {v}: g {g} vs finite difference {fd}"
            );
            // the law written out from ngspice 39's dioload.c (forward region here)
            if v >= -3.0 * vte {
                let u = 1.0 - v / d.vj;
                let gen = (u * u + 0.005).powf(d.m / 2.0);
                let rec = d.isr * ((v / (d.nr * vt)).exp() - 1.0) * gen;
                let cd =
                    d.is * ((v / vte).exp() - 1.0) + rec + 1e-15 * ((v / (1.2 * vt)).exp() - 1.0);
                let want = if cd > 1e-18 {
                    cd / (1.0 + (cd / 0.05).sqrt())
                } else {
                    cd
                } + GMIN * v;
                assert!(
                    (i - want).abs() <= 1e-12 * want.abs() + 1e-30,
                    "v {v}: {i} {want}"
                );
            }
        }
        // far above IKF the current grows as sqrt(IKF IS) exp(v / (2 N Vt)): half the slope
        let (i1, i2) = (law.eval(1.1).0, law.eval(1.2).0);
        let slope = (i2 / i1).ln() / 0.1;
        assert!(
            (slope * 2.0 * vte - 1.0).abs() < 0.02,
            "d ln i / dv {slope}"
        );
        // low forward bias: the recombination current (NR 2.1) dominates IS's at 0.2 V
        let (i, _) = law.eval(0.2);
        let diff = 1e-14 * ((0.2 / vte).exp() - 1.0);
        assert!(i > 10.0 * diff, "{i} vs diffusion {diff}");
        // the reverse knee acts on breakdown too: at -14 V the breakdown current without it
        // (about 1e-4 exp(2 / (N Vt))) is cut to about -sqrt(IKR |i|)
        let plain = SpiceDiode { ikr: None, ..d };
        let (ib, _) = Law::new(&NlDevice::Junction(plain)).0.junction_dc(-14.0);
        let (ik, _) = law.junction_dc(-14.0);
        let want = ib / (1.0 + (ib / -2e-3).sqrt());
        assert!(
            ib < -1.0 && (ik - want).abs() <= 1e-12 * want.abs(),
            "{ib} {ik} {want}"
        );
        // the knees only: below 1e-18 A of forward current, and in -3 N Vt .. 0, nothing changes
        let bare = SpiceDiode {
            ikf: None,
            ikr: None,
            ..d
        };
        let bare = Law::new(&NlDevice::Junction(bare)).0;
        for v in [-0.05, -0.01, 1e-11] {
            assert_eq!(law.eval(v), bare.eval(v), "v {v}");
        }
    }

    #[test]
    fn the_diffusion_charge_holds_the_knee_limited_current() {
        let d = SpiceDiode {
            tt: 10e-9,
            ..high_level()
        };
        let law = Law::new(&NlDevice::Junction(d)).0;
        let c = Charge::new(&d).unwrap();
        for v in [0.6, 0.9] {
            let (cd, gd) = law.junction_dc(v);
            let (q, cq) = c.eval(v, cd, gd);
            assert!((q - 10e-9 * cd).abs() <= 1e-12 * q, "{q} {cd}");
            assert!((cq - 10e-9 * gd).abs() <= 1e-12 * cq, "{cq} {gd}");
        }
        // the zero-bias capacitance includes the recombination current's conductance at 0 V
        let g0 = law.junction_dc(0.0).1;
        assert!(g0 > 1.5 * d.is / (d.n * d.vt));
        assert!((Charge::zero_bias(&d) - 10e-9 * g0).abs() <= 1e-12 * 10e-9 * g0);
    }
}
