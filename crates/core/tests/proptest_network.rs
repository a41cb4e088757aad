//! Property tests of the engine on random networks: random passive RLC networks with sources agree
//! with an independent dense MNA solve (nalgebra LU) of the same trapezoidal discretisation and
//! conserve energy exactly in the discrete sense; random gate sequences on a switched network agree
//! at every step with a dense reference that rebuilds its matrix from scratch at every step, so the
//! factorisation cache (also with evictions) can never serve a stale matrix.
//!
//! The reference is written from `docs/models.md` only: unknowns are all non-ground node voltages and
//! one branch current per voltage source (grounded sources are *not* eliminated, series chains are *not*
//! merged), the first step and the step after every switching change (with CDA) are two backward-Euler
//! half steps, all other steps are trapezoidal with step `dt`.

use emt_core::{
    Circuit, ControlIo, Controller, Damping, ElementId, NodeId, Probe, SimOptions, Simulation,
    SwitchModel, VecSink, Waveform,
};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

/// Relative tolerance of the engine against the dense reference (sparse vs dense LU round-off on
/// matrices whose conductances span at most about 6 decades).
const REL_TOL_REFERENCE: f64 = 1e-7;
/// Relative tolerance of the discrete energy balance (exact for the trapezoidal rule up to round-off).
const REL_TOL_ENERGY: f64 = 1e-8;

#[derive(Debug, Clone, Copy)]
enum Kind {
    R(f64),
    L(f64),
    C(f64),
    /// Gate switch number `k` (index into the gate sequence bits).
    Sw(usize),
}

#[derive(Debug, Clone, Copy)]
struct Branch {
    a: usize,
    b: usize,
    kind: Kind,
}

/// A sine source: value `va * sin(2 pi f t + phase)` (+ `vo`).
#[derive(Debug, Clone, Copy)]
struct Sine {
    vo: f64,
    va: f64,
    freq: f64,
    phase_deg: f64,
}

impl Sine {
    fn value(&self, t: f64) -> f64 {
        self.vo
            + self.va
                * (2.0 * std::f64::consts::PI * self.freq * t + self.phase_deg.to_radians()).sin()
    }
    fn waveform(&self) -> Waveform {
        Waveform::Sin {
            vo: self.vo,
            va: self.va,
            freq: self.freq,
            td: 0.0,
            theta: 0.0,
            phase_deg: self.phase_deg,
        }
    }
}

#[derive(Debug, Clone)]
struct Net {
    /// Number of non-ground nodes (node 0 is ground).
    n: usize,
    branches: Vec<Branch>,
    /// Voltage sources (pos, neg, waveform); the first one is grounded at node 1.
    vsrc: Vec<(usize, usize, Sine)>,
    /// Current sources (pos, neg, waveform): the current flows pos -> through the source -> neg.
    isrc: Vec<(usize, usize, Sine)>,
    /// Switch on / off resistance, ohm.
    ron: f64,
    roff: f64,
    dt: f64,
}

fn sine() -> impl Strategy<Value = Sine> {
    (
        -5.0..5.0f64,
        1.0..100.0f64,
        20.0..500.0f64,
        -180.0..180.0f64,
    )
        .prop_map(|(vo, va, freq, phase_deg)| Sine {
            vo,
            va,
            freq,
            phase_deg,
        })
}

fn passive(allow_c: bool) -> impl Strategy<Value = Kind> {
    let r = (1.0..100.0f64).prop_map(Kind::R);
    let l = (1e-3..1e-1f64).prop_map(Kind::L);
    let c = (1e-6..1e-4f64).prop_map(Kind::C);
    if allow_c {
        prop_oneof![r, l, c].boxed()
    } else {
        prop_oneof![r, l].boxed()
    }
}

/// A random connected network: a spanning tree of resistors/inductors (every node has a DC path to
/// ground), extra R/L/C branches, one grounded sine voltage source at node 1, optionally a floating
/// voltage source, 0-2 current sources and `switches` gate switches.
fn net(switches: usize) -> impl Strategy<Value = Net> {
    (2usize..6).prop_flat_map(move |n| {
        let tree = (1..=n)
            .map(|i| (0..i, passive(false)).prop_map(move |(j, kind)| Branch { a: i, b: j, kind }))
            .collect::<Vec<_>>();
        let extra = prop::collection::vec(
            (0..=n, 0..=n, passive(true)).prop_filter_map("self loop", |(a, b, kind)| {
                (a != b).then_some(Branch { a, b, kind })
            }),
            0..6,
        );
        let sw = prop::collection::vec(
            (0..=n, 0..=n).prop_filter("self loop", |(a, b)| a != b),
            switches,
        );
        // a floating source from node a >= 2 to a node 1..a (never parallel to the grounded one)
        let fvs = prop::option::of((2..=n).prop_flat_map(|a| (Just(a), 1..a, sine())));
        let isrc = prop::collection::vec(
            (0..=n, 0..=n, sine()).prop_filter("self loop", |(a, b, _)| a != b),
            0..3,
        );
        (
            tree,
            extra,
            sw,
            sine(),
            fvs,
            isrc,
            1e-3..1.0f64,
            1e4..1e5f64,
            1e-5..5e-5f64,
        )
            .prop_map(move |(tree, extra, sw, vs, fvs, isrc, ron, roff, dt)| {
                let mut branches = tree;
                branches.extend(extra);
                for (k, (a, b)) in sw.into_iter().enumerate() {
                    branches.push(Branch {
                        a,
                        b,
                        kind: Kind::Sw(k),
                    });
                }
                let mut vsrc = vec![(1, 0, vs)];
                vsrc.extend(fvs);
                Net {
                    n,
                    branches,
                    vsrc,
                    isrc,
                    ron,
                    roff,
                    dt,
                }
            })
    })
}

/// Ids of everything built into the engine's circuit.
struct Built {
    nodes: Vec<NodeId>,
    branches: Vec<ElementId>,
    vsrc: Vec<ElementId>,
    isrc: Vec<ElementId>,
    switches: Vec<ElementId>,
}

fn build(net: &Net) -> (Circuit, Built) {
    let mut c = Circuit::new();
    let mut nodes = vec![NodeId::GROUND];
    for i in 1..=net.n {
        nodes.push(c.node(&format!("n{i}")));
    }
    let mut b = Built {
        nodes,
        branches: Vec::new(),
        vsrc: Vec::new(),
        isrc: Vec::new(),
        switches: Vec::new(),
    };
    let m = SwitchModel {
        ron: net.ron,
        roff: net.roff,
    };
    for (k, br) in net.branches.iter().enumerate() {
        let (na, nb) = (b.nodes[br.a], b.nodes[br.b]);
        let id = match br.kind {
            Kind::R(r) => c.add_resistor(&format!("R{k}"), na, nb, r),
            Kind::L(l) => c.add_inductor(&format!("L{k}"), na, nb, l, None),
            Kind::C(cap) => c.add_capacitor(&format!("C{k}"), na, nb, cap, None),
            Kind::Sw(_) => c.add_gate_switch(&format!("S{k}"), na, nb, m),
        }
        .expect("valid element");
        if matches!(br.kind, Kind::Sw(_)) {
            b.switches.push(id);
        }
        b.branches.push(id);
    }
    for (k, (p, q, w)) in net.vsrc.iter().enumerate() {
        let id = c
            .add_voltage_source(&format!("V{k}"), b.nodes[*p], b.nodes[*q], w.waveform())
            .expect("valid source");
        b.vsrc.push(id);
    }
    for (k, (p, q, w)) in net.isrc.iter().enumerate() {
        let id = c
            .add_current_source(&format!("I{k}"), b.nodes[*p], b.nodes[*q], w.waveform())
            .expect("valid source");
        b.isrc.push(id);
    }
    (c, b)
}

/// The dense reference: state at a time point and one (sub)step of the discretised equations.
struct Reference<'a> {
    net: &'a Net,
    /// Node voltages, index 0 = ground.
    v: Vec<f64>,
    /// Branch currents a -> b (inductors and capacitors; others unused).
    i: Vec<f64>,
    t: f64,
}

#[derive(Clone, Copy, PartialEq)]
enum Method {
    Trap,
    BeHalf,
}

impl<'a> Reference<'a> {
    fn new(net: &'a Net) -> Self {
        Reference {
            net,
            v: vec![0.0; net.n + 1],
            i: vec![0.0; net.branches.len()],
            t: 0.0,
        }
    }

    /// One substep to `t + h` with switch states `gates` (bit k = switch k on). The matrix is built
    /// from scratch every call.
    fn substep(&mut self, h: f64, method: Method, gates: u32) {
        let net = self.net;
        let n = net.n;
        let nv = net.vsrc.len();
        let dim = n + nv;
        let t1 = self.t + h;
        let mut a = DMatrix::<f64>::zeros(dim, dim);
        let mut rhs = DVector::<f64>::zeros(dim);
        let row = |node: usize| node.checked_sub(1);
        let stamp_g = |a: &mut DMatrix<f64>, p: usize, q: usize, g: f64| {
            if let Some(rp) = row(p) {
                a[(rp, rp)] += g;
            }
            if let Some(rq) = row(q) {
                a[(rq, rq)] += g;
            }
            if let (Some(rp), Some(rq)) = (row(p), row(q)) {
                a[(rp, rq)] -= g;
                a[(rq, rp)] -= g;
            }
        };
        // branch current a->b = g v_ab + ieq
        let mut ieqs = vec![0.0; net.branches.len()];
        let mut gs = vec![0.0; net.branches.len()];
        for (k, br) in net.branches.iter().enumerate() {
            let vab = self.v[br.a] - self.v[br.b];
            let (g, ieq) = match (br.kind, method) {
                (Kind::R(r), _) => (1.0 / r, 0.0),
                (Kind::Sw(s), _) => {
                    let on = gates >> s & 1 == 1;
                    (1.0 / if on { net.ron } else { net.roff }, 0.0)
                }
                (Kind::L(l), Method::Trap) => {
                    let g = h / (2.0 * l);
                    (g, self.i[k] + g * vab)
                }
                (Kind::L(l), Method::BeHalf) => (h / l, self.i[k]),
                (Kind::C(c), Method::Trap) => {
                    let g = 2.0 * c / h;
                    (g, -(g * vab + self.i[k]))
                }
                (Kind::C(c), Method::BeHalf) => {
                    let g = c / h;
                    (g, -g * vab)
                }
            };
            gs[k] = g;
            ieqs[k] = ieq;
            stamp_g(&mut a, br.a, br.b, g);
            if let Some(ra) = row(br.a) {
                rhs[ra] -= ieq;
            }
            if let Some(rb) = row(br.b) {
                rhs[rb] += ieq;
            }
        }
        for (p, q, w) in &net.isrc {
            let val = w.value(t1);
            if let Some(rp) = row(*p) {
                rhs[rp] -= val;
            }
            if let Some(rq) = row(*q) {
                rhs[rq] += val;
            }
        }
        for (k, (p, q, w)) in net.vsrc.iter().enumerate() {
            let r = n + k;
            if let Some(rp) = row(*p) {
                a[(rp, r)] += 1.0;
                a[(r, rp)] += 1.0;
            }
            if let Some(rq) = row(*q) {
                a[(rq, r)] -= 1.0;
                a[(r, rq)] -= 1.0;
            }
            rhs[r] = w.value(t1);
        }
        let x = a.lu().solve(&rhs).expect("reference matrix is regular");
        for node in 1..=n {
            self.v[node] = x[node - 1];
        }
        for (k, br) in net.branches.iter().enumerate() {
            if matches!(br.kind, Kind::L(_) | Kind::C(_)) {
                self.i[k] = gs[k] * (self.v[br.a] - self.v[br.b]) + ieqs[k];
            }
        }
        self.t = t1;
    }
}

/// A controller that applies `seq[k]` (bit j = gate j) at time k*dt.
struct GateSeq {
    seq: Vec<u32>,
    gates: Vec<ElementId>,
    dt: f64,
}

impl Controller for GateSeq {
    fn update(&mut self, t: f64, io: &mut ControlIo<'_>) {
        let k = (t / self.dt).round() as usize;
        if let Some(&bits) = self.seq.get(k) {
            for (j, &e) in self.gates.iter().enumerate() {
                io.set_gate(e, bits >> j & 1 == 1, None);
            }
        }
    }
}

/// Compare the engine with the reference at every grid step; returns Err(description) on mismatch.
fn compare(net: &Net, seq: &[u32], opts: SimOptions) -> Result<(), TestCaseError> {
    let steps = seq.len();
    let (c, b) = build(net);
    let dt = opts.dt;
    let cda = opts.damping == Damping::Cda;
    let mut sim =
        Simulation::new(c, opts).map_err(|e| TestCaseError::fail(format!("build: {e}")))?;
    for node in &b.nodes[1..] {
        sim.add_probe(Probe::Voltage(*node, NodeId::GROUND))
            .unwrap();
    }
    for id in &b.branches {
        sim.add_probe(Probe::Current(*id)).unwrap();
    }
    let mut ctl = GateSeq {
        seq: seq.to_vec(),
        gates: b.switches.clone(),
        dt,
    };
    let mut sink = VecSink::new();
    sim.run(steps as f64 * dt, &mut [&mut ctl], &mut sink)
        .map_err(|e| TestCaseError::fail(format!("run: {e}")))?;
    prop_assert_eq!(sink.t.len(), steps + 1);

    let mut r = Reference::new(net);
    let mut applied = 0u32;
    let mut rows = Vec::with_capacity(steps);
    for (k, &gates) in seq.iter().enumerate() {
        let changed = k == 0 || gates != applied;
        applied = gates;
        if k == 0 || (changed && cda) {
            r.substep(dt / 2.0, Method::BeHalf, gates);
            r.substep(dt / 2.0, Method::BeHalf, gates);
        } else {
            r.substep(dt, Method::Trap, gates);
        }
        // the grid time is k*dt exactly in the engine; keep the reference on the same grid
        r.t = (k + 1) as f64 * dt;
        let mut vals = r.v[1..].to_vec();
        for (j, br) in net.branches.iter().enumerate() {
            let i = match br.kind {
                Kind::R(res) => (r.v[br.a] - r.v[br.b]) / res,
                Kind::Sw(s) => {
                    let on = gates >> s & 1 == 1;
                    (r.v[br.a] - r.v[br.b]) / if on { net.ron } else { net.roff }
                }
                _ => r.i[j],
            };
            vals.push(i);
        }
        rows.push(vals);
    }
    let ncol = rows[0].len();
    for col in 0..ncol {
        let scale = rows.iter().map(|r| r[col].abs()).fold(0.0, f64::max);
        let kind_scale = if col < net.n {
            rows.iter()
                .flat_map(|r| r[..net.n].iter())
                .map(|v| v.abs())
                .fold(0.0, f64::max)
        } else {
            rows.iter()
                .flat_map(|r| r[net.n..].iter())
                .map(|v| v.abs())
                .fold(0.0, f64::max)
        };
        let tol = REL_TOL_REFERENCE * scale.max(kind_scale).max(1e-12);
        for (k, row) in rows.iter().enumerate() {
            let got = sink.values[col][k + 1];
            prop_assert!(
                (got - row[col]).abs() <= tol,
                "step {} (t = {} s), column {}: engine {} vs reference {} (tol {}, gates {:b})",
                k + 1,
                (k + 1) as f64 * dt,
                col,
                got,
                row[col],
                tol,
                seq[k]
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Random RLC networks with sources: the engine equals the dense trapezoidal reference.
    #[test]
    fn rlc_matches_dense_reference(net in net(0), steps in 20usize..200) {
        let mut opts = SimOptions::new(net.dt);
        opts.damping = if steps % 2 == 0 { Damping::Cda } else { Damping::None };
        compare(&net, &vec![0; steps], opts)?;
    }

    /// Random RLC networks: from step 1 on (consistent state), the energy delivered by the sources
    /// equals the change of stored energy plus the resistive losses (the trapezoidal rule conserves
    /// the discrete energy exactly), and is at least the change of stored energy (passivity).
    #[test]
    fn rlc_conserves_energy(net in net(0), steps in 20usize..300) {
        let (c, b) = build(&net);
        let mut sim = Simulation::new(c, SimOptions::new(net.dt))
            .map_err(|e| TestCaseError::fail(format!("build: {e}")))?;
        let mut cols = Vec::new();
        for (k, br) in net.branches.iter().enumerate() {
            let v = sim.add_probe(Probe::Voltage(b.nodes[br.a], b.nodes[br.b])).unwrap();
            let i = sim.add_probe(Probe::Current(b.branches[k])).unwrap();
            cols.push((v, i));
        }
        let mut src_cols = Vec::new();
        for (k, (p, q, _)) in net.vsrc.iter().enumerate() {
            let v = sim.add_probe(Probe::Voltage(b.nodes[*p], b.nodes[*q])).unwrap();
            let i = sim.add_probe(Probe::Current(b.vsrc[k])).unwrap();
            src_cols.push((v, i));
        }
        for (k, (p, q, _)) in net.isrc.iter().enumerate() {
            let v = sim.add_probe(Probe::Voltage(b.nodes[*p], b.nodes[*q])).unwrap();
            let i = sim.add_probe(Probe::Current(b.isrc[k])).unwrap();
            src_cols.push((v, i));
        }
        let mut sink = VecSink::new();
        sim.run(steps as f64 * net.dt, &mut [], &mut sink)
            .map_err(|e| TestCaseError::fail(format!("run: {e}")))?;
        let col = |c: usize, k: usize| sink.values[c][k];
        let stored = |k: usize| -> f64 {
            net.branches.iter().zip(&cols).map(|(br, &(v, i))| match br.kind {
                Kind::L(l) => 0.5 * l * col(i, k).powi(2),
                Kind::C(c) => 0.5 * c * col(v, k).powi(2),
                _ => 0.0,
            }).sum()
        };
        let (mut e_src, mut e_loss, mut e_abs) = (0.0, 0.0, 0.0);
        for k in 1..steps {
            let avg = |c: usize| 0.5 * (col(c, k) + col(c, k + 1));
            for &(v, i) in &src_cols {
                // SPICE convention: the source current flows pos -> through the source -> neg,
                // so the delivered power is -v*i.
                let p = -avg(v) * avg(i) * net.dt;
                e_src += p;
                e_abs += p.abs();
            }
            for (br, &(v, i)) in net.branches.iter().zip(&cols) {
                if let Kind::R(_) = br.kind {
                    let p = avg(v) * avg(i) * net.dt;
                    e_loss += p;
                    e_abs += p.abs();
                }
            }
        }
        let d_stored = stored(steps) - stored(1);
        let tol = REL_TOL_ENERGY * (e_abs + stored(steps) + stored(1)).max(1e-30);
        prop_assert!(e_loss >= 0.0, "negative resistive loss {e_loss} J");
        prop_assert!(e_src >= d_stored - tol, "passivity: delivered {e_src} J < stored change {d_stored} J");
        prop_assert!(
            (e_src - d_stored - e_loss).abs() <= tol,
            "energy balance: delivered {e_src} J, stored change {d_stored} J, losses {e_loss} J, residual {} J > tol {tol} J",
            e_src - d_stored - e_loss
        );
    }

    /// Random gate sequences on a switched network, with a small factorisation cache (evictions) and
    /// with or without CDA: every step equals the dense reference rebuilt from scratch at that step.
    #[test]
    fn switching_never_uses_a_stale_factorisation(
        net in net(3),
        seq in prop::collection::vec(0u32..8, 10..120),
        cache_size in 1usize..5,
        cda in any::<bool>(),
    ) {
        let mut opts = SimOptions::new(net.dt);
        opts.cache_size = cache_size;
        opts.damping = if cda { Damping::Cda } else { Damping::None };
        opts.interpolation = false;
        compare(&net, &seq, opts)?;
    }
}
