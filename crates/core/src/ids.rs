//! Typed indices for nodes and elements of a [`crate::Circuit`].

/// A circuit node. [`NodeId::GROUND`] is the reference node (named "0" or "gnd").
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(pub(crate) u32);

impl NodeId {
    /// The ground (reference) node, voltage 0 V.
    pub const GROUND: NodeId = NodeId(0);

    /// Position of the node in the circuit's node table (ground is 0).
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A circuit element (resistor, source, switch, transformer, ...).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ElementId(pub(crate) u32);

impl ElementId {
    /// Position of the element in the circuit's element table (insertion order).
    pub fn index(self) -> usize {
        self.0 as usize
    }
}
