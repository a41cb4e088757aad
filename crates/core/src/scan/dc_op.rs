//! The DC operating point (SPICE's `.op`, the start of a `.tran` without `UIC`): the 0 Hz nodal
//! solution of the scan's matrix (`assemble`: capacitors open, inductors, coupled inductors and
//! transformer windings shorts through their resistances, lines their series resistance) with
//! every source at its t = 0 value; the SPICE diodes, arresters and B sources by Newton's method
//! (SPICE's junction limiting; source stepping when the direct iteration fails); the two-state
//! diodes and the voltage- and current-controlled switches iterated to a consistent conduction
//! state (one device changed per pass, the one farthest from agreeing). No I/O.

use super::assemble::{self, Layout};
use super::{Complex, SteadyState};
use crate::elements::nonlinear::Law;
use crate::{Circuit, CoreError, ElementId, ElementKind, NodeId, Waveform};

/// Newton iterations per solve (ngspice's `ITL1`).
const MAX_NEWTON: u32 = 100;
/// Convergence of an unknown: relative change, and absolute (V or A).
const RELTOL: f64 = 1e-10;
const ABSTOL: f64 = 1e-12;
/// SPICE's default tolerances (`RELTOL` 1e-3, `VNTOL` 1e-6 V), accepted when the iteration
/// makes no more progress (its changes at the rounding floor of an ill-conditioned matrix).
const FLOOR_RELTOL: f64 = 1e-3;
/// See [`FLOOR_RELTOL`], V.
const FLOOR_VNTOL: f64 = 1e-6;
/// Source steps of the fallback (sources at 1/N, 2/N, ... of their value).
const SOURCE_STEPS: u32 = 20;
/// A device state counts as violated beyond this relative amount (see `violation`).
const STATE_TOL: f64 = 1e-9;
/// ngspice's `gmin` (S) from every node to ground for a Newton iterate whose linearisation is
/// singular.
const ITER_GMIN: f64 = 1e-12;
/// The resistance in series with every inductor of a singular DC matrix (a loop of voltage
/// sources and inductors), ohm: ngspice's `gmin` value.
const L_GMIN: f64 = 1e-12;

/// How the operating point was found.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OpStats {
    /// Newton iterations in all (1 per pass for a linear network).
    pub newton_iterations: u32,
    /// Passes of the conduction-state iteration (1 when the first state was consistent).
    pub state_passes: u32,
    /// Whether the direct Newton iteration failed and source stepping found the point.
    pub source_stepping: bool,
    /// Two-state diodes (and IGBT diodes) conducting at the operating point.
    pub diodes_on: u32,
    /// Whether the last Newton iterate was solved with gmin from every node (a linearisation
    /// singular at the point: a B-source latch holding its state); `solve`'s signal to check it.
    pub(crate) iterate_gmin: bool,
    /// Whether the point is such a latch's, checked not to depend on the gmin.
    pub latch: bool,
    /// Whether the DC matrix was singular (a loop of voltage sources and inductors whose
    /// voltages agree) and its point, independent of it, was solved with 1e-12 ohm in series
    /// with every inductor: the loop's current 0.
    pub inductor_loop: bool,
}

/// A DC operating point: the unknowns of the scan's layout and the conduction states.
pub struct OperatingPoint {
    /// The solution as a 0 Hz steady state (what the steady start writes into the engine).
    pub(crate) ss: SteadyState,
    /// Per element: whether its two-state diode (an IGBT's diode) conducts.
    pub(crate) diode_on: Vec<bool>,
    /// Per element: whether its voltage- or current-controlled switch is on.
    pub(crate) switch_on: Vec<bool>,
    /// How it was found.
    pub stats: OpStats,
}

/// A device whose conduction state is iterated: element, terminals (a -> b), on and off
/// conductance (S), forward voltage (V), and what controls it.
struct Dev {
    ei: usize,
    a: NodeId,
    b: NodeId,
    gon: f64,
    goff: f64,
    vf: f64,
    ctl: Ctl,
}

enum Ctl {
    /// A diode: on while its current is positive, off while `v <= vf`.
    Diode,
    /// A switch on above `von`, off below `voff`, in between as it is: the control `v(p) - v(q)`
    /// or (`Branch`) a source's current.
    Volt {
        p: NodeId,
        q: NodeId,
        von: f64,
        voff: f64,
    },
    Branch {
        k: usize,
        von: f64,
        voff: f64,
    },
}

/// A nonlinear device: element, terminals, law, the matrix conductance the scan gave it.
struct Nl {
    ei: usize,
    a: NodeId,
    b: NodeId,
    law: Law,
    g_scan: f64,
    sense: Vec<(NodeId, NodeId)>,
}

fn g_of(ohm: f64) -> f64 {
    if ohm.is_finite() {
        1.0 / ohm
    } else {
        0.0
    }
}

/// The dense real system being assembled.
struct Sys<'a> {
    lay: &'a Layout,
    a: faer::Mat<f64>,
    b: Vec<f64>,
}

impl Sys<'_> {
    fn add(&mut self, r: NodeId, c: NodeId, v: f64) {
        if let (Some(r), Some(c)) = (self.lay.node(r), self.lay.node(c)) {
            self.a[(r, c)] += v;
        }
    }
    /// Conductance `g` from `a` to `b`.
    fn g(&mut self, a: NodeId, b: NodeId, g: f64) {
        self.add(a, a, g);
        self.add(b, b, g);
        self.add(a, b, -g);
        self.add(b, a, -g);
    }
    /// A current `i` from `a` through the element to `b` (out of `a`, into `b`).
    fn current(&mut self, a: NodeId, b: NodeId, i: f64) {
        if let Some(k) = self.lay.node(a) {
            self.b[k] -= i;
        }
        if let Some(k) = self.lay.node(b) {
            self.b[k] += i;
        }
    }
}

/// The value of a node in `x` (0 for ground).
fn at(lay: &Layout, x: &[f64], n: NodeId) -> f64 {
    lay.node(n).map_or(0.0, |k| x[k])
}

/// Why the operating point cannot be found, naming `name` (an element or a node).
fn refuse(name: impl Into<String>, reason: impl Into<String>) -> CoreError {
    CoreError::OperatingPoint {
        name: name.into(),
        reason: reason.into(),
    }
}

/// The circuit's devices of interest.
fn devices(c: &Circuit) -> (Vec<Dev>, Vec<Nl>) {
    let mut devs = Vec::new();
    let mut nls = Vec::new();
    let lay_branch = Layout::new(c);
    for (ei, e) in c.elements.iter().enumerate() {
        match &e.kind {
            ElementKind::Diode { anode, cathode, m } => devs.push(Dev {
                ei,
                a: *anode,
                b: *cathode,
                gon: g_of(m.ron),
                goff: g_of(m.roff),
                vf: m.vf,
                ctl: Ctl::Diode,
            }),
            ElementKind::IgbtDiode {
                collector,
                emitter,
                d,
                ..
            } => devs.push(Dev {
                ei,
                a: *emitter,
                b: *collector,
                gon: g_of(d.ron),
                goff: g_of(d.roff),
                vf: d.vf,
                ctl: Ctl::Diode,
            }),
            ElementKind::VoltageSwitch {
                a,
                b,
                ctrl_pos,
                ctrl_neg,
                m,
                ..
            } => devs.push(Dev {
                ei,
                a: *a,
                b: *b,
                gon: g_of(m.ron),
                goff: g_of(m.roff),
                vf: 0.0,
                ctl: Ctl::Volt {
                    p: *ctrl_pos,
                    q: *ctrl_neg,
                    von: m.vt + m.vh,
                    voff: m.vt - m.vh,
                },
            }),
            ElementKind::CurrentSwitch { a, b, vsrc, m, .. } => devs.push(Dev {
                ei,
                a: *a,
                b: *b,
                gon: g_of(m.ron),
                goff: g_of(m.roff),
                vf: 0.0,
                ctl: Ctl::Branch {
                    k: lay_branch.first(vsrc.index()),
                    von: m.vt + m.vh,
                    voff: m.vt - m.vh,
                },
            }),
            ElementKind::Nonlinear { a, b, dev } => {
                let (law, _) = Law::new(dev);
                let g_scan = law.eval(0.0).1;
                let sense = match dev {
                    crate::NlDevice::Behavioural(bl) => bl.sense.clone(),
                    _ => Vec::new(),
                };
                nls.push(Nl {
                    ei,
                    a: *a,
                    b: *b,
                    law,
                    g_scan,
                    sense,
                });
            }
            _ => {}
        }
    }
    (devs, nls)
}

/// The initial state of a switching device in the scan's matrix (diodes off).
fn scan_state(c: &Circuit, d: &Dev) -> bool {
    match &c.elements[d.ei].kind {
        ElementKind::VoltageSwitch { initially_on, .. }
        | ElementKind::CurrentSwitch { initially_on, .. } => *initially_on,
        _ => false,
    }
}

/// The source vector at t = 0 (scaled by `f`).
fn sources(c: &Circuit, lay: &Layout, external: &[(ElementId, f64)], f: f64) -> Vec<f64> {
    let mut b = vec![0.0; lay.dim];
    for (ei, e) in c.elements.iter().enumerate() {
        let val = |w: &Waveform| match w {
            Waveform::External => external
                .iter()
                .find(|(id, _)| id.index() == ei)
                .map_or(0.0, |x| x.1),
            w => w.eval(0.0),
        };
        match &e.kind {
            ElementKind::VoltageSource { w, .. } => b[lay.first(ei)] += f * val(w),
            ElementKind::CurrentSource { pos, neg, w } => {
                let v = f * val(w);
                if let Some(k) = lay.node(*neg) {
                    b[k] += v;
                }
                if let Some(k) = lay.node(*pos) {
                    b[k] -= v;
                }
            }
            _ => {}
        }
    }
    b
}

/// The nodes (circuit indices) whose rows and columns are all zero in `a` (no DC path: only
/// capacitors, current sources, or nothing).
fn dc_isolated(c: &Circuit, a: &faer::Mat<f64>) -> Vec<usize> {
    (1..c.node_count())
        .filter(|&n| {
            let k = n - 1;
            (0..a.nrows()).all(|j| a[(k, j)] == 0.0 && a[(j, k)] == 0.0)
        })
        .collect()
}

/// The rows of the nodes without a DC path (`iso`) become their charge balance: the sum of
/// `C (v(n) - v(other))` over the capacitors at the node is 0 (the capacitive divider they sit
/// in, charged from zero: what ngspice's transient-op fallback gives). A current source into
/// such a node has no DC solution: an error naming the node.
fn charge_rows(c: &Circuit, a: &mut faer::Mat<f64>, iso: &[usize]) -> Result<(), CoreError> {
    let name = |n: usize| c.node_name(NodeId(n as u32)).to_string();
    for e in &c.elements {
        match &e.kind {
            ElementKind::Capacitor {
                a: p, b: q, farad, ..
            } => {
                for (x, y) in [(*p, *q), (*q, *p)] {
                    if iso.contains(&x.index()) {
                        let k = x.index() - 1;
                        a[(k, k)] += farad;
                        if let Some(j) = y.index().checked_sub(1) {
                            a[(k, j)] -= farad;
                        }
                    }
                }
            }
            ElementKind::CurrentSource { pos, neg, .. } => {
                if let Some(n) = [pos, neg].iter().find(|n| iso.contains(&n.index())) {
                    return Err(refuse(
                        name(n.index()),
                        format!(
                            "current source `{}` feeds a node without a DC path to ground; \
                             add a resistance or use UIC (`--init rest`)",
                            e.name
                        ),
                    ));
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// The name of unknown `k` of the layout: a node, or `i(element)` for a branch current.
fn unknown_name(c: &Circuit, lay: &Layout, k: usize) -> String {
    if k + 1 < c.node_count() {
        return c.node_name(NodeId(k as u32 + 1)).to_string();
    }
    let owner = (0..c.elements.len())
        .rev()
        .find(|&ei| lay.first(ei) <= k)
        .map_or("?", |ei| c.elements[ei].name.as_str());
    format!("i({owner})")
}

impl OperatingPoint {
    /// The DC operating point of `c` with the gate switches and IGBTs of `closed` conducting,
    /// the controller-set sources of `external` at those values and the nodes of `forced` held
    /// at their voltages (ngspice's `.ic` without `UIC`: the node's row replaced by `v = value`).
    ///
    /// # Errors
    /// [`CoreError::OperatingPoint`] naming the node without a DC path to ground, the device
    /// whose conduction state does not settle, or the nonlinear device whose Newton iteration
    /// does not converge (also with source stepping).
    pub fn solve(
        c: &Circuit,
        closed: &[ElementId],
        external: &[(ElementId, f64)],
        forced: &[(NodeId, f64)],
    ) -> Result<OperatingPoint, CoreError> {
        let lay = Layout::new(c);
        let mut on_gate = vec![false; c.elements.len()];
        for id in closed {
            if let Some(x) = on_gate.get_mut(id.index()) {
                *x = true;
            }
        }
        let y = assemble::matrix(c, &lay, 0.0, &on_gate);
        let mut base = faer::Mat::<f64>::zeros(lay.dim, lay.dim);
        for j in 0..lay.dim {
            for i in 0..lay.dim {
                base[(i, j)] = y[(i, j)].re;
            }
        }
        let isolated = dc_isolated(c, &base);
        let (devs, nls) = devices(c);
        {
            // the scan's stamps of the iterated devices come out: each pass stamps its own
            let mut s = Sys {
                lay: &lay,
                a: base,
                b: Vec::new(),
            };
            for d in &devs {
                let g = if scan_state(c, d) { d.gon } else { d.goff };
                s.g(d.a, d.b, -g);
            }
            for n in &nls {
                s.g(n.a, n.b, -n.g_scan);
            }
            base = s.a;
        }
        let isolated: Vec<usize> = isolated
            .into_iter()
            .filter(|&n| !forced.iter().any(|(f, _)| f.index() == n))
            .collect();
        charge_rows(c, &mut base, &isolated)?;
        let isolated: Vec<String> = isolated
            .iter()
            .map(|&n| c.node_name(NodeId(n as u32)).to_string())
            .collect();
        let mut st: Vec<bool> = devs.iter().map(|d| scan_state(c, d)).collect();
        for (d, s) in devs.iter().zip(st.iter_mut()) {
            if matches!(d.ctl, Ctl::Diode) {
                *s = false;
            }
        }
        let lrows: Vec<usize> = (c.elements.iter().enumerate())
            .filter(|(_, e)| {
                matches!(
                    e.kind,
                    ElementKind::Inductor { .. } | ElementKind::SaturableInductor { .. }
                )
            })
            .map(|(ei, _)| lay.first(ei))
            .collect();
        let mut p = Problem {
            c,
            lay: &lay,
            base: &base,
            devs: &devs,
            nls: &nls,
            external,
            forced,
            lrows: &lrows,
            gmin: 0.0,
            iter_gmin: ITER_GMIN,
        };
        let mut stats = OpStats::default();
        let max_pass = 4 * devs.len() as u32 + 10;
        let mut x0 = vec![0.0; lay.dim];
        let mut last_flip: Option<usize> = None;
        for pass in 1..=max_pass {
            stats.state_passes = pass;
            let mut x = p.solve_states(&st, &x0, &mut stats)?;
            if stats.iterate_gmin && x.iter().all(|v| v.is_finite()) {
                // the point came from an iterate whose linearisation is singular (a B-source
                // latch holding its state), solved with gmin: kept when it does not depend on it
                // (the latch's state then 0, as ngspice's gmin stepping leaves it), else the
                // error below
                let check = Problem {
                    iter_gmin: 100.0 * ITER_GMIN,
                    ..p
                };
                let x2 = check.solve_states(&st, &x0, &mut stats)?;
                if !same_point(&x, &x2) {
                    x.fill(f64::NAN);
                }
                stats.latch = true;
            }
            if !x.iter().all(|v| v.is_finite()) && p.gmin == 0.0 && !lrows.is_empty() {
                // a loop of voltage sources and inductors: a tiny resistance in series with every
                // inductor, kept when the point does not depend on it (the loop's voltages
                // agree, so its current is 0: what ngspice's transient-op fallback gives from
                // rest); a loop whose voltages do not agree drives 1/gmin and stays an error
                let with = |g: f64| Problem { gmin: g, ..p };
                let x1 = with(L_GMIN).solve_states(&st, &x0, &mut stats)?;
                let x2 = with(100.0 * L_GMIN).solve_states(&st, &x0, &mut stats)?;
                if same_point(&x1, &x2) {
                    p.gmin = L_GMIN;
                    stats.inductor_loop = true;
                    x = x1;
                }
            }
            if !x.iter().all(|v| v.is_finite()) {
                let names = if isolated.is_empty() {
                    "the network".to_string()
                } else {
                    isolated.join(", ")
                };
                return Err(refuse(
                    names,
                    "the DC matrix is singular (nodes without a DC path to ground and no \
                     capacitor to one that has, or a loop of voltage sources and inductors); add \
                     a resistance or use UIC (`--init rest`)",
                ));
            }
            match p.worst(&st, &x) {
                None => {
                    return Ok(p.finish(x, &st, stats));
                }
                Some(k) => {
                    st[k] = !st[k];
                    last_flip = Some(k);
                    x0 = x;
                }
            }
        }
        let who = last_flip.map_or(String::new(), |k| c.elements[devs[k].ei].name.clone());
        Err(refuse(
            who,
            format!(
                "no consistent conduction state of the diodes and switches after {max_pass} passes"
            ),
        ))
    }
}

/// Whether two solutions of a singular DC matrix regularised by a gmin and by 100 times it are
/// the same point (finite, every unknown within 1e-6 relative plus 1e-9): the point does not
/// depend on the gmin.
fn same_point(x1: &[f64], x2: &[f64]) -> bool {
    x1.iter().zip(x2).all(|(a, b)| {
        a.is_finite() && b.is_finite() && (a - b).abs() <= 1e-6 * a.abs().max(b.abs()) + 1e-9
    })
}

/// What every pass needs.
#[derive(Clone, Copy)]
struct Problem<'a> {
    c: &'a Circuit,
    lay: &'a Layout,
    base: &'a faer::Mat<f64>,
    devs: &'a [Dev],
    nls: &'a [Nl],
    external: &'a [(ElementId, f64)],
    forced: &'a [(NodeId, f64)],
    /// The inductors' branch rows (their DC rows `v_a - v_b = 0`).
    lrows: &'a [usize],
    /// The conductance (S) from every node to ground of a Newton iterate whose linearisation is
    /// singular ([`ITER_GMIN`]; 100 times it for the check that the point does not depend on it).
    iter_gmin: f64,
    /// The resistance put in series with every inductor (ohm; 0: none, [`L_GMIN`] for a
    /// singular matrix whose point does not depend on it).
    gmin: f64,
}

impl Problem<'_> {
    /// The solution with the devices in states `st`: Newton from `x0`, else source stepping.
    fn solve_states(
        &self,
        st: &[bool],
        x0: &[f64],
        stats: &mut OpStats,
    ) -> Result<Vec<f64>, CoreError> {
        match self.newton(st, x0, 1.0, stats) {
            Ok(x) => Ok(x),
            Err(first) => {
                if self.nls.is_empty() {
                    return Err(first);
                }
                stats.source_stepping = true;
                let mut x = vec![0.0; self.lay.dim];
                for s in 1..=SOURCE_STEPS {
                    let f = f64::from(s) / f64::from(SOURCE_STEPS);
                    x = self.newton(st, &x, f, stats)?;
                }
                Ok(x)
            }
        }
    }

    /// Newton's method with the sources scaled by `f`.
    fn newton(
        &self,
        st: &[bool],
        x0: &[f64],
        f: f64,
        stats: &mut OpStats,
    ) -> Result<Vec<f64>, CoreError> {
        let lay = self.lay;
        let rhs = sources(self.c, lay, self.external, f);
        let mut x = x0.to_vec();
        // the devices' linearisation voltages (limited): junctions start at their critical voltage
        let mut vd: Vec<f64> = self
            .nls
            .iter()
            .map(|n| match n.law {
                Law::Junction { vcrit, .. } if x0.iter().all(|v| *v == 0.0) => vcrit,
                _ => at(lay, x0, n.a) - at(lay, x0, n.b),
            })
            .collect();
        // the device whose voltage moved most in the last iteration (named on failure)
        let mut worst = (0usize, 0.0f64);
        let nodes = self.c.node_count() - 1;
        let mut last_change = f64::INFINITY;
        for it in 1..=MAX_NEWTON {
            stats.newton_iterations += 1;
            let mut s = Sys {
                lay,
                a: self.base.clone(),
                b: rhs.clone(),
            };
            // (a series resistance of `gmin` ohm: the branch row `v_a - v_b - gmin i = 0`)
            for &k in self.lrows {
                s.a[(k, k)] -= self.gmin;
            }
            for (d, &on) in self.devs.iter().zip(st) {
                let g = if on { d.gon } else { d.goff };
                s.g(d.a, d.b, g);
                if on && d.vf != 0.0 {
                    // i = gon (v - vf): a current gon vf from b to a
                    s.current(d.a, d.b, -d.gon * d.vf);
                }
            }
            for (j, n) in self.nls.iter().enumerate() {
                if let Law::Behav { expr, .. } = &n.law {
                    let mut xin = vec![0.0; 1 + n.sense.len()];
                    for (l, &(p, q)) in n.sense.iter().enumerate() {
                        xin[1 + l] = at(lay, &x, p) - at(lay, &x, q);
                    }
                    let mut stack = vec![0.0; expr.stack_len()];
                    let mut grad = vec![0.0; xin.len()];
                    let i0 = expr.eval_grad(&xin, &mut stack, &mut grad);
                    let mut ieq = i0;
                    for (l, &(p, q)) in n.sense.iter().enumerate() {
                        let g = grad[1 + l];
                        // i ~ i0 + g (v_pq - v_pq0): out of a, into b
                        s.add(n.a, p, g);
                        s.add(n.a, q, -g);
                        s.add(n.b, p, -g);
                        s.add(n.b, q, g);
                        ieq -= g * xin[1 + l];
                    }
                    s.current(n.a, n.b, ieq);
                } else {
                    let (i, g) = n.law.eval(vd[j]);
                    s.g(n.a, n.b, g);
                    s.current(n.a, n.b, i - g * vd[j]);
                }
            }
            // ngspice's `.ic` without UIC (`cktload.c`, `ZeroNoncurRow`): the node's row loses
            // its node columns; with a branch current left in it (an inductor, a source at the
            // node) it becomes `1e10 v + currents = 1e10 value`, else `v = value`
            for &(nd, v) in self.forced {
                if let Some(k) = lay.node(nd) {
                    for c in 0..nodes {
                        s.a[(k, c)] = 0.0;
                    }
                    let currents = (nodes..lay.dim).any(|c| s.a[(k, c)] != 0.0);
                    let big = if currents { 1e10 } else { 1.0 };
                    s.a[(k, k)] = big;
                    s.b[k] = big * f * v;
                }
            }
            let b = faer::Mat::<f64>::from_fn(lay.dim, 1, |i, _| s.b[i]);
            let sol = faer::linalg::solvers::Solve::solve(&s.a.partial_piv_lu(), &b);
            let mut xn: Vec<f64> = (0..lay.dim).map(|i| sol[(i, 0)]).collect();
            // a linearisation singular at this iterate only (a B source's branch that passes one
            // of its inputs through, a latch holding its state): ngspice's gmin from every node to
            // ground for this iterate; the iteration then goes on, and a point is only accepted
            // from an iterate solved without it
            let mut with_gmin = false;
            if !self.nls.is_empty() && xn.iter().any(|v| !v.is_finite()) {
                for k in 0..nodes {
                    s.a[(k, k)] += self.iter_gmin;
                }
                let sol = faer::linalg::solvers::Solve::solve(&s.a.partial_piv_lu(), &b);
                xn = (0..lay.dim).map(|i| sol[(i, 0)]).collect();
                with_gmin = true;
            }
            if let Some(k) = xn.iter().position(|v| !v.is_finite()) {
                // a regular matrix solves the scaled-down sources finitely: the point overflows
                let small = faer::Mat::<f64>::from_fn(lay.dim, 1, |i, _| s.b[i] * 2f64.powi(-900));
                let y = faer::linalg::solvers::Solve::solve(&s.a.partial_piv_lu(), &small);
                if (0..lay.dim).all(|i| y[(i, 0)].is_finite()) && s.b.iter().all(|v| v.is_finite())
                {
                    return Err(refuse(
                        unknown_name(self.c, lay, k),
                        "the DC operating point overflows (a value beyond 1.8e308); check the \
                         source values and resistances",
                    ));
                }
                return Ok(xn); // singular: the caller names the nodes
            }
            if self.nls.is_empty() {
                return Ok(xn);
            }
            let mut conv = it > 1;
            // (and within SPICE's own tolerances, for the rounding floor below)
            let mut floor = it > 1;
            let mut change = 0.0f64;
            for (k, (&a, &b)) in xn.iter().zip(&x).enumerate() {
                let d = (a - b).abs();
                let scale = a.abs().max(b.abs());
                change = change.max(d / (scale + 1.0));
                if d > RELTOL * scale + ABSTOL {
                    conv = false;
                }
                let abs = if k < nodes { FLOOR_VNTOL } else { ABSTOL };
                if d > FLOOR_RELTOL * scale + abs {
                    floor = false;
                }
            }
            // at the rounding floor of an ill-conditioned matrix (a node held by nothing but
            // off junctions and a small gmin: changes of 1e-8 V on 300 V that never shrink),
            // within SPICE's tolerances and without progress over the last iteration
            conv |= floor && it >= 5 && change >= 0.5 * last_change;
            last_change = change;
            worst = (0, 0.0);
            for (j, n) in self.nls.iter().enumerate() {
                let vnew = at(lay, &xn, n.a) - at(lay, &xn, n.b);
                let (v, limited) = n.law.limit(vnew, vd[j]);
                if limited {
                    conv = false;
                }
                let moved = (v - vd[j]).abs();
                if moved >= worst.1 {
                    worst = (j, moved);
                }
                vd[j] = v;
            }
            x = xn;
            if conv {
                // (a point from an iterate solved with gmin: the caller checks that it does not
                // depend on it)
                stats.iterate_gmin = with_gmin;
                return Ok(x);
            }
        }
        let who = self.c.elements[self.nls[worst.0].ei].name.clone();
        Err(refuse(
            who,
            format!(
                "the Newton iteration of the DC operating point does not converge in {MAX_NEWTON} \
                 iterations (sources at {:.0} %; last change of this device's voltage {:.3e} V)",
                100.0 * f,
                worst.1
            ),
        ))
    }

    /// The device farthest from agreeing with `x` in its state `st` (relative to its terminal
    /// voltages), if any is beyond `STATE_TOL`.
    fn worst(&self, st: &[bool], x: &[f64]) -> Option<usize> {
        let lay = self.lay;
        let mut best: Option<(usize, f64)> = None;
        for (k, d) in self.devs.iter().enumerate() {
            let (va, vb) = (at(lay, x, d.a), at(lay, x, d.b));
            let v = va - vb;
            let scale = 1.0 + va.abs() + vb.abs();
            let amount = match d.ctl {
                Ctl::Diode => {
                    if st[k] {
                        // on: its current gon (v - vf) must not be negative
                        (d.vf - v).max(0.0)
                    } else {
                        (v - d.vf).max(0.0)
                    }
                }
                Ctl::Volt { p, q, von, voff } => {
                    let u = at(lay, x, p) - at(lay, x, q);
                    let s = 1.0 + at(lay, x, p).abs() + at(lay, x, q).abs();
                    switch_violation(st[k], u, von, voff) * scale / s
                }
                Ctl::Branch { k: kb, von, voff } => {
                    let u = x[kb];
                    switch_violation(st[k], u, von, voff) * scale / (1.0 + u.abs())
                }
            };
            let r = amount / scale;
            if r > STATE_TOL && best.is_none_or(|b| r > b.1) {
                best = Some((k, r));
            }
        }
        best.map(|b| b.0)
    }

    fn finish(&self, x: Vec<f64>, st: &[bool], mut stats: OpStats) -> OperatingPoint {
        let n = self.c.elements.len();
        let (mut diode_on, mut switch_on) = (vec![false; n], vec![false; n]);
        for (d, &on) in self.devs.iter().zip(st) {
            match d.ctl {
                Ctl::Diode => {
                    diode_on[d.ei] = on;
                    stats.diodes_on += u32::from(on);
                }
                _ => switch_on[d.ei] = on,
            }
        }
        let v: Vec<Complex<f64>> = x.iter().map(|&r| Complex::new(r, 0.0)).collect();
        OperatingPoint {
            ss: SteadyState::dc(Layout::new(self.c), v),
            diode_on,
            switch_on,
            stats,
        }
    }
}

/// How far a threshold switch in state `on` is from agreeing with its control `u`. Without
/// hysteresis a control exactly on the threshold closes the switch, as in ngspice 39 (its SW and
/// CSW loads take a zero hysteresis as a negative one, and a state found "really off" before the
/// first iteration goes to "on in the band"); the amount is then the control's own scale, so the
/// state counts as beyond the tolerance.
fn switch_violation(on: bool, u: f64, von: f64, voff: f64) -> f64 {
    if von == voff && u == von {
        return if on { 0.0 } else { 1.0 + u.abs() };
    }
    if on {
        (voff - u).max(0.0)
    } else {
        (u - von).max(0.0)
    }
}

impl OperatingPoint {
    /// The node voltage `v(n)` at the operating point, V.
    pub fn voltage(&self, n: NodeId) -> f64 {
        self.ss.voltage(n, 0.0)
    }
}
