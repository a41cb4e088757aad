//! The elaborator's output: the validated, flat netlist (elements with full hierarchical names and
//! values in SI units, `.tran`, probes, node and current-name tables). Plain data, no checks.

use crate::diag::Span;
use crate::parse::ProbeWhat;
use std::collections::HashSet;

/// A source waveform with all values evaluated (SPICE defaults filled in).
#[derive(Clone, Debug, PartialEq)]
pub enum Wave {
    /// Constant, V or A.
    Dc(f64),
    /// `SIN(vo va freq td theta phase_deg)`.
    Sin {
        /// Offset.
        vo: f64,
        /// Peak amplitude.
        va: f64,
        /// Hz.
        freq: f64,
        /// Delay, s.
        td: f64,
        /// Damping, 1/s.
        theta: f64,
        /// Phase, degrees.
        phase_deg: f64,
    },
    /// `PULSE(v1 v2 td tr tf pw per)`, times in s.
    Pulse {
        /// Initial value.
        v1: f64,
        /// Pulsed value.
        v2: f64,
        /// Delay.
        td: f64,
        /// Rise time.
        tr: f64,
        /// Fall time.
        tf: f64,
        /// Width.
        pw: f64,
        /// Period.
        per: f64,
    },
    /// `PWL(t v ...) [r=]`.
    Pwl {
        /// (s, value) points.
        points: Vec<(f64, f64)>,
        /// Start of the repeated section, s.
        repeat_from: Option<f64>,
    },
    /// Set by a controller (`.emt vext`/`iext`), with its initial value.
    External(f64),
}

/// Winding connection of a three-phase transformer side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Conn {
    /// Star, neutral floating.
    Y,
    /// Star, neutral grounded.
    Yg,
    /// Delta.
    D,
}

/// One side of a three-phase transformer.
#[derive(Clone, Debug, PartialEq)]
pub struct Side3 {
    /// Phase nodes a, b, c.
    pub abc: [String; 3],
    /// Connection.
    pub conn: Conn,
    /// Rated line-to-line voltage, V rms.
    pub vll: f64,
    /// Winding resistance, ohm.
    pub r: f64,
    /// Winding leakage inductance, H.
    pub l: f64,
}

/// One winding of a single-phase transformer.
#[derive(Clone, Debug, PartialEq)]
pub struct Winding1 {
    /// Dotted node.
    pub pos: String,
    /// Other node.
    pub neg: String,
    /// Rated voltage, V.
    pub v: f64,
    /// Resistance, ohm.
    pub r: f64,
    /// Leakage inductance, H.
    pub l: f64,
}

/// A flat element: names and nodes are full hierarchical names, values in SI units.
#[derive(Clone, Debug, PartialEq)]
pub enum ElementKind {
    /// Resistor, ohm.
    Resistor { a: String, b: String, ohm: f64 },
    /// Inductor, H, initial current A.
    Inductor {
        a: String,
        b: String,
        henry: f64,
        ic: Option<f64>,
    },
    /// Capacitor, F, initial voltage V.
    Capacitor {
        a: String,
        b: String,
        farad: f64,
        ic: Option<f64>,
    },
    /// Mutual coupling of two inductors (full names).
    Coupling { l1: String, l2: String, k: f64 },
    /// Voltage source.
    Vsource {
        pos: String,
        neg: String,
        wave: Wave,
    },
    /// Current source (flows pos -> source -> neg).
    Isource {
        pos: String,
        neg: String,
        wave: Wave,
    },
    /// SPICE `S` switch.
    VSwitch {
        a: String,
        b: String,
        cp: String,
        cn: String,
        vt: f64,
        vh: f64,
        ron: f64,
        roff: f64,
        on: bool,
    },
    /// Diode (EMT two-state model).
    Diode {
        anode: String,
        cathode: String,
        ron: f64,
        roff: f64,
        vf: f64,
    },
    /// Three-phase source (line-to-line rms V, Hz, degrees).
    Vsrc3 {
        abc: [String; 3],
        n: String,
        vll: f64,
        freq: f64,
        phase_deg: f64,
    },
    /// Single-phase transformer with 2 or 3 windings; magnetising branch on winding 1 (ohm, H; infinite = absent).
    Xfmr {
        windings: Vec<Winding1>,
        rm: f64,
        lm: f64,
    },
    /// Three-phase transformer bank.
    Xfmr3 { sides: [Side3; 2], rm: f64, lm: f64 },
    /// Time-controlled breaker.
    Breaker {
        a: String,
        b: String,
        times: Vec<f64>,
        closed: bool,
        izero: bool,
        ron: f64,
        roff: f64,
    },
    /// Ideal switch whose gate a Rust controller sets (`ControlIo::set_gate`); `closed`: the netlist's
    /// controller closes it at t = 0.
    Switch {
        a: String,
        b: String,
        closed: bool,
        ron: f64,
        roff: f64,
    },
    /// IGBT with anti-parallel diode; `ctrl` = gate control nodes when netlist-gated.
    Igbt {
        c: String,
        e: String,
        ctrl: Option<(String, String)>,
        vt: f64,
        vh: f64,
        ron: f64,
        roff: f64,
        rd: f64,
        vfd: f64,
    },
}

/// A flat element.
#[derive(Clone, Debug, PartialEq)]
pub struct Element {
    /// Full lower-case name (`x1.r3`).
    pub name: String,
    /// Where it was written.
    pub span: Span,
    /// What it is.
    pub kind: ElementKind,
}

/// The transient analysis.
#[derive(Clone, Debug, PartialEq)]
pub struct Tran {
    /// TSTEP, s.
    pub tstep: f64,
    /// TSTOP, s.
    pub tstop: f64,
    /// TSTART, s (no output before it).
    pub tstart: f64,
    /// TMAX, s.
    pub tmax: Option<f64>,
    /// UIC given.
    pub uic: bool,
}

impl Tran {
    /// The EMT time step: TMAX when given, else TSTEP (s).
    pub fn dt(&self) -> f64 {
        self.tmax.filter(|t| *t > 0.0).unwrap_or(self.tstep)
    }
}

/// A validated probe.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeReq {
    /// The column label (as written, lower-cased).
    pub label: String,
    /// The measurement, full names.
    pub what: ProbeWhat,
}

/// The validated, flat netlist.
#[derive(Clone, Debug, Default)]
pub struct Netlist {
    /// Title line.
    pub title: String,
    /// Elements in netlist order (instances expanded in place).
    pub elements: Vec<Element>,
    /// `.tran`, if given.
    pub tran: Option<Tran>,
    /// Probes selected by `.save`/`.probe`/`.print` (empty: none selected).
    pub probes: Vec<ProbeReq>,
    /// Top-level nodes (ground excluded) in order of first appearance.
    pub top_nodes: Vec<String>,
    /// Every node name (full names), ground excluded.
    pub nodes: HashSet<String>,
    /// Names that `i(...)` accepts: elements and their parts (`vs.a`, `t1.1`).
    pub current_names: HashSet<String>,
}
