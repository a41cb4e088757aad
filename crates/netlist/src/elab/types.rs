//! The elaborator's output: the validated, flat netlist (elements with full hierarchical names and
//! values in SI units, `.tran`, probes, node and current-name tables). Plain data, no checks.

use crate::diag::Span;
use crate::parse::ProbeWhat;
use emt_core::Waveform;
use std::collections::HashSet;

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

/// The nominal pi-section cascade of a line (`.emt line ... model=pi`): per-metre phase matrices
/// (`n x n`, row-major; `c` is the Maxwell capacitance matrix) over `length` m in `sections`.
#[derive(Clone, Debug, PartialEq)]
pub struct PiSections {
    /// Number of sections.
    pub sections: u32,
    /// Series resistance matrix, ohm/m.
    pub r: Vec<f64>,
    /// Series inductance matrix, H/m.
    pub l: Vec<f64>,
    /// Shunt (Maxwell) capacitance matrix, F/m.
    pub c: Vec<f64>,
    /// Length, m.
    pub length: f64,
}

/// A flat element: names and nodes are full hierarchical names, values in SI units.
#[derive(Clone, Debug, PartialEq)]
pub enum ElementKind {
    /// Resistor.
    Resistor {
        /// Node a.
        a: String,
        /// Node b.
        b: String,
        /// Resistance, ohm.
        ohm: f64,
    },
    /// Inductor.
    Inductor {
        /// Node a.
        a: String,
        /// Node b.
        b: String,
        /// Inductance, H.
        henry: f64,
        /// Initial current a -> b, A (`IC=`).
        ic: Option<f64>,
    },
    /// Capacitor.
    Capacitor {
        /// Node a.
        a: String,
        /// Node b.
        b: String,
        /// Capacitance, F.
        farad: f64,
        /// Initial voltage a - b, V (`IC=`).
        ic: Option<f64>,
    },
    /// Mutual coupling of two inductors.
    Coupling {
        /// First inductor, full name.
        l1: String,
        /// Second inductor, full name.
        l2: String,
        /// Coupling coefficient, in (0, 1).
        k: f64,
    },
    /// Voltage source.
    Vsource {
        /// Node +.
        pos: String,
        /// Node -.
        neg: String,
        /// The waveform, V (`Waveform::External` for `.emt vext`).
        wave: Waveform,
        /// Initial value of a controller-set source (`.emt vext ... init=`), V; `None` for the others.
        init: Option<f64>,
    },
    /// Current source (flows pos -> source -> neg).
    Isource {
        /// Node +.
        pos: String,
        /// Node -.
        neg: String,
        /// The waveform, A (`Waveform::External` for `.emt iext`).
        wave: Waveform,
        /// Initial value of a controller-set source (`.emt iext ... init=`), A; `None` for the others.
        init: Option<f64>,
    },
    /// SPICE `S` switch.
    VSwitch {
        /// Switch node a.
        a: String,
        /// Switch node b.
        b: String,
        /// Control node +.
        cp: String,
        /// Control node -.
        cn: String,
        /// Threshold voltage, V.
        vt: f64,
        /// Hysteresis voltage, V.
        vh: f64,
        /// On resistance, ohm.
        ron: f64,
        /// Off resistance, ohm.
        roff: f64,
        /// Initially on.
        on: bool,
    },
    /// SPICE `W` current-controlled switch.
    CSwitch {
        /// Switch node a.
        a: String,
        /// Switch node b.
        b: String,
        /// The controlling voltage source, full name.
        vsrc: String,
        /// Threshold current, A.
        it: f64,
        /// Hysteresis current, A.
        ih: f64,
        /// On resistance, ohm.
        ron: f64,
        /// Off resistance, ohm.
        roff: f64,
        /// Initially on.
        on: bool,
    },
    /// Diode (EMT two-state model).
    Diode {
        /// Anode.
        anode: String,
        /// Cathode.
        cathode: String,
        /// On resistance, ohm.
        ron: f64,
        /// Off resistance, ohm.
        roff: f64,
        /// Forward voltage, V.
        vf: f64,
    },
    /// Diode with SPICE's static law (a `.model D` without `vf=`/`roff=`).
    SpiceDiode {
        /// Anode.
        anode: String,
        /// Cathode.
        cathode: String,
        /// The law.
        d: emt_core::SpiceDiode,
    },
    /// Behavioural source (`B n+ n- I={expr}`: current from `pos` through it to `neg`; with
    /// `voltage`, `B n+ n- V={expr}`: the voltage `v(pos) - v(neg)`).
    Behav {
        /// Node +.
        pos: String,
        /// Node -.
        neg: String,
        /// The expression's program: input 0 the time, input `k` the voltage of `sense[k - 1]`.
        ops: Vec<emt_core::behav::Op>,
        /// The sensed node pairs (full names; "0" is ground).
        sense: Vec<(String, String)>,
        /// A voltage source (`V=`), not a current source.
        voltage: bool,
    },
    /// Surge arrester (`.emt mov`).
    Mov {
        /// Terminal 1.
        a: String,
        /// Terminal 2.
        b: String,
        /// The V-I law.
        law: emt_core::ArresterLaw,
    },
    /// Three-phase source.
    Vsrc3 {
        /// Phase nodes a, b, c.
        abc: [String; 3],
        /// Neutral node.
        n: String,
        /// Line-to-line voltage, V rms.
        vll: f64,
        /// Frequency, Hz.
        freq: f64,
        /// Phase of phase a, degrees.
        phase_deg: f64,
    },
    /// Single-phase transformer with 2 or 3 windings; magnetising branch on winding 1.
    Xfmr {
        /// The windings, in order.
        windings: Vec<Winding1>,
        /// Magnetising resistance, ohm (infinite: absent).
        rm: f64,
        /// Magnetising inductance, H (infinite: absent).
        lm: f64,
        /// Saturable magnetising branch (`sat=`), in parallel with `lm`.
        sat: Option<SatSpec>,
    },
    /// Three-phase transformer bank.
    Xfmr3 {
        /// The two sides.
        sides: [Side3; 2],
        /// Magnetising resistance, ohm (infinite: absent).
        rm: f64,
        /// Magnetising inductance, H (infinite: absent).
        lm: f64,
        /// Saturable magnetising branch of each unit (`sat=`), in parallel with `lm`.
        sat: Option<SatSpec>,
    },
    /// Saturable inductor (`.emt nlind`).
    Nlind {
        /// Node a.
        a: String,
        /// Node b.
        b: String,
        /// The flux-current curve for i >= 0: (current A, flux linkage Wb-turns), as written.
        curve: Vec<(f64, f64)>,
        /// Initial (residual) flux linkage, Wb-turns.
        phi0: f64,
    },
    /// Time-controlled breaker.
    Breaker {
        /// Node a.
        a: String,
        /// Node b.
        b: String,
        /// Switching times, s, increasing.
        times: Vec<f64>,
        /// Initially closed.
        closed: bool,
        /// Opens at the current zero after an opening time.
        izero: bool,
        /// On resistance, ohm.
        ron: f64,
        /// Off resistance, ohm.
        roff: f64,
    },
    /// Ideal switch whose gate a Rust controller sets (`ControlIo::set_gate`).
    Switch {
        /// Node a.
        a: String,
        /// Node b.
        b: String,
        /// The netlist's controller closes it at t = 0.
        closed: bool,
        /// On resistance, ohm.
        ron: f64,
        /// Off resistance, ohm.
        roff: f64,
    },
    /// Linear controlled source (SPICE E, F, G, H).
    Controlled {
        /// `e` (VCVS), `f` (CCCS), `g` (VCCS) or `h` (CCVS).
        kind: char,
        /// Node +.
        pos: String,
        /// Node -.
        neg: String,
        /// The control nodes (E, G).
        ctrl_nodes: Option<(String, String)>,
        /// The controlling voltage source, full name (F, H).
        ctrl_source: Option<String>,
        /// Gain: V/V (E), S (G), A/A (F), ohm (H).
        gain: f64,
    },
    /// Distributed-parameter line: SPICE `T`, `O` (LTRA) and `.emt line`; conductor k of end 1
    /// runs to conductor k of end 2, each end's voltages taken against its reference node.
    Line {
        /// The conductors of end 1 and of end 2.
        ends: [Vec<String>; 2],
        /// The ends' reference nodes.
        refs: [String; 2],
        /// The modal data (Bergeron model).
        model: emt_core::LineModel,
        /// The pi-section cascade to build instead (`model=pi`).
        pi: Option<PiSections>,
    },
    /// IGBT with anti-parallel diode.
    Igbt {
        /// Collector.
        c: String,
        /// Emitter.
        e: String,
        /// Gate control nodes (+, -) when netlist-gated.
        ctrl: Option<(String, String)>,
        /// Gate threshold of the control voltage, V.
        vt: f64,
        /// Gate hysteresis, V.
        vh: f64,
        /// IGBT on resistance, ohm.
        ron: f64,
        /// Off resistance (IGBT and diode), ohm.
        roff: f64,
        /// Diode on resistance, ohm.
        rd: f64,
        /// Diode forward voltage, V.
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
    /// Names that `e(...)` accepts: the surge arresters.
    pub movs: HashSet<String>,
    /// The `.meas tran` measurements in netlist order.
    pub meas: Vec<super::meas::Meas>,
    /// The top level's `.ic` node voltages (node, V) in order: the capacitors' initial voltages
    /// with `UIC`; held during the DC operating point without it (as ngspice).
    pub ic: Vec<(String, f64)>,
    /// The highest instantaneous frequency (Hz: `AM`'s FC + FM, `SFFM`'s FC + MDI FM) of each
    /// source lowered to a behavioural source, by element name, for the automatic step
    /// (`step.rs`), which reads the other waveforms directly.
    pub source_freqs: Vec<(String, f64)>,
}

/// A transformer's saturable magnetising branch: the curve of winding 1 (current A, flux linkage
/// Wb-turns, for i >= 0) and the initial flux linkage of each unit (one value, or one per phase).
#[derive(Clone, Debug, PartialEq)]
pub struct SatSpec {
    /// The flux-current curve, as written.
    pub curve: Vec<(f64, f64)>,
    /// Initial flux linkage per unit, Wb-turns.
    pub phi0: Vec<f64>,
}
