//! The split of a circuit into the parts that lines separate (issue 20): every line whose modes
//! all travel at least two steps is a cut, each part becomes a circuit of its own (the nodes and
//! elements in their original order), and a cut line appears in the parts of both its ends, its
//! far end's nodes grounded there (the far end's waves come from the other part). No numerics.

use std::collections::HashMap;

use super::{Circuit, Element, ElementKind};
use crate::sim::dense::Uf;
use crate::{Controlled, ElementId, NodeId};

/// A line between two parts.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CutLine {
    /// The line (element of the whole circuit).
    pub elem: ElementId,
    /// The part of end 1 and the line's id there.
    pub end1: (u32, ElementId),
    /// The part of end 2 and the line's id there.
    pub end2: (u32, ElementId),
}

/// A circuit split into parts.
#[derive(Debug, Clone)]
pub(crate) struct Split {
    /// The parts, in the order of their first node.
    pub parts: Vec<Circuit>,
    /// Per node of the whole circuit: its part and id there (ground: part 0, ground).
    pub node: Vec<(u32, NodeId)>,
    /// Per element: its part and id there (a cut line: the part of end 1).
    pub elem: Vec<(u32, ElementId)>,
    /// The cut lines, in element order.
    pub cuts: Vec<CutLine>,
}

/// The travel time of a cut in steps: a line end's history is then read only from grid steps
/// the other part has finished (see `docs/models.md`, Subnetworks).
pub(crate) const CUT_MIN_STEPS: f64 = 2.0;

/// How the parts between lines (in the order of their first node) are grouped into engines.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Grouping {
    /// Consecutive parts until each group has at least this many nodes (the last may be smaller).
    MinNodes(usize),
    /// At most `engines` groups of consecutive parts with about equal node counts, each of at
    /// least `min_nodes` nodes (fewer groups when the circuit is too small for that many).
    Balanced {
        /// The most groups.
        engines: usize,
        /// The fewest nodes of a group.
        min_nodes: usize,
    },
}

impl Grouping {
    /// The group of each part, from part sizes `size` (nodes) in order: 0, 1, ... nondecreasing.
    fn groups(self, size: &[usize]) -> Vec<u32> {
        let mut group = vec![0u32; size.len()];
        let (mut g, mut acc) = (0u32, 0usize);
        match self {
            Grouping::MinNodes(min_nodes) => {
                for (gp, &sz) in group.iter_mut().zip(size) {
                    if acc >= min_nodes.max(1) {
                        g += 1;
                        acc = 0;
                    }
                    *gp = g;
                    acc += sz;
                }
            }
            Grouping::Balanced { engines, min_nodes } => {
                // group j ends where the running node count first reaches (j + 1) total / k
                let total: usize = size.iter().sum();
                let k = (total / min_nodes.max(1)).clamp(1, engines.max(1));
                for (gp, &sz) in group.iter_mut().zip(size) {
                    if (g as usize) + 1 < k && acc * k >= (g as usize + 1) * total {
                        g += 1;
                    }
                    *gp = g;
                    acc += sz;
                }
            }
        }
        group
    }
}

/// Whether line `model` at step `dt` travels at least [`CUT_MIN_STEPS`] in every mode (a travel
/// time within 1e-9 steps of a whole number counts as that number, as the line's compile does).
fn is_cut(model: &crate::LineModel, dt: f64) -> bool {
    model.modes.iter().all(|m| {
        let d = m.tau / dt;
        let d = if (d - d.round()).abs() <= 1e-9 * d {
            d.round()
        } else {
            d
        };
        d >= CUT_MIN_STEPS
    })
}

impl Circuit {
    /// Split at the lines that are cuts at step `dt`, the parts (in the order of their first
    /// node) grouped into engines as `grouping` says; `None` when that leaves one engine.
    pub(crate) fn split(&self, dt: f64, grouping: Grouping) -> Option<Split> {
        let nn = self.node_names.len();
        let mut uf = Uf::new(nn);
        let mut join = |ns: &[usize]| {
            let mut first = None;
            for &n in ns.iter().filter(|&&n| n != 0) {
                match first {
                    None => first = Some(n),
                    Some(f) => {
                        uf.union(f, n);
                    }
                }
            }
        };
        let cut: Vec<bool> = (self.elements.iter())
            .map(|e| matches!(&e.kind, ElementKind::Line { model, .. } if is_cut(model, dt)))
            .collect();
        for (e, &is_cut) in self.elements.iter().zip(&cut) {
            let mut ns = e.kind.nodes();
            if is_cut {
                let half = ns.len() / 2;
                join(&ns[..half]);
                join(&ns[half..]);
                continue;
            }
            // elements that name others act on their nodes
            let refs: &[ElementId] = match &e.kind {
                ElementKind::Coupling { l1, l2, .. } => &[*l1, *l2],
                ElementKind::CurrentSwitch { vsrc, .. }
                | ElementKind::Controlled {
                    by: Controlled::Cccs { vsrc } | Controlled::Ccvs { vsrc },
                    ..
                } => std::slice::from_ref(vsrc),
                _ => &[],
            };
            for r in refs {
                ns.extend(self.elements[r.index()].kind.nodes());
            }
            join(&ns);
        }
        // parts numbered by their first node
        let mut part_of_root: HashMap<usize, u32> = HashMap::new();
        let mut node_part = vec![u32::MAX; nn];
        for (n, np) in node_part.iter_mut().enumerate().skip(1) {
            let r = uf.find(n);
            let k = part_of_root.len() as u32;
            *np = *part_of_root.entry(r).or_insert(k);
        }
        let mut size = vec![0usize; part_of_root.len()];
        for &p in &node_part[1..] {
            size[p as usize] += 1;
        }
        let group = grouping.groups(&size);
        for np in node_part.iter_mut().skip(1) {
            *np = group[*np as usize];
        }
        let nparts = group.last().map_or(0, |&g| g as usize + 1);
        if nparts < 2 {
            return None;
        }
        let mut parts: Vec<Circuit> = (0..nparts).map(|_| Circuit::new()).collect();
        let mut node = vec![(0u32, NodeId::GROUND); nn];
        for n in 1..nn {
            let p = node_part[n];
            node[n] = (p, parts[p as usize].node(&self.node_names[n]));
        }
        // an element's part: that of its first non-ground node (or of the elements it names)
        let mut elem: Vec<(u32, ElementId)> = Vec::with_capacity(self.elements.len());
        let mut cuts = Vec::new();
        for (i, (e, &is_cut)) in self.elements.iter().zip(&cut).enumerate() {
            let ns = e.kind.nodes();
            let first = |ns: &[usize]| ns.iter().copied().find(|&n| n != 0);
            let part = match (first(&ns), &e.kind) {
                (Some(n), _) => node_part[n],
                (None, ElementKind::Coupling { l1, .. }) => elem[l1.index()].0,
                (None, _) => 0,
            };
            if is_cut {
                let half = ns.len() / 2;
                let p2 = first(&ns[half..]).map_or(0, |n| node_part[n]);
                if p2 != part {
                    let id1 = push_half(&mut parts[part as usize], e, &node, 0);
                    let id2 = push_half(&mut parts[p2 as usize], e, &node, 1);
                    elem.push((part, id1));
                    cuts.push(CutLine {
                        elem: ElementId(i as u32),
                        end1: (part, id1),
                        end2: (p2, id2),
                    });
                    continue;
                }
            }
            let kind = remap(&e.kind, &node, &elem);
            elem.push((part, parts[part as usize].push_raw(&e.name, kind)));
        }
        Some(Split {
            parts,
            node,
            elem,
            cuts,
        })
    }

    /// Add an element already validated in another circuit (its nodes and names remapped).
    fn push_raw(&mut self, name: &str, kind: ElementKind) -> ElementId {
        let id = ElementId(self.elements.len() as u32);
        self.elements.push(Element {
            name: name.to_string(),
            kind,
        });
        self.element_index.insert(name.to_string(), id);
        id
    }
}

/// Line `e` in the part of its end `keep` (0 or 1), the other end's nodes grounded.
fn push_half(c: &mut Circuit, e: &Element, node: &[(u32, NodeId)], keep: usize) -> ElementId {
    let ElementKind::Line { ends, refs, model } = &e.kind else {
        unreachable!("only lines are cut")
    };
    let m = |n: &NodeId| node[n.index()].1;
    let end = |k: usize| match k == keep {
        true => ends[k].iter().map(m).collect(),
        false => vec![NodeId::GROUND; ends[k].len()],
    };
    let rf = |k: usize| match k == keep {
        true => m(&refs[k]),
        false => NodeId::GROUND,
    };
    let kind = ElementKind::Line {
        ends: [end(0), end(1)],
        refs: [rf(0), rf(1)],
        model: model.clone(),
    };
    c.push_raw(&e.name, kind)
}

/// `k` with its nodes and named elements in their part's numbering.
fn remap(k: &ElementKind, node: &[(u32, NodeId)], elem: &[(u32, ElementId)]) -> ElementKind {
    let n = |x: &mut NodeId| *x = node[x.index()].1;
    let el = |x: &mut ElementId| *x = elem[x.index()].1;
    let mut k = k.clone();
    match &mut k {
        ElementKind::Resistor { a, b, .. }
        | ElementKind::Inductor { a, b, .. }
        | ElementKind::Capacitor { a, b, .. }
        | ElementKind::VoltageSource { pos: a, neg: b, .. }
        | ElementKind::CurrentSource { pos: a, neg: b, .. }
        | ElementKind::TimeSwitch { a, b, .. }
        | ElementKind::GateSwitch { a, b, .. }
        | ElementKind::Diode {
            anode: a,
            cathode: b,
            ..
        }
        | ElementKind::IgbtDiode {
            collector: a,
            emitter: b,
            ..
        }
        | ElementKind::SaturableInductor { a, b, .. } => {
            n(a);
            n(b);
        }
        ElementKind::Nonlinear { a, b, dev } => {
            n(a);
            n(b);
            if let crate::NlDevice::Behavioural(law) = dev {
                for (p, q) in &mut law.sense {
                    n(p);
                    n(q);
                }
            }
        }
        ElementKind::CurrentSwitch { a, b, vsrc, .. } => {
            n(a);
            n(b);
            el(vsrc);
        }
        ElementKind::VoltageSwitch {
            a,
            b,
            ctrl_pos,
            ctrl_neg,
            ..
        } => {
            for x in [a, b, ctrl_pos, ctrl_neg] {
                n(x);
            }
        }
        ElementKind::Coupling { l1, l2, .. } => {
            el(l1);
            el(l2);
        }
        ElementKind::Transformer { windings, mid, .. } => {
            for w in windings.iter_mut() {
                n(&mut w.pos);
                n(&mut w.neg);
            }
            n(mid);
        }
        ElementKind::Controlled { pos, neg, by, .. } => {
            n(pos);
            n(neg);
            match by {
                Controlled::Vcvs { cp, cn } | Controlled::Vccs { cp, cn } => {
                    n(cp);
                    n(cn);
                }
                Controlled::Cccs { vsrc } | Controlled::Ccvs { vsrc } => el(vsrc),
            }
        }
        ElementKind::CoupledRl { a, b, .. } => {
            a.iter_mut().chain(b.iter_mut()).for_each(n);
        }
        ElementKind::Line { ends, refs, .. } => {
            ends.iter_mut().flatten().chain(refs.iter_mut()).for_each(n);
        }
    }
    k
}

#[cfg(test)]
mod tests {
    use super::Grouping;

    #[test]
    fn balanced_groups_have_about_equal_node_counts() {
        let size = [3usize; 10];
        let g = Grouping::Balanced {
            engines: 4,
            min_nodes: 1,
        }
        .groups(&size);
        assert_eq!(g, [0, 0, 0, 1, 1, 2, 2, 2, 3, 3]);
        // uneven parts: the boundaries follow the running node count
        let g = Grouping::Balanced {
            engines: 2,
            min_nodes: 1,
        }
        .groups(&[10, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]);
        assert_eq!(g, [0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]);
    }

    #[test]
    fn balanced_groups_keep_the_least_nodes() {
        // 30 nodes in engines of at least 16: one group (no split)
        let one = Grouping::Balanced {
            engines: 8,
            min_nodes: 16,
        }
        .groups(&[3; 10]);
        assert!(one.iter().all(|&g| g == 0));
        // 30 nodes in engines of at least 10: three groups of 9-12 nodes
        let three = Grouping::Balanced {
            engines: 8,
            min_nodes: 10,
        }
        .groups(&[3; 10]);
        assert_eq!(three, [0, 0, 0, 0, 1, 1, 1, 2, 2, 2]);
    }

    #[test]
    fn min_nodes_groups_consecutive_parts() {
        let g = Grouping::MinNodes(5).groups(&[3, 3, 3, 1, 1, 1, 1, 4]);
        assert_eq!(g, [0, 0, 1, 1, 1, 2, 2, 2]);
    }
}
