//! Supernodes: voltage sources between nodes without a voltage-source path to ground, eliminated
//! (a member node carries its root's voltage plus the source offsets): the members, their offset
//! and voltage updates and the folding of their rows. No stamps of its own; no I/O.

use std::ops::Range;

use super::Cur;

/// A node eliminated into a supernode: v(node) = v(root) + x[val], x[val] = x[parent_val] + sign V,
/// V the value of source `src` between the node and its parent (`parent_val` = the ground index when
/// the parent is the root, whose x is 0). All indices are into `x`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Member {
    /// The member node.
    pub node: u32,
    /// Its supernode's root (a solved or known node).
    pub root: u32,
    /// Its offset value from the root.
    pub val: u32,
    /// The parent's offset value (ground's index for the root).
    pub parent_val: u32,
    /// The source between the node and its parent.
    pub src: u32,
    /// +1 if `node` is the source's positive terminal, -1 if its negative one.
    pub sign: f64,
}

/// The supernode members in topological order (parents first).
#[derive(Debug, Clone, Default)]
pub(crate) struct Supernodes {
    /// The members.
    pub members: Vec<Member>,
    /// Per member: the currents leaving its node through the other elements (`Cur`, sign).
    pub inc: Vec<Vec<(Cur, f64)>>,
    /// Per member: its child sources (indices into `members`).
    pub children: Vec<Vec<u32>>,
    /// The offset-value indices in `x` (not nodes).
    pub offvals: Range<u32>,
}

impl Supernodes {
    /// Move the injections into the members' rows to their roots' rows.
    #[inline]
    pub(crate) fn fold_rows(&self, inj: &mut [f64]) {
        for o in &self.members {
            inj[o.root as usize] += inj[o.node as usize];
        }
    }

    /// The offsets from the source values `val` into `x` (parents first).
    #[inline]
    pub(crate) fn set_offsets(&self, val: &[f64], x: &mut [f64]) {
        for o in &self.members {
            x[o.val as usize] = x[o.parent_val as usize] + o.sign * val[o.src as usize];
        }
    }

    /// The member voltages from their roots' and their offsets in `x`.
    #[inline]
    pub(crate) fn set_voltages(&self, x: &mut [f64]) {
        for o in &self.members {
            x[o.node as usize] = x[o.root as usize] + x[o.val as usize];
        }
    }

    /// The initial offsets and voltages (member by member).
    pub(crate) fn init(&self, val: &[f64], x: &mut [f64]) {
        for o in &self.members {
            x[o.val as usize] = x[o.parent_val as usize] + o.sign * val[o.src as usize];
            x[o.node as usize] = x[o.root as usize] + x[o.val as usize];
        }
    }
}
