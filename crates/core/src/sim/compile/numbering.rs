//! Compile pass 3, numbering: the MNA index of every kept node and unknown (free nodes, MNA
//! branch currents, known nodes, supernode members and their offsets, ground), the sources'
//! indices, the known nodes and the supernode members. Indices and names only: no stamps.

use std::collections::HashMap;

use super::sources::Placement;
use crate::circuit::ElementKind;
use crate::elements::source::KnownNode;
use crate::elements::supernode::Member;
use crate::{Circuit, Controlled, Waveform};

/// The numbering of the compiled network.
pub(crate) struct Numbering {
    /// Circuit node -> MNA index.
    pub node_map: Vec<u32>,
    /// Names of the MNA indices.
    pub names: Vec<String>,
    /// Free (solved) nodes: the MNA branch currents follow them.
    pub nfree: usize,
    /// Solved unknowns.
    pub nu: usize,
    /// Index of ground.
    pub ng: usize,
    /// First supernode offset value.
    pub offval0: usize,
    /// Source element -> source index.
    pub src_index: HashMap<usize, u32>,
    /// The sources' waveforms by source index.
    pub src_w: Vec<Waveform>,
    /// The known nodes.
    pub known: Vec<KnownNode>,
    /// MNA index -> position in `known` (`u32::MAX` for other indices).
    pub known_pos: Vec<u32>,
    /// The supernode members (parents first).
    pub off: Vec<Member>,
    /// E and H source element -> its branch current's MNA index.
    pub ctrl_branch: HashMap<usize, u32>,
}

impl Numbering {
    /// The solved row that a current into MNA index `i` goes to (a supernode member's root's),
    /// `u32::MAX` when it has none (a known node, ground).
    pub(crate) fn solved_row(&self, i: u32) -> u32 {
        let r = self.off.iter().find(|o| o.node == i).map_or(i, |o| o.root);
        if (r as usize) < self.nu {
            r
        } else {
            u32::MAX
        }
    }
}

/// Number the nodes of `c` kept after chain elimination (`eliminated`) under placement `p`.
pub(crate) fn number(c: &Circuit, p: &Placement, eliminated: &[bool]) -> Numbering {
    let nn_all = c.node_names.len();
    let elems = &c.elements;
    let (known_of, off_tree, off_of) = (&p.known_of, &p.tree, &p.off_of);
    // ---- internal index order: free nodes, MNA branches, known nodes, ground
    let mut node_map = vec![0u32; nn_all];
    let mut names: Vec<String> = Vec::new();
    for n in 1..nn_all {
        if known_of[n].is_none() && !eliminated[n] && off_of[n].is_none() {
            node_map[n] = names.len() as u32;
            names.push(c.node_names[n].clone());
        }
    }
    let nfree = names.len();
    for &ei in &p.mna_src {
        names.push(format!("I({})", elems[ei].name));
    }
    // the E and H sources' branch currents
    let mut ctrl_branch = HashMap::new();
    for (ei, e) in elems.iter().enumerate() {
        if let ElementKind::Controlled {
            by: Controlled::Vcvs { .. } | Controlled::Ccvs { .. },
            ..
        } = &e.kind
        {
            ctrl_branch.insert(ei, names.len() as u32);
            names.push(format!("I({})", e.name));
        }
    }
    let nu = names.len();
    let mut known = Vec::new();
    let mut src_index: HashMap<usize, u32> = HashMap::new();
    let mut src_w = Vec::new();
    for (ei, e) in elems.iter().enumerate() {
        if let ElementKind::VoltageSource { w, .. } | ElementKind::CurrentSource { w, .. } = &e.kind
        {
            src_index.insert(ei, src_w.len() as u32);
            src_w.push(w.clone());
        }
    }
    let mut known_pos = HashMap::new();
    for n in 1..nn_all {
        if let Some((ei, sign)) = known_of[n] {
            node_map[n] = names.len() as u32;
            known_pos.insert(names.len() as u32, known.len());
            known.push(KnownNode {
                node: names.len() as u32,
                src: src_index[&ei],
                sign,
            });
            names.push(c.node_names[n].clone());
        }
    }
    // supernode members: their voltages (derived after each solve), then their offsets from the
    // root (known before each solve)
    for t in off_tree {
        node_map[t.node] = names.len() as u32;
        names.push(c.node_names[t.node].clone());
    }
    let offval0 = names.len();
    for t in off_tree {
        names.push(format!("{}#offset", c.node_names[t.node]));
    }
    let ng = names.len();
    node_map[0] = ng as u32;
    names.push("0".into());
    let mut off: Vec<Member> = Vec::with_capacity(off_tree.len());
    for (k, t) in off_tree.iter().enumerate() {
        let (root, parent_val) = match off_of[t.parent] {
            Some(pk) => (off[pk].root, (offval0 + pk) as u32),
            None => (node_map[t.parent], ng as u32),
        };
        off.push(Member {
            node: node_map[t.node],
            root,
            val: (offval0 + k) as u32,
            parent_val,
            src: src_index[&t.elem],
            sign: t.sign,
        });
    }
    let mut kp = vec![u32::MAX; ng + 1];
    for (&node, &k) in &known_pos {
        kp[node as usize] = k as u32;
    }
    Numbering {
        node_map,
        names,
        nfree,
        nu,
        ng,
        offval0,
        src_index,
        src_w,
        known,
        known_pos: kp,
        off,
        ctrl_branch,
    }
}
