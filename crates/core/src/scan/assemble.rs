//! The complex nodal matrix of a circuit at one angular frequency: node voltages (ground
//! eliminated) and branch currents (voltage sources, E and H, inductors, coupled ports and the
//! transformers' series branches) as unknowns; every element stamped from its `ElementKind`,
//! independently of the time-domain compile.

use nalgebra::Complex;

use crate::{Circuit, Controlled, ElementKind, LineMode, NodeId};

type C = Complex<f64>;

/// The unknowns: nodes `1..node_count` at `0..n`, then each element's branch currents from
/// `first[e]`.
pub(super) struct Layout {
    /// First branch row of each element (meaningful for the elements with branches).
    first: Vec<usize>,
    /// Total unknowns.
    pub dim: usize,
}

/// How many branch-current unknowns element `k` adds.
fn branches(k: &ElementKind) -> usize {
    match k {
        ElementKind::Inductor { .. }
        | ElementKind::SaturableInductor { .. }
        | ElementKind::VoltageSource { .. } => 1,
        ElementKind::Controlled {
            by: Controlled::Vcvs { .. } | Controlled::Ccvs { .. },
            ..
        } => 1,
        ElementKind::Transformer { windings, .. } => 1 + windings.len(),
        ElementKind::CoupledRl { a, .. } => a.len(),
        _ => 0,
    }
}

impl Layout {
    pub(super) fn new(c: &Circuit) -> Layout {
        let n = c.node_count() - 1;
        let mut first = Vec::with_capacity(c.elements.len());
        let mut dim = n;
        for e in &c.elements {
            first.push(dim);
            dim += branches(&e.kind);
        }
        Layout { first, dim }
    }

    /// The first branch unknown of element `ei`.
    pub(super) fn first(&self, ei: usize) -> usize {
        self.first[ei]
    }

    /// The matrix row of node `x` (`None` for ground).
    pub(super) fn node(&self, x: NodeId) -> Option<usize> {
        x.index().checked_sub(1)
    }
}

/// The matrix being assembled: its entries `(row, column, value)` in stamping order (an entry
/// may repeat; the matrix entry is the sum, added in this order).
struct Stamp<'a> {
    t: &'a mut Vec<(u32, u32, C)>,
    lay: &'a Layout,
}

impl Stamp<'_> {
    fn add(&mut self, r: Option<usize>, c: Option<usize>, v: C) {
        if let (Some(r), Some(c)) = (r, c) {
            self.t.push((r as u32, c as u32, v));
        }
    }

    /// Add `v` at (r, c), both unknowns.
    fn at(&mut self, r: usize, c: usize, v: C) {
        self.t.push((r as u32, c as u32, v));
    }

    /// Admittance `y` from port (pa, pb) voltage to port (qa, qb) current.
    fn port(&mut self, (pa, pb): (NodeId, NodeId), (qa, qb): (NodeId, NodeId), y: C) {
        let (pa, pb, qa, qb) = (
            self.lay.node(pa),
            self.lay.node(pb),
            self.lay.node(qa),
            self.lay.node(qb),
        );
        self.add(pa, qa, y);
        self.add(pa, qb, -y);
        self.add(pb, qa, -y);
        self.add(pb, qb, y);
    }

    fn admittance(&mut self, a: NodeId, b: NodeId, y: C) {
        self.port((a, b), (a, b), y);
    }

    fn resistor(&mut self, a: NodeId, b: NodeId, ohm: f64) {
        if ohm.is_finite() {
            self.admittance(a, b, C::new(1.0 / ohm, 0.0));
        }
    }

    /// Branch current `k` flows from `a` through the element to `b`; its row starts as
    /// `v(a) - v(b)` (the caller subtracts the impedance terms).
    fn branch(&mut self, k: usize, a: NodeId, b: NodeId) {
        let one = C::new(1.0, 0.0);
        let (a, b) = (self.lay.node(a), self.lay.node(b));
        self.add(a, Some(k), one);
        self.add(b, Some(k), -one);
        self.add(Some(k), a, one);
        self.add(Some(k), b, -one);
    }
}

/// A mode's two-port admittances `(y11, y12)` at `w` rad/s (currents into the line at each end):
/// the exact distributed line of series impedance `r + j w zc tau` and shunt admittance
/// `j w tau / zc` in total, `theta = sqrt(Z Y)`, `Zw = Z / theta`, `y11 = coth(theta) / Zw`,
/// `y12 = -1 / (Zw sinh(theta))`.
pub(crate) fn mode_y(m: &LineMode, w: f64) -> (C, C) {
    if w == 0.0 && m.r > 0.0 {
        // DC on a lossy mode: its series resistance, no shunt (below, theta = 0 would divide by 0)
        let g = 1.0 / m.r;
        return (C::new(g, 0.0), C::new(-g, 0.0));
    }
    let (theta, zw) = if m.r == 0.0 {
        (C::new(0.0, w * m.tau), C::new(m.zc, 0.0))
    } else {
        let z = C::new(m.r, w * m.zc * m.tau);
        let y = C::new(0.0, w * m.tau / m.zc);
        let theta = (z * y).sqrt();
        (theta, z / theta)
    };
    // coth and csch through exp(-theta) (Re theta >= 0: no overflow on long lossy lines); at a
    // lossless half-wave resonance (w tau = k pi, sinh(theta) = 0) the admittances are infinite
    // and the two-port's determinant 1/Zw^2 drowns in round-off (relative eps / |sinh|^2): within
    // |sinh(theta)| < 1e-6 of it theta gets a loss of 1e-6 neper (an open line's |Z| at such a
    // pole is then ~1e6 Zc instead of infinite)
    let mut e1 = (-theta).exp();
    if (C::new(1.0, 0.0) - e1 * e1).norm() < 2e-6 {
        e1 = (-theta - 1e-6).exp();
    }
    let e2 = e1 * e1;
    let one = C::new(1.0, 0.0);
    let coth = (one + e2) / (one - e2);
    let csch = e1 * 2.0 / (one - e2);
    (coth / zw, -csch / zw)
}

/// The complex nodal matrix at `w` rad/s, dense (the entries of [`entries`] summed in order).
pub(super) fn matrix(c: &Circuit, lay: &Layout, w: f64, closed: &[bool]) -> faer::Mat<C> {
    let mut t = Vec::new();
    entries(c, lay, w, closed, &mut t);
    let mut y = faer::Mat::<C>::zeros(lay.dim, lay.dim);
    for &(r, k, v) in &t {
        y[(r as usize, k as usize)] += v;
    }
    y
}

/// The entries of the complex nodal matrix at `w` rad/s into `t` (cleared first), in stamping
/// order; the gate switches and IGBTs whose element index is `true` in `closed` (shorter: not at
/// all) conduct (`Ron`), the others are off. Their positions depend only on the circuit (not on
/// `w` or `closed`), except that a line stamps at 0 Hz as at any other frequency.
pub(super) fn entries(
    c: &Circuit,
    lay: &Layout,
    w: f64,
    closed: &[bool],
    t: &mut Vec<(u32, u32, C)>,
) {
    t.clear();
    let on = |ei: usize| closed.get(ei).copied().unwrap_or(false);
    let mut s = Stamp { t, lay };
    let jw = C::new(0.0, w);
    for (ei, e) in c.elements.iter().enumerate() {
        let k = lay.first[ei];
        match &e.kind {
            ElementKind::Resistor { a, b, ohm } => s.resistor(*a, *b, *ohm),
            ElementKind::Capacitor { a, b, farad, .. } => s.admittance(*a, *b, jw * *farad),
            ElementKind::Inductor { a, b, henry, .. } => {
                s.branch(k, *a, *b);
                s.at(k, k, -(jw * *henry));
            }
            // a saturable inductor at the incremental inductance of its initial segment
            ElementKind::SaturableInductor { a, b, curve, phi0 } => {
                let seg = crate::elements::saturable::segments(curve);
                let (k0, _) = crate::elements::saturable::at_flux(&seg, *phi0);
                s.branch(k, *a, *b);
                s.at(k, k, -(jw * seg[k0].l));
            }
            ElementKind::Coupling { l1, l2, k: kc } => {
                let (k1, k2) = (lay.first[l1.index()], lay.first[l2.index()]);
                let henry = |id: crate::ElementId| match c.elements[id.index()].kind {
                    ElementKind::Inductor { henry, .. } => henry,
                    _ => 0.0,
                };
                let m = jw * (kc * (henry(*l1) * henry(*l2)).sqrt());
                s.at(k1, k2, -m);
                s.at(k2, k1, -m);
            }
            ElementKind::VoltageSource { pos, neg, .. } => s.branch(k, *pos, *neg),
            ElementKind::CurrentSource { .. } => {}
            ElementKind::TimeSwitch {
                a,
                b,
                m,
                initially_closed,
                ..
            } => s.resistor(*a, *b, if *initially_closed { m.ron } else { m.roff }),
            ElementKind::VoltageSwitch {
                a,
                b,
                m,
                initially_on,
                ..
            }
            | ElementKind::CurrentSwitch {
                a,
                b,
                m,
                initially_on,
                ..
            } => s.resistor(*a, *b, if *initially_on { m.ron } else { m.roff }),
            ElementKind::GateSwitch { a, b, m } => {
                s.resistor(*a, *b, if on(ei) { m.ron } else { m.roff });
            }
            ElementKind::Diode { anode, cathode, m } => s.resistor(*anode, *cathode, m.roff),
            // a nonlinear device: its small-signal conductance (and a junction's capacitance)
            // at zero voltage
            ElementKind::Nonlinear { a, b, dev } => {
                let g = crate::elements::nonlinear::Law::new(dev).0.eval(0.0).1;
                s.admittance(*a, *b, C::new(g, 0.0));
                if let crate::NlDevice::Junction(d) = dev {
                    let c = crate::elements::nonlinear::Charge::zero_bias(d);
                    if c > 0.0 {
                        s.admittance(*a, *b, jw * c);
                    }
                }
            }
            ElementKind::IgbtDiode {
                collector,
                emitter,
                sw,
                d,
            } => {
                s.resistor(*collector, *emitter, if on(ei) { sw.ron } else { sw.roff });
                s.resistor(*collector, *emitter, d.roff);
            }
            ElementKind::Transformer {
                windings,
                rm,
                lm,
                mid,
            } => transformer(&mut s, k, (windings, *rm, *lm, *mid), jw),
            ElementKind::Controlled { pos, neg, by, gain } => {
                let g = C::new(*gain, 0.0);
                match by {
                    Controlled::Vcvs { cp, cn } => {
                        s.branch(k, *pos, *neg);
                        let (cp, cn) = (lay.node(*cp), lay.node(*cn));
                        s.add(Some(k), cp, -g);
                        s.add(Some(k), cn, g);
                    }
                    Controlled::Ccvs { vsrc } => {
                        s.branch(k, *pos, *neg);
                        s.at(k, lay.first[vsrc.index()], -g);
                    }
                    Controlled::Vccs { cp, cn } => s.port((*pos, *neg), (*cp, *cn), g),
                    Controlled::Cccs { vsrc } => {
                        let kc = Some(lay.first[vsrc.index()]);
                        s.add(lay.node(*pos), kc, g);
                        s.add(lay.node(*neg), kc, -g);
                    }
                }
            }
            ElementKind::CoupledRl { a, b, r, l } => {
                let m = a.len();
                for j in 0..m {
                    s.branch(k + j, a[j], b[j]);
                    for q in 0..m {
                        s.at(
                            k + j,
                            k + q,
                            -(C::new(r[j * m + q], 0.0) + jw * l[j * m + q]),
                        );
                    }
                }
            }
            ElementKind::Line { ends, refs, model } => {
                let n = model.conductors();
                let ym: Vec<(C, C)> = model.modes.iter().map(|m| mode_y(m, w)).collect();
                for p in 0..n {
                    for q in 0..n {
                        let (mut y11, mut y12) = (C::new(0.0, 0.0), C::new(0.0, 0.0));
                        for (md, (a, b)) in ym.iter().enumerate() {
                            let t = model.ti[p * n + md] * model.ti[q * n + md];
                            y11 += a * t;
                            y12 += b * t;
                        }
                        for (e, f) in [(0, 1), (1, 0)] {
                            let pe = (ends[e][p], refs[e]);
                            s.port(pe, (ends[e][q], refs[e]), y11);
                            s.port(pe, (ends[f][q], refs[f]), y12);
                        }
                    }
                }
            }
        }
    }
}

/// A transformer: winding 1's series branch `R1 + j w L_leak1` (pos1 -> mid), Rm across
/// (mid, neg1), and the ports (mid, neg1), (pos_k, neg_k) with `Z_jk = j w Lm/(a_j a_k)` plus
/// each winding's `R_k + j w L_leak_k` on the diagonal (k >= 2), as the time-domain group.
fn transformer(
    s: &mut Stamp<'_>,
    k: usize,
    (windings, rm, lm, mid): (&[crate::Winding], f64, f64, NodeId),
    jw: C,
) {
    let w1 = windings[0];
    if mid == w1.pos {
        s.at(k, k, C::new(1.0, 0.0)); // no series branch: its unknown is a dummy zero
    } else {
        s.branch(k, w1.pos, mid);
        s.at(k, k, -(C::new(w1.r, 0.0) + jw * w1.l_leak));
    }
    s.resistor(mid, w1.neg, rm);
    let u: Vec<f64> = windings.iter().map(|w| w1.v_rated / w.v_rated).collect();
    for (j, wj) in windings.iter().enumerate() {
        let (a, b) = if j == 0 {
            (mid, w1.neg)
        } else {
            (wj.pos, wj.neg)
        };
        s.branch(k + 1 + j, a, b);
        for q in 0..windings.len() {
            s.at(k + 1 + j, k + 1 + q, -(jw * (lm / (u[j] * u[q]))));
        }
        if j > 0 {
            s.at(k + 1 + j, k + 1 + j, -(C::new(wj.r, 0.0) + jw * wj.l_leak));
        }
    }
}
