//! Compile pass 2, topology: connectivity with every switch conducting (floating nodes are
//! errors, islands coupled only magnetically are auto-grounded) and the series R-L chains through
//! otherwise unconnected nodes that are simulated as single branches. No stamps, no values.

use std::collections::HashMap;

use crate::circuit::ElementKind;
use crate::sim::dense::Uf;
use crate::{Circuit, CoreError};

/// One node per island (galvanically separate, magnetically coupled to the rest) to be tied to
/// ground by [`AUTO_GROUND_G`]; floating nodes are an error.
pub(crate) fn auto_ground(c: &Circuit) -> Result<Vec<usize>, CoreError> {
    let nn_all = c.node_names.len();
    let elems = &c.elements;
    let mut galv = Uf::new(nn_all);
    let mut mag_links: Vec<(usize, usize)> = Vec::new();
    let mut edge_nodes: Vec<(usize, usize)> = Vec::new();
    for e in elems {
        match &e.kind {
            ElementKind::Resistor { a, b, .. }
            | ElementKind::Inductor { a, b, .. }
            | ElementKind::SaturableInductor { a, b, .. }
            | ElementKind::Capacitor { a, b, .. }
            | ElementKind::VoltageSource { pos: a, neg: b, .. }
            | ElementKind::TimeSwitch { a, b, .. }
            | ElementKind::VoltageSwitch { a, b, .. }
            | ElementKind::CurrentSwitch { a, b, .. }
            | ElementKind::GateSwitch { a, b, .. }
            | ElementKind::Nonlinear { a, b, .. }
            | ElementKind::Diode {
                anode: a,
                cathode: b,
                ..
            }
            | ElementKind::IgbtDiode {
                collector: a,
                emitter: b,
                ..
            } => edge_nodes.push((a.index(), b.index())),
            ElementKind::Transformer { windings, mid, .. } => {
                edge_nodes.push((windings[0].pos.index(), mid.index()));
                edge_nodes.push((mid.index(), windings[0].neg.index()));
                for w in &windings[1..] {
                    edge_nodes.push((w.pos.index(), w.neg.index()));
                    mag_links.push((mid.index(), w.pos.index()));
                }
            }
            // E and H outputs are voltage sources; G and F outputs and all controls conduct nothing
            ElementKind::Controlled {
                pos,
                neg,
                by: crate::Controlled::Vcvs { .. } | crate::Controlled::Ccvs { .. },
                ..
            } => edge_nodes.push((pos.index(), neg.index())),
            ElementKind::CoupledRl { a, b, .. } => {
                edge_nodes.extend(a.iter().zip(b).map(|(a, b)| (a.index(), b.index())));
            }
            // each end conducts to its reference; the ends are coupled only through the waves
            ElementKind::Line { ends, refs, .. } => {
                for (e, r) in ends.iter().zip(refs) {
                    edge_nodes.extend(e.iter().map(|n| (n.index(), r.index())));
                }
                for (a, b) in ends[0].iter().zip(&ends[1]) {
                    mag_links.push((a.index(), b.index()));
                }
            }
            _ => {}
        }
    }
    for &(a, b) in &edge_nodes {
        galv.union(a, b);
    }
    let mut magn = Uf::new(nn_all);
    for &(a, b) in edge_nodes.iter().chain(&mag_links) {
        magn.union(a, b);
    }
    let mut auto_ground: Vec<usize> = Vec::new();
    let mut floating: Vec<String> = Vec::new();
    let groot = galv.find(0);
    let mroot = magn.find(0);
    let mut seen_island: HashMap<usize, ()> = HashMap::new();
    for n in 1..nn_all {
        let r = galv.find(n);
        if r == groot {
            continue;
        }
        if magn.find(n) == mroot {
            if seen_island.insert(r, ()).is_none() {
                auto_ground.push(n);
            }
        } else {
            floating.push(c.node_names[n].clone());
        }
    }
    if !floating.is_empty() {
        return Err(CoreError::FloatingNodes { nodes: floating });
    }
    Ok(auto_ground)
}

/// Auto-ground conductance for islands coupled to the rest only magnetically, S.
pub(crate) const AUTO_GROUND_G: f64 = 1e-8;

/// A series chain of resistors and uncoupled inductors through nodes that touch nothing else; it is
/// simulated as one R-L branch from `a` to `b` and its inner node voltages are derived.
pub(crate) struct Chain {
    /// End a (circuit node).
    pub a: usize,
    /// End b (circuit node).
    pub b: usize,
    /// (element, +1 if oriented a->b along the chain).
    pub elems: Vec<(usize, f64)>,
    /// The inner nodes from a to b.
    pub inner: Vec<InnerNode>,
    /// Total resistance, ohm.
    pub r: f64,
    /// Total inductance, H.
    pub l: f64,
    /// Initial current a -> b, A.
    pub ic: f64,
}

/// An inner node of a chain.
#[derive(Debug, Clone, Copy)]
pub(crate) struct InnerNode {
    /// The node (circuit index).
    pub node: usize,
    /// Resistance between the chain's end a and the node, ohm.
    pub r_before: f64,
    /// Inductance between the chain's end a and the node, H.
    pub l_before: f64,
}

type ChainEnds = (usize, usize, f64, f64, Option<f64>);

pub(crate) fn find_chains(c: &Circuit, keep: &[bool], coupled: &[bool]) -> Vec<Chain> {
    let elems = &c.elements;
    let nn = c.node_names.len();
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); nn];
    for (ei, e) in elems.iter().enumerate() {
        for n in e.kind.nodes() {
            adj[n].push(ei);
        }
    }
    let ends = |ei: usize| -> Option<ChainEnds> {
        match &elems[ei].kind {
            ElementKind::Resistor { a, b, ohm } => Some((a.index(), b.index(), *ohm, 0.0, None)),
            ElementKind::Inductor { a, b, henry, ic } if !coupled[ei] => {
                Some((a.index(), b.index(), 0.0, *henry, *ic))
            }
            _ => None,
        }
    };
    let candidate = |n: usize| -> bool {
        n != 0
            && !keep[n]
            && adj[n].len() == 2
            && adj[n][0] != adj[n][1]
            && ends(adj[n][0]).is_some()
            && ends(adj[n][1]).is_some()
    };
    let other_at = |n: usize, e: usize| if adj[n][0] == e { adj[n][1] } else { adj[n][0] };
    let mut visited = vec![false; elems.len()];
    let mut chains = Vec::new();
    for ei in 0..elems.len() {
        let Some((p, q, ..)) = ends(ei) else { continue };
        if visited[ei] || (!candidate(p) && !candidate(q)) {
            continue;
        }
        // walk back through p to the chain end
        let (mut e, mut n) = (ei, p);
        let mut steps = 0;
        while candidate(n) && steps <= elems.len() {
            e = other_at(n, e);
            let (ep, eq, ..) = ends(e).expect("chainable");
            n = if ep == n { eq } else { ep };
            steps += 1;
        }
        if steps > elems.len() {
            visited[ei] = true;
            continue;
        }
        let a = n;
        let mut ch = Chain {
            a,
            b: a,
            elems: vec![],
            inner: vec![],
            r: 0.0,
            l: 0.0,
            ic: 0.0,
        };
        let mut ic: Option<f64> = None;
        let mut ok = true;
        let mut cur = a;
        loop {
            let (ep, eq, r, l, eic) = ends(e).expect("chainable");
            let (sign, next) = if ep == cur { (1.0, eq) } else { (-1.0, ep) };
            visited[e] = true;
            ch.elems.push((e, sign));
            ch.r += r;
            ch.l += l;
            if l > 0.0 {
                let v = eic.unwrap_or(0.0) * sign;
                match ic {
                    None => ic = Some(v),
                    Some(x) if x != v => ok = false,
                    _ => {}
                }
            }
            if !candidate(next) || ch.elems.len() > elems.len() {
                ch.b = next;
                break;
            }
            ch.inner.push(InnerNode {
                node: next,
                r_before: ch.r,
                l_before: ch.l,
            });
            e = other_at(next, e);
            cur = next;
        }
        ch.ic = ic.unwrap_or(0.0);
        if ok && ch.a != ch.b && !ch.inner.is_empty() {
            chains.push(ch);
        }
    }
    chains
}
