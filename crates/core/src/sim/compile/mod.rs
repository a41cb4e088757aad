//! The compile step, [`Engine::build`]: its passes in order (voltage-source placement, topology
//! and R-L chains, numbering, the element families' stamps, incidence) and the initial state. The
//! families compile their own elements; this module only calls them in a fixed order.

mod check;
pub(crate) mod driven;
mod forced;
pub(crate) mod incidence;
mod numbering;
mod sources;
pub(crate) mod stamps;
pub(crate) mod topology;

use super::kernel::Kernel;
use super::profile::Prof;
use super::state::State;
use super::switching::Factorisation;
use super::{Engine, RunStats, SimOptions, StepErr};
use crate::circuit::ElementKind;
use crate::elements::branch::{compile_resistor, Derived, RlBranches};
use crate::elements::capacitor::Capacitors;
use crate::elements::coupled::{self, CoupledGroups, GroupSpec, TransformerSpec};
use crate::elements::line::Lines;
use crate::elements::nonlinear::Nonlinear;
use crate::elements::saturable::Saturables;
use crate::elements::source::{
    compile_controlled, compile_mna_source, ControlRef, CurrentSource, KnownNodes, MnaBranch,
    Sources,
};
use crate::elements::supernode::Supernodes;
use crate::elements::switch::Switches;
use crate::elements::{Cur, ElemRef};
use crate::{Circuit, Controlled, CoreError, ElementId, NodeId};
use incidence::{for_each_terminal, Families, Incidence};
use numbering::Numbering;
use sources::Placement;
use stamps::{Stamped, Stamper};
use topology::{Chain, AUTO_GROUND_G};

/// The families after the element pass (before the coupled groups' matrices).
struct Compiled {
    /// R-L branches.
    rl: RlBranches,
    /// Capacitors.
    caps: Capacitors,
    /// Switching devices.
    switches: Switches,
    /// Lines.
    lines: Lines,
    /// Nonlinear devices.
    nl: Nonlinear,
    /// Saturable inductors.
    sat: Saturables,
    /// MNA voltage sources.
    mna: Vec<MnaBranch>,
    /// Current sources.
    isrc: Vec<CurrentSource>,
    /// Coupled groups to compile (inductor groups, then transformers).
    specs: Vec<GroupSpec>,
    /// What each element compiled to.
    elem: Vec<ElemRef>,
}

/// The options' range checks.
fn check_options(opts: &SimOptions) -> Result<(), CoreError> {
    let dt = opts.dt;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(CoreError::InvalidOption {
            what: "dt",
            reason: format!("time step must be > 0, got {dt}"),
        });
    }
    if opts.cache_size == 0 {
        return Err(CoreError::InvalidOption {
            what: "cache_size",
            reason: "must be >= 1".into(),
        });
    }
    Ok(())
}

/// The stamper of numbering `num`: a supernode member's row goes to its root's row, its column to
/// the root's column and (times the offset) to the right-hand side.
fn stamper(num: &Numbering) -> Stamper {
    let ng = num.ng;
    let mut row_to: Vec<u32> = (0..=ng as u32).collect();
    let mut col_off: Vec<u32> = vec![u32::MAX; ng + 1];
    for o in &num.off {
        row_to[o.node as usize] = o.root;
        col_off[o.node as usize] = o.val;
    }
    Stamper::new(num.nu, ng, row_to, col_off)
}

/// The element pass: every element not merged into a chain, in element order, compiled by its
/// family (the stamping order is part of the bits).
fn compile_elements(
    c: &Circuit,
    (p, num): (&Placement, &Numbering),
    (coupled, merged): (&[bool], &[bool]),
    st: &mut Stamper,
    dt: f64,
) -> Result<Compiled, CoreError> {
    let elems = &c.elements;
    let m = |n: NodeId| num.node_map[n.index()];
    let mut f = Compiled {
        rl: RlBranches::default(),
        caps: Capacitors::default(),
        switches: Switches::default(),
        lines: Lines::default(),
        nl: Nonlinear::default(),
        sat: Saturables::default(),
        mna: Vec::new(),
        isrc: Vec::new(),
        specs: Vec::new(),
        elem: vec![ElemRef::None; elems.len()],
    };
    f.specs = coupled::inductor_groups(c, coupled, m, &mut f.elem);
    // the branch-current unknown of the voltage source that controls an F, H or W (an MNA source
    // by placement)
    let branch_of = |e: ElementId| {
        (num.nfree + p.mna_src.iter().position(|&k| k == e.index()).unwrap_or(0)) as u32
    };
    for (ei, e) in elems.iter().enumerate() {
        if merged[ei] {
            continue;
        }
        f.elem[ei] = match &e.kind {
            ElementKind::Resistor { a, b, ohm } => compile_resistor(st, (m(*a), m(*b)), *ohm),
            ElementKind::Inductor { a, b, henry, ic } => {
                st.edges.push((m(*a), m(*b)));
                if coupled[ei] {
                    continue;
                }
                let ic = ic.unwrap_or(0.0);
                f.rl.compile_inductor(st, (m(*a), m(*b)), *henry, ic, dt)
            }
            ElementKind::Capacitor { a, b, farad, ic } => {
                let ic = ic.unwrap_or(0.0);
                f.caps.compile(st, (m(*a), m(*b)), *farad, ic, dt)
            }
            ElementKind::Coupling { .. } => continue,
            ElementKind::VoltageSource { pos, neg, .. } => {
                st.edges.push((m(*pos), m(*neg)));
                let src = num.src_index[&ei];
                if let Some(bi) = p.mna_src.iter().position(|&k| k == ei) {
                    let br = (num.nfree + bi) as u32;
                    compile_mna_source(st, &mut f.mna, (m(*pos), m(*neg)), br, src)
                } else if let Some(k) = p.tree.iter().position(|t| t.elem == ei) {
                    ElemRef::OffSrc { k: k as u32 }
                } else if *neg == NodeId::GROUND {
                    ElemRef::KnownSrc {
                        node: m(*pos),
                        sign: 1.0,
                    }
                } else {
                    ElemRef::KnownSrc {
                        node: m(*neg),
                        sign: -1.0,
                    }
                }
            }
            ElementKind::CurrentSource { pos, neg, .. } => {
                let src = num.src_index[&ei];
                let (a, b) = (m(*pos), m(*neg));
                f.isrc.push(CurrentSource { a, b, src });
                ElemRef::Cur(Cur::Isrc { src })
            }
            ElementKind::CurrentSwitch {
                a,
                b,
                vsrc,
                m: sm,
                initially_on,
            } => {
                let ctl = (branch_of(*vsrc), num.ng as u32);
                let k = f
                    .switches
                    .push_controlled(ei, (m(*a), m(*b)), sm, *initially_on, ctl);
                ElemRef::Switch(k)
            }
            ElementKind::TimeSwitch { .. }
            | ElementKind::VoltageSwitch { .. }
            | ElementKind::GateSwitch { .. }
            | ElementKind::Diode { .. }
            | ElementKind::IgbtDiode { .. } => match f.switches.compile(ei, &e.kind, m) {
                Some(r) => r,
                None => continue,
            },
            ElementKind::Transformer {
                windings,
                rm,
                lm,
                mid,
            } => {
                let t = TransformerSpec {
                    windings,
                    rm: *rm,
                    lm: *lm,
                    mid: *mid,
                    name: &e.name,
                };
                coupled::compile_transformer(t, m, (st, &mut f.rl, &mut f.specs), dt)
            }
            ElementKind::Controlled { pos, neg, by, gain } => {
                let by = match *by {
                    Controlled::Vcvs { cp, cn } => ControlRef::VoltageOut {
                        br: num.ctrl_branch[&ei],
                        cp: m(cp),
                        cn: m(cn),
                    },
                    Controlled::Ccvs { vsrc } => ControlRef::CurrentOut {
                        br: num.ctrl_branch[&ei],
                        ctl: branch_of(vsrc),
                    },
                    Controlled::Vccs { cp, cn } => ControlRef::Vccs {
                        cp: m(cp),
                        cn: m(cn),
                    },
                    Controlled::Cccs { vsrc } => ControlRef::Cccs {
                        ctl: branch_of(vsrc),
                    },
                };
                compile_controlled(st, (m(*pos), m(*neg)), by, *gain)
            }
            ElementKind::CoupledRl { a, b, r, l } => {
                let ports = (
                    a.iter().map(|n| m(*n)).collect(),
                    b.iter().map(|n| m(*n)).collect(),
                );
                coupled::compile_coupled_rl(&e.name, ports, (r, l), st, &mut f.specs)
            }
            ElementKind::Line { ends, refs, model } => {
                let ports: Vec<(u32, u32)> = ends
                    .iter()
                    .zip(refs)
                    .flat_map(|(e, r)| e.iter().map(move |n| (m(*n), m(*r))))
                    .collect();
                f.lines
                    .compile(st, (&e.name, model), &ports, |i| num.solved_row(i), dt)?
            }
            ElementKind::Nonlinear { a, b, dev } => {
                ElemRef::Cur(Cur::Nl(f.nl.compile(st, ei, (m(*a), m(*b)), dev, &m)))
            }
            ElementKind::SaturableInductor { a, b, curve, phi0 } => {
                let ab = (ei, (m(*a), m(*b)));
                f.sat
                    .compile(st, ab, (curve, *phi0), |i| num.solved_row(i), dt)
            }
        };
    }
    Ok(f)
}

/// The merged chains as single branches (after the element pass), their members' `elem` entries
/// and the derivations of their inner nodes; returns the chains' currents with their ends.
fn compile_chains(
    chains: &[Chain],
    node_map: &[u32],
    (st, rl, elem): (&mut Stamper, &mut RlBranches, &mut [ElemRef]),
    derived: &mut [Option<Derived>],
    dt: f64,
) -> Vec<(u32, u32, Cur)> {
    let mut chain_curs: Vec<(u32, u32, Cur)> = Vec::new();
    for ch in chains {
        let (a, b) = (node_map[ch.a], node_map[ch.b]);
        let cur = if ch.l == 0.0 {
            st.conductance(a, b, 1.0 / ch.r);
            Cur::Res {
                a,
                b,
                g: 1.0 / ch.r,
            }
        } else {
            rl.compile_rl(st, (a, b), (ch.r, ch.l), ch.ic, dt)
        };
        st.edges.push((a, b));
        chain_curs.push((a, b, cur));
        for &(e, sign) in &ch.elems {
            elem[e] = ElemRef::Chain { cur, sign };
        }
        for inn in &ch.inner {
            let lfrac = if ch.l > 0.0 { inn.l_before / ch.l } else { 0.0 };
            derived[inn.node] = Some(Derived {
                a,
                b,
                cur,
                r_before: inn.r_before,
                lfrac,
                r: ch.r,
            });
        }
    }
    chain_curs
}

/// The series chains to merge and what they change.
struct ChainPlan {
    /// The chains.
    chains: Vec<Chain>,
    /// Per element: a coupled inductor (never merged).
    coupled: Vec<bool>,
    /// Per circuit node: an inner node of a chain.
    eliminated: Vec<bool>,
    /// Per element: a member of a chain.
    merged: Vec<bool>,
}

/// The chains of `c` to merge (none without `merge_series`), the nodes they eliminate and the
/// elements they absorb, and the coupled inductors.
fn chains(c: &Circuit, p: &Placement, auto_ground: &[usize], merge_series: bool) -> ChainPlan {
    let elems = &c.elements;
    let mut coupled = vec![false; elems.len()];
    for e in elems {
        if let ElementKind::Coupling { l1, l2, .. } = &e.kind {
            coupled[l1.index()] = true;
            coupled[l2.index()] = true;
        }
    }
    let mut keep: Vec<bool> = p.known_of.iter().map(|k| k.is_some()).collect();
    for &n in auto_ground {
        keep[n] = true;
    }
    let chains = if merge_series {
        topology::find_chains(c, &keep, &coupled)
    } else {
        Vec::new()
    };
    let mut eliminated = vec![false; c.node_names.len()];
    let mut merged = vec![false; elems.len()];
    for ch in &chains {
        for inn in &ch.inner {
            eliminated[inn.node] = true;
        }
        for &(e, _) in &ch.elems {
            merged[e] = true;
        }
    }
    ChainPlan {
        chains,
        coupled,
        eliminated,
        merged,
    }
}

/// The branch currents leaving each known node and each supernode member, and the members'
/// children.
fn source_incidence(
    c: &Circuit,
    (num, p): (&Numbering, &Placement),
    (f, elem): (&Families<'_>, &[ElemRef]),
    (chain_curs, auto_ground): (&[(u32, u32, Cur)], &[usize]),
) -> (KnownNodes, Supernodes) {
    let (ng, off) = (num.ng, &num.off);
    let mut known_inc: Vec<Vec<(Cur, f64)>> = vec![Vec::new(); num.known.len()];
    let mut off_inc: Vec<Vec<(Cur, f64)>> = vec![Vec::new(); off.len()];
    let mut off_children: Vec<Vec<u32>> = vec![Vec::new(); off.len()];
    for (k, t) in p.tree.iter().enumerate() {
        if let Some(pk) = p.off_of[t.parent] {
            off_children[pk].push(k as u32);
        }
    }
    {
        let off_first = off.first().map(|o| o.node).unwrap_or(u32::MAX);
        let noff = off.len() as u32;
        let mut add = |node: u32, cur: Cur, sign: f64| {
            let k = num.known_pos[node as usize];
            if k != u32::MAX {
                known_inc[k as usize].push((cur, sign));
            } else if node >= off_first && node < off_first + noff {
                off_inc[(node - off_first) as usize].push((cur, sign));
            }
        };
        let m = |n: NodeId| num.node_map[n.index()];
        let src_nodes = |ei: usize| match &c.elements[ei].kind {
            ElementKind::VoltageSource { pos, neg, .. }
            | ElementKind::CurrentSource { pos, neg, .. }
            | ElementKind::Controlled { pos, neg, .. } => (m(*pos), m(*neg)),
            _ => (0, 0),
        };
        for_each_terminal(elem, f, src_nodes, &mut add);
        for &(a, b, cu) in chain_curs {
            add(a, cu, 1.0);
            add(b, cu, -1.0);
        }
        for &n in auto_ground {
            let a = num.node_map[n];
            let g = AUTO_GROUND_G;
            add(a, Cur::Res { a, b: ng as u32, g }, 1.0);
        }
    }
    let known = KnownNodes {
        list: num.known.clone(),
        pos: num.known_pos.clone(),
        inc: known_inc,
    };
    let supernodes = Supernodes {
        members: off.clone(),
        inc: off_inc,
        children: off_children,
        offvals: num.offval0 as u32..(num.offval0 + off.len()) as u32,
    };
    (known, supernodes)
}

/// The connected parts of the solved block of `p` (entries of every switching state): their
/// number and the size of the largest.
fn subnetworks(p: &crate::solver::Pattern) -> (u64, u64) {
    let mut uf = crate::sim::dense::Uf::new(p.n);
    for c in 0..p.n {
        for &r in &p.row_idx[p.col_ptr[c]..p.col_ptr[c + 1]] {
            uf.union(r, c);
        }
    }
    let mut size = vec![0u64; p.n];
    for i in 0..p.n {
        size[uf.find(i)] += 1;
    }
    let count = size.iter().filter(|&&s| s > 0).count() as u64;
    (count, size.iter().copied().max().unwrap_or(0))
}

impl Engine {
    /// Compile circuit `c` with options `opts`: the passes in order, then the initial state and a
    /// first factorisation (which catches singular circuits at build time).
    pub(crate) fn build(c: &Circuit, opts: SimOptions) -> Result<Engine, CoreError> {
        check_options(&opts)?;
        let (dt, profile) = (opts.dt, opts.profile);
        let placement = sources::place(c, opts.supernodes)?;
        let auto_ground = topology::auto_ground(c)?;
        let cp = chains(c, &placement, &auto_ground, opts.merge_series);
        let num = numbering::number(c, &placement, &cp.eliminated);
        let (nu, ng) = (num.nu, num.ng);
        let mut st = stamper(&num);
        // diagonal of every free unknown exists structurally
        for i in 0..num.nfree as u32 {
            st.stamp(i, i, 0.0);
        }
        let mut f = compile_elements(
            c,
            (&placement, &num),
            (&cp.coupled, &cp.merged),
            &mut st,
            dt,
        )?;
        let mut derived: Vec<Option<Derived>> = vec![None; c.node_names.len()];
        let chain_curs = compile_chains(
            &cp.chains,
            &num.node_map,
            (&mut st, &mut f.rl, &mut f.elem),
            &mut derived,
            dt,
        );
        for &n in &auto_ground {
            let a = num.node_map[n];
            st.conductance(a, ng as u32, AUTO_GROUND_G);
            st.edges.push((a, ng as u32));
        }
        let fc = check::Families {
            rl: &f.rl,
            caps: &f.caps,
            switches: &f.switches,
            sat: &f.sat,
        };
        check::check_stamps(&fc, &f.elem, |ei| c.elements[ei].name.clone())?;
        let groups = CoupledGroups::compile(&f.specs, &mut st, dt)?;
        f.switches.finish(&mut st);
        f.sat.finish();
        f.lines.finish();
        let Stamped {
            pattern,
            base_vals,
            edges,
        } = st.finish(&num.names)?;
        let fam = Families {
            rl: &f.rl,
            caps: &f.caps,
            groups: &groups,
            switches: &f.switches,
            lines: &f.lines,
            nl: &f.nl,
            sat: &f.sat,
        };
        let (known, supernodes) = source_incidence(
            c,
            (&num, &placement),
            (&fam, &f.elem),
            (&chain_curs, &auto_ground),
        );
        let inc = Incidence::new(nu, ng, &supernodes.members, (&f.rl, &f.caps, &groups));
        let (subnetworks, largest_subnetwork) = subnetworks(&pattern);
        let ntot = ng + 1;
        let state = State {
            x: vec![0.0; ntot],
            rl_i: f.rl.ic.clone(),
            cap_i: vec![0.0; f.caps.len()],
            cap_v: f.caps.ic.clone(),
            grp_i: groups.ic.clone(),
            ln_i: vec![0.0; f.lines.mode_ends()],
            nl_v: vec![0.0; f.nl.len()],
            nl_i: vec![0.0; f.nl.len()],
            nl_e: vec![0.0; f.nl.len()],
            // (the charge at zero voltage is 0)
            nl_q: vec![0.0; if f.nl.has_charge() { f.nl.len() } else { 0 }],
            nl_iq: vec![0.0; if f.nl.has_charge() { f.nl.len() } else { 0 }],
            sat_i: f.sat.i0.clone(),
            sat_v: vec![0.0; f.sat.len()],
            dd_x: vec![0.0; f.nl.ddts()],
            ih: vec![0.0; f.rl.len() + f.caps.len() + groups.ports()],
            ih_ok: false,
        };
        // the factorisation's key: the switches' words, then one word per saturable inductor
        let nwords = f.switches.key.len() + f.sat.len();
        let driven = driven::driven_switches(c, &f.elem);
        let nl = super::newton::Newton::new(f.nl, ntot, nwords);
        let driven: Vec<_> = driven
            .into_iter()
            .filter(|d| nl.is_algebraic_behav(d.dev as usize))
            .collect();
        let mut eng = Engine {
            t: 0.0,
            dt,
            step: 0,
            // the first step always starts with two backward-Euler half steps (no valid history at t = 0)
            damp_left: 2,
            fact: Factorisation::new(pattern, base_vals, edges, opts.cache_size, nwords),
            opts,
            node_map: num.node_map,
            derived,
            names: num.names,
            elem_names: c.elements.iter().map(|e| e.name.clone()).collect(),
            nu,
            nfree: num.nfree,
            ng,
            rl: f.rl,
            caps: f.caps,
            groups,
            sources: Sources::new(num.src_w, dt),
            known,
            mna: f.mna,
            isrc: f.isrc,
            supernodes,
            switches: f.switches,
            driven,
            lines: f.lines,
            nl,
            sat: f.sat,
            inc,
            next: Box::new(state.clone()),
            tmp: Box::new(state.clone()),
            cur: Box::new(state),
            inj: vec![0.0; ntot],
            ysc: vec![0.0; nu],
            elem: f.elem,
            ctrl_err: None,
            tape: Default::default(),
            stats: RunStats {
                subnetworks,
                largest_subnetwork,
                ..RunStats::default()
            },
            prof: Prof::new(profile),
            started: false,
            steady_started: false,
            kern: Kernel::default(),
        };
        eng.kern = Kernel::of(&eng);
        // the corners of the sources that force a storage element are damped as the switching
        // events are, or not at all
        let damped = if eng.opts.damping == super::Damping::Cda {
            forced::damped_sources(c, &auto_ground)
        } else {
            Vec::new()
        };
        eng.sources.keep_corners(&damped, dt);
        eng.init()?;
        Ok(eng)
    }

    /// The initial known voltages and offsets and a first factorisation, then the column order.
    fn init(&mut self) -> Result<(), CoreError> {
        self.sources.eval(0.0, Some(0), self.dt);
        self.known.set(&self.sources.val, &mut self.cur.x);
        self.supernodes.init(&self.sources.val, &mut self.cur.x);
        self.lines.record(0, &self.cur.x, &self.cur.ln_i, true);
        self.ensure_factor()
            .map_err(|StepErr::Singular(nodes)| CoreError::Singular { nodes })?;
        self.choose_ordering();
        Ok(())
    }
}
