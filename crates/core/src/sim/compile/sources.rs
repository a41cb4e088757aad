//! Compile pass 1, voltage-source placement: grounded sources fix known nodes, sources in
//! components without ground become supernodes (a breadth-first tree per component), the rest
//! are MNA branches; loops of sources are errors. Topology only: no stamps, no values.

use crate::circuit::ElementKind;
use crate::sim::dense::Uf;
use crate::{Circuit, Controlled, CoreError, NodeId};

/// A supernode member before numbering: its node, its parent, its source element and the sign
/// (+1 if the node is the source's positive terminal).
#[derive(Debug, Clone, Copy)]
pub(crate) struct TreeEdge {
    /// The member node (circuit index).
    pub node: usize,
    /// Its parent (circuit index).
    pub parent: usize,
    /// The source element between them.
    pub elem: usize,
    /// +1 if `node` is the source's positive terminal, -1 if its negative one.
    pub sign: f64,
}

/// Where each voltage source went.
pub(crate) struct Placement {
    /// Per circuit node: the grounded source fixing it (element index, sign).
    pub known_of: Vec<Option<(usize, f64)>>,
    /// Sources solved by MNA, in element order.
    pub mna_src: Vec<usize>,
    /// Supernode members in topological order (parents first).
    pub tree: Vec<TreeEdge>,
    /// Per circuit node: its position in `tree`.
    pub off_of: Vec<Option<usize>>,
}

/// Place the voltage sources of `c` (supernodes only with `supernodes`).
pub(crate) fn place(c: &Circuit, supernodes: bool) -> Result<Placement, CoreError> {
    let nn_all = c.node_names.len();
    let elems = &c.elements;
    let mut known_of: Vec<Option<(usize, f64)>> = vec![None; nn_all]; // (element index, sign)
    let mut mna_src: Vec<usize> = Vec::new();
    let mut uf = Uf::new(nn_all);
    let mut vs_members: Vec<usize> = Vec::new();
    // the sources whose currents control F and H sources: MNA branches (their current an unknown)
    let mut controls = vec![false; elems.len()];
    for e in elems {
        if let ElementKind::Controlled {
            by: Controlled::Cccs { vsrc } | Controlled::Ccvs { vsrc },
            ..
        } = &e.kind
        {
            controls[vsrc.index()] = true;
        }
        if let ElementKind::CurrentSwitch { vsrc, .. } = &e.kind {
            controls[vsrc.index()] = true;
        }
    }
    for (ei, e) in elems.iter().enumerate() {
        if let ElementKind::VoltageSource { pos, neg, .. } = &e.kind {
            if !uf.union(pos.index(), neg.index()) {
                let root = uf.find(pos.index());
                let mut names: Vec<String> = vs_members
                    .iter()
                    .filter(|&&k| match &elems[k].kind {
                        ElementKind::VoltageSource { pos, .. } => uf.find(pos.index()) == root,
                        _ => false,
                    })
                    .map(|&k| elems[k].name.clone())
                    .collect();
                names.push(e.name.clone());
                return Err(CoreError::VoltageSourceLoop { elements: names });
            }
            vs_members.push(ei);
            if controls[ei] {
                mna_src.push(ei);
            } else if *neg == NodeId::GROUND && known_of[pos.index()].is_none() {
                known_of[pos.index()] = Some((ei, 1.0));
            } else if *pos == NodeId::GROUND && known_of[neg.index()].is_none() {
                known_of[neg.index()] = Some((ei, -1.0));
            } else {
                mna_src.push(ei);
            }
        }
    }
    let tree = if supernodes {
        supernode_tree(c, &mut uf, &mut mna_src, &controls)
    } else {
        Vec::new()
    };
    let mut off_of: Vec<Option<usize>> = vec![None; nn_all]; // position in the tree
    for (k, t) in tree.iter().enumerate() {
        off_of[t.node] = Some(k);
    }
    Ok(Placement {
        known_of,
        mna_src,
        tree,
        off_of,
    })
}

/// Sources in components of the source graph without ground become supernodes (removed from
/// `mna_src`): the component's lowest node is the root, every other node hangs off its parent by
/// one source (breadth-first, sources in element order).
fn supernode_tree(
    c: &Circuit,
    uf: &mut Uf,
    mna_src: &mut Vec<usize>,
    controls: &[bool],
) -> Vec<TreeEdge> {
    let elems = &c.elements;
    let nn_all = c.node_names.len();
    let mut off_tree = Vec::new();
    let g0 = uf.find(0);
    let floating: Vec<usize> = mna_src
        .iter()
        .copied()
        .filter(|&ei| match &elems[ei].kind {
            ElementKind::VoltageSource { pos, .. } => !controls[ei] && uf.find(pos.index()) != g0,
            _ => false,
        })
        .collect();
    mna_src.retain(|ei| !floating.contains(ei));
    let ends = |ei: usize| match &elems[ei].kind {
        ElementKind::VoltageSource { pos, neg, .. } => (pos.index(), neg.index()),
        _ => (0, 0),
    };
    let mut placed = vec![false; nn_all];
    let mut used = vec![false; elems.len()];
    let mut roots: Vec<usize> = floating
        .iter()
        .flat_map(|&ei| {
            let (p, n) = ends(ei);
            [p, n]
        })
        .collect();
    roots.sort_unstable();
    for r in roots {
        if placed[r] {
            continue;
        }
        placed[r] = true;
        let mut queue = vec![r];
        let mut qi = 0;
        while qi < queue.len() {
            let u = queue[qi];
            qi += 1;
            for &ei in &floating {
                if used[ei] {
                    continue;
                }
                let (p, n) = ends(ei);
                let (child, sign) = if p == u {
                    (n, -1.0)
                } else if n == u {
                    (p, 1.0)
                } else {
                    continue;
                };
                used[ei] = true;
                if !placed[child] {
                    placed[child] = true;
                    off_tree.push(TreeEdge {
                        node: child,
                        parent: u,
                        elem: ei,
                        sign,
                    });
                    queue.push(child);
                }
            }
        }
    }
    off_tree
}
