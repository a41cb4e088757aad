//! Device model parameters: switches, diodes, transformer windings and three-phase connections.

use crate::NodeId;

/// Ideal switch: resistance `ron` when closed, `roff` when open (ohm). `roff = f64::INFINITY` is an ideal
/// open circuit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchModel {
    /// On resistance, ohm (> 0).
    pub ron: f64,
    /// Off resistance, ohm (> ron, may be infinite).
    pub roff: f64,
}

impl Default for SwitchModel {
    fn default() -> Self {
        SwitchModel {
            ron: 1e-3,
            roff: 1e6,
        }
    }
}

/// Voltage-controlled switch (SPICE `S` element): turns on when the control voltage exceeds `vt + vh`
/// and off when it falls below `vt - vh` (V).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VSwitchModel {
    /// Threshold voltage, V.
    pub vt: f64,
    /// Hysteresis half-width, V (>= 0).
    pub vh: f64,
    /// On resistance, ohm.
    pub ron: f64,
    /// Off resistance, ohm.
    pub roff: f64,
}

/// Two-state piecewise-linear diode: on `v = vf + ron*i`, off `i = v/roff`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiodeModel {
    /// On resistance, ohm.
    pub ron: f64,
    /// Off resistance, ohm (may be infinite).
    pub roff: f64,
    /// Forward voltage, V.
    pub vf: f64,
}

impl Default for DiodeModel {
    fn default() -> Self {
        DiodeModel {
            ron: 1e-3,
            roff: 1e6,
            vf: 0.0,
        }
    }
}

/// One winding of a single-phase transformer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Winding {
    /// Positive (dotted) terminal.
    pub pos: NodeId,
    /// Negative terminal.
    pub neg: NodeId,
    /// Rated voltage, V; ratios of these set the turns ratios.
    pub v_rated: f64,
    /// Winding resistance, ohm.
    pub r: f64,
    /// Leakage inductance, H (referred to this winding).
    pub l_leak: f64,
}

/// Three-phase winding connection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Connection {
    /// Star with an isolated neutral (an internal node named `<name>.n<k>`, k = winding number from 1).
    Y,
    /// Star with the neutral grounded.
    Yg,
    /// Delta: the phase-a winding spans a->b, b spans b->c, c spans c->a.
    Delta,
}

/// One three-phase winding (side) of a three-phase transformer bank.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThreePhaseWinding {
    /// Terminal nodes of phases a, b, c.
    pub abc: [NodeId; 3],
    /// Connection of the three single-phase windings.
    pub conn: Connection,
    /// Rated line-to-line voltage, V rms.
    pub v_ll_rated: f64,
    /// Resistance of each single-phase winding, ohm.
    pub r: f64,
    /// Leakage inductance of each single-phase winding, H.
    pub l_leak: f64,
}
