//! The voltage-controlled switches whose control is the output of a behavioural voltage source
//! (`B ... V={expr}` driving `S ... cp cn`, as a PWM comparator does): found once at build, so
//! that the step can place such a switch's event where the source's expression crosses the
//! threshold along the solve, not where the linear interpolation of its output (a jump from one
//! rail to the other) puts it.

use crate::circuit::ElementKind;
use crate::elements::{Cur, ElemRef};
use crate::{Circuit, Controlled, NlDevice, NodeId};

/// A switch driven by a behavioural source: the control is `sign` times the source's expression.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Driven {
    /// The switch (device index of [`crate::elements::switch::Switches`]).
    pub sw: u32,
    /// The behavioural source (device index of the Newton iteration).
    pub dev: u32,
    /// The control per unit of the expression (the VCVS's gain, negative when the switch's control
    /// pair is the source's output reversed).
    pub sign: f64,
}

/// The behavioural voltage sources of `c` as `add_behavioural_voltage` builds them: a unit VCVS
/// `(pos, neg)` controlled by a hidden node that only its 1 ohm resistor and the behavioural
/// current source feed; returns `(pos, neg, gain, Newton device)`.
fn behavioural_outputs(c: &Circuit, elem: &[ElemRef]) -> Vec<(NodeId, NodeId, f64, u32)> {
    let mut touching = vec![0u32; c.node_names.len()];
    for e in &c.elements {
        for n in e.kind.nodes() {
            touching[n] += 1;
        }
    }
    let mut out = Vec::new();
    for e in &c.elements {
        let ElementKind::Controlled {
            pos,
            neg,
            by: Controlled::Vcvs { cp: x, cn },
            gain,
        } = e.kind
        else {
            continue;
        };
        // the hidden node: the VCVS's control, the resistor and the source, nothing else
        if cn != NodeId::GROUND || x == NodeId::GROUND || touching[x.index()] != 3 {
            continue;
        }
        let mut dev = None;
        let mut res = false;
        for (ei, d) in c.elements.iter().enumerate() {
            match &d.kind {
                ElementKind::Resistor { a, b, ohm }
                    if *ohm == 1.0 && *a == x && *b == NodeId::GROUND =>
                {
                    res = true
                }
                ElementKind::Nonlinear {
                    a,
                    b,
                    dev: NlDevice::Behavioural(_),
                } if *a == NodeId::GROUND && *b == x => {
                    if let ElemRef::Cur(Cur::Nl(j)) = elem[ei] {
                        dev = Some(j);
                    }
                }
                _ => {}
            }
        }
        if let (true, Some(j)) = (res, dev) {
            out.push((pos, neg, gain, j));
        }
    }
    out
}

/// The voltage-controlled switches of `c` whose control pair is a behavioural voltage source's
/// output (either way round).
pub(crate) fn driven_switches(c: &Circuit, elem: &[ElemRef]) -> Vec<Driven> {
    // (the search of the outputs touches every element: only for circuits it can serve)
    let has = |f: fn(&ElementKind) -> bool| c.elements.iter().any(|e| f(&e.kind));
    if !has(|k| matches!(k, ElementKind::VoltageSwitch { .. }))
        || !has(|k| {
            matches!(
                k,
                ElementKind::Nonlinear {
                    dev: NlDevice::Behavioural(_),
                    ..
                }
            )
        })
    {
        return Vec::new();
    }
    let outs = behavioural_outputs(c, elem);
    if outs.is_empty() {
        return Vec::new();
    }
    let mut v = Vec::new();
    for (ei, e) in c.elements.iter().enumerate() {
        let (
            ElementKind::VoltageSwitch {
                ctrl_pos, ctrl_neg, ..
            },
            &ElemRef::Switch(k),
        ) = (&e.kind, &elem[ei])
        else {
            continue;
        };
        for &(pos, neg, gain, dev) in &outs {
            let sign = if (*ctrl_pos, *ctrl_neg) == (pos, neg) {
                gain
            } else if (*ctrl_pos, *ctrl_neg) == (neg, pos) {
                -gain
            } else {
                continue;
            };
            v.push(Driven { sw: k, dev, sign });
            break;
        }
    }
    v
}
