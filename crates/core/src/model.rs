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

/// One propagation mode of a distributed-parameter line (Bergeron model): surge impedance `zc`
/// (ohm, > 0), travel time `tau` (s, > 0, at least one time step) and the mode's total series
/// resistance `r` (ohm, >= 0), lumped as R/4, R/2, R/4 along the line (EMTP's constant-parameter
/// model; `r = 0` is the exact lossless line).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineMode {
    /// Surge impedance sqrt(L'/C'), ohm.
    pub zc: f64,
    /// Travel time length * sqrt(L' C'), s.
    pub tau: f64,
    /// Total series resistance R' * length, ohm.
    pub r: f64,
}

impl LineMode {
    /// The mode of per-metre series resistance `r` (ohm/m), inductance `l` (H/m) and shunt
    /// capacitance `c` (F/m) over `length` m.
    pub fn from_per_metre(r: f64, l: f64, c: f64, length: f64) -> LineMode {
        LineMode {
            zc: (l / c).sqrt(),
            tau: length * (l * c).sqrt(),
            r: r * length,
        }
    }
}

/// A line's modal data: `n` modes and the real `n x n` current transformation `ti` (row-major):
/// phase currents `i = Ti i_mode`, modal voltages `v_mode = Ti^T v` (so that `Tv = Ti^-T`).
#[derive(Debug, Clone, PartialEq)]
pub struct LineModel {
    /// The modes.
    pub modes: Vec<LineMode>,
    /// The current transformation, row-major `n x n` (row: conductor, column: mode).
    pub ti: Vec<f64>,
}

impl LineModel {
    /// A single conductor (one mode, `Ti = [1]`).
    pub fn single(mode: LineMode) -> LineModel {
        LineModel {
            modes: vec![mode],
            ti: vec![1.0],
        }
    }

    /// A transposed three-phase line from its positive-sequence (`r1`, `l1`, `c1`) and
    /// zero-sequence (`r0`, `l0`, `c0`) data per metre (ohm/m, H/m, F/m) over `length` m: the
    /// ground mode (the zero-sequence data) and two aerial modes (the positive-sequence data),
    /// through the orthonormal Clarke transformation (columns: 0, alpha, beta).
    pub fn transposed_three_phase(pos: [f64; 3], zero: [f64; 3], length: f64) -> LineModel {
        let (s3, s6, s2) = (3f64.sqrt(), 6f64.sqrt(), 2f64.sqrt());
        let m0 = LineMode::from_per_metre(zero[0], zero[1], zero[2], length);
        let m1 = LineMode::from_per_metre(pos[0], pos[1], pos[2], length);
        LineModel {
            modes: vec![m0, m1, m1],
            #[rustfmt::skip]
            ti: vec![
                1.0 / s3, 2.0 / s6, 0.0,
                1.0 / s3, -1.0 / s6, 1.0 / s2,
                1.0 / s3, -1.0 / s6, -1.0 / s2,
            ],
        }
    }

    /// Number of conductors (= modes).
    pub fn conductors(&self) -> usize {
        self.modes.len()
    }
}
