//! The syntax tree as written: values, names, element and directive statements with their positions.
//! Plain data: no parsing, no evaluation, no diagnostics.

use crate::diag::Span;
use crate::expr::Expr;
use crate::lex::Token;
use std::rc::Rc;

use super::ProbeWhat;

/// A value as written: a number or an expression.
#[derive(Clone, Debug)]
pub(crate) enum ValueKind {
    /// A number literal (already scaled).
    Num(f64),
    /// An `{expression}`; `text` is the inside.
    Expr(Expr),
}

/// A value with its position.
#[derive(Clone, Debug)]
pub(crate) struct Val {
    /// The value.
    pub kind: ValueKind,
    /// Where it was written (for expressions: the first character inside the braces).
    pub span: Span,
}

/// A name (node, element, model, subcircuit, parameter) lower-cased, with its position.
#[derive(Clone, Debug)]
pub(crate) struct Name {
    /// Lower-cased.
    pub name: String,
    /// Where.
    pub span: Span,
}

/// A source waveform as written (defaults filled in by the elaborator, which knows `.tran`).
#[derive(Clone, Debug)]
pub(crate) enum WaveSyn {
    /// `DC v` or `v`.
    Dc(Val),
    /// `SIN(...)` arguments.
    Sin(Vec<Val>),
    /// `PULSE(...)` arguments.
    Pulse(Vec<Val>),
    /// ngspice's `AM(vo vmo vma fm fc td phasem phasec)` arguments.
    Am(Vec<Val>),
    /// ngspice's `SFFM(vo va fc mdi fm td phasem phasec)` arguments.
    Sffm(Vec<Val>),
    /// SPICE's `EXP(v1 v2 td1 tau1 td2 tau2)` arguments.
    Exp(Vec<Val>),
    /// `PWL(...)` arguments, `r=` and `td=`.
    Pwl(Vec<Val>, Option<Val>, Option<Val>),
}

/// The kinds of `.emt` elements.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum EmtKind {
    /// `.emt vsrc3`
    Vsrc3,
    /// `.emt xfmr`
    Xfmr,
    /// `.emt xfmr3`
    Xfmr3,
    /// `.emt breaker`
    Breaker,
    /// `.emt switch` (gate-controlled by a Rust controller)
    Switch,
    /// `.emt igbt`
    Igbt,
    /// `.emt vext`
    Vext,
    /// `.emt iext`
    Iext,
    /// `.emt line`
    Line,
    /// `.emt mov` (surge arrester)
    Mov,
    /// `.emt nlind` (saturable inductor)
    Nlind,
}

/// A resistor's, capacitor's or inductor's temperature parameters as written.
#[derive(Clone, Debug, Default)]
pub(crate) struct RTemp {
    /// The temperature coefficients TC1 (1/K) and TC2 (1/K^2).
    pub tc: [Option<Val>; 2],
    /// The instance's temperature `temp=` (default the circuit's) and its offset `dtemp=`, C.
    pub t: [Option<Val>; 2],
    /// The exponential coefficient `tce=` (%/K: the factor `1.01^(TCE dT)`, ngspice's).
    pub tce: Option<Val>,
}

/// The model of a semiconductor resistor as written (`R n1 n2 [value] rmod [l=] [w=]`).
#[derive(Clone, Debug)]
pub(crate) struct RModelUse {
    /// The `.model ... R(...)` named.
    pub model: Name,
    /// The instance's length `l=` and width `w=`, m (defaults the model's `DEFL`/`DEFW`).
    pub lw: [Option<Val>; 2],
}

/// A diode's instance parameters as written (ngspice's `dio.c` names).
#[derive(Clone, Debug, Default)]
pub(crate) struct DInst {
    /// The area factor (`area=` or the unlabelled number after the model).
    pub area: Option<Val>,
    /// The multiplier `m=` (parallel devices).
    pub mult: Option<Val>,
    /// The perimeter factor `pj=` (the sidewall's).
    pub pj: Option<Val>,
    /// The instance's temperature `temp=`, C (then `dtemp=` is not used, as in ngspice).
    pub temp: Option<Val>,
    /// The offset `dtemp=` from the circuit's temperature, K.
    pub dtemp: Option<Val>,
}

/// The element kinds as written.
#[derive(Clone, Debug)]
pub(crate) enum ElemSyn {
    /// `R n1 n2 [value] [rmodel [l=] [w=]] [tc1= tc2= | tc=tc1[,tc2]] [tce=] [temp=] [dtemp=]
    /// [m=] [scale=]`
    R {
        /// n1, n2.
        nodes: [Name; 2],
        /// Resistance at TNOM, ohm (`None`: from the model's geometry).
        value: Option<Val>,
        /// Its temperature dependence, when any of it is given.
        temp: Option<Box<RTemp>>,
        /// The semiconductor resistor's model and geometry, when a model is named.
        model: Option<Box<RModelUse>>,
        /// ngspice's multiplier `m=` (elements in parallel) and `scale=`, when either is given.
        mult: Option<Box<[Option<Val>; 2]>>,
    },
    /// `L n1 n2 [value] [lmodel] [IC=] [tc1= tc2=] [temp=] [dtemp=] [m=] [scale=]`
    L {
        /// n1, n2.
        nodes: [Name; 2],
        /// Inductance at TNOM, H (`None`: the model's `IND`).
        value: Option<Val>,
        /// Initial current, A.
        ic: Option<Val>,
        /// Its temperature dependence, when any of it is given (`tce` unused).
        temp: Option<Box<RTemp>>,
        /// The `.model ... L(...)` named.
        model: Option<Name>,
        /// `m=` and `scale=`, as for `R`.
        mult: Option<Box<[Option<Val>; 2]>>,
    },
    /// `C n1 n2 [value] [cmodel] [IC=] [tc1= tc2=] [temp=] [dtemp=] [m=] [scale=]`
    C {
        /// n1, n2.
        nodes: [Name; 2],
        /// Capacitance at TNOM, F (`None`: the model's `CAP`).
        value: Option<Val>,
        /// Initial voltage, V.
        ic: Option<Val>,
        /// Its temperature dependence, when any of it is given (`tce` unused).
        temp: Option<Box<RTemp>>,
        /// The `.model ... C(...)` named.
        model: Option<Name>,
        /// `m=` and `scale=`, as for `R`.
        mult: Option<Box<[Option<Val>; 2]>>,
    },
    /// `K L1 L2 k`
    K {
        /// First inductor.
        l1: Name,
        /// Second inductor.
        l2: Name,
        /// Coupling coefficient.
        k: Val,
    },
    /// `V n+ n- waveform`
    V {
        /// n+, n-.
        nodes: [Name; 2],
        /// The waveform, V.
        wave: WaveSyn,
    },
    /// `I n+ n- waveform`
    I {
        /// n+, n-.
        nodes: [Name; 2],
        /// The waveform, A.
        wave: WaveSyn,
    },
    /// `S n1 n2 nc+ nc- model [ON|OFF]`
    S {
        /// n1, n2, nc+, nc-.
        nodes: [Name; 4],
        /// The SW model.
        model: Name,
        /// `ON` given.
        on: bool,
    },
    /// `T n1 n2 n3 n4 Z0= TD= [F= NL=]`: a lossless line (ports n1-n2 and n3-n4).
    T {
        /// n1, n2, n3, n4.
        nodes: [Name; 4],
        /// `key=value` parameters, keys lower-cased.
        params: Vec<(Name, Val)>,
    },
    /// `O n1 n2 n3 n4 model`: a lossy line of an LTRA model.
    O {
        /// n1, n2, n3, n4.
        nodes: [Name; 4],
        /// The LTRA model.
        model: Name,
    },
    /// `E|G n+ n- nc+ nc- gain` or `F|H n+ n- vname gain`: a linear controlled source.
    Ctrl {
        /// `e`, `f`, `g` or `h`.
        letter: char,
        /// n+, n-.
        nodes: [Name; 2],
        /// The control: nodes (E, G) or a voltage source (F, H).
        ctrl: CtrlSyn,
        /// The gain.
        gain: Val,
    },
    /// `W n1 n2 vname model [ON|OFF]`: a current-controlled switch.
    W {
        /// n1, n2.
        nodes: [Name; 2],
        /// The controlling voltage source.
        vsrc: Name,
        /// The CSW model.
        model: Name,
        /// `ON` given.
        on: bool,
    },
    /// `B n+ n- I={expr}` or `B n+ n- V={expr}`: a behavioural current or voltage source.
    B {
        /// n+, n-.
        nodes: [Name; 2],
        /// The expression: the current, A, or with `voltage` the voltage `v(n+) - v(n-)`, V.
        value: Val,
        /// `V=` (a voltage source), not `I=`.
        voltage: bool,
    },
    /// `D anode cathode model [area] [area=] [pj=] [m=] [temp=] [dtemp=]`
    D {
        /// Anode, cathode.
        nodes: [Name; 2],
        /// The D model.
        model: Name,
        /// The instance parameters as written.
        inst: Box<DInst>,
    },
    /// `X nodes... subckt params`
    X {
        /// The nodes connected to the ports, in order.
        nodes: Vec<Name>,
        /// The subcircuit.
        subckt: Name,
        /// Parameter values given on the line.
        params: Vec<(Name, Val)>,
    },
    /// `.emt KIND NAME nodes... key=list... flags...`
    Emt {
        /// The kind.
        kind: EmtKind,
        /// The nodes.
        nodes: Vec<Name>,
        /// `key=list` parameters as written.
        params: Vec<(Name, Vec<Token>)>,
        /// Words after the nodes.
        flags: Vec<Name>,
    },
}

/// What a controlled source reads.
#[derive(Clone, Debug)]
pub(crate) enum CtrlSyn {
    /// The voltage between two nodes (E, G).
    Nodes([Name; 2]),
    /// The current of a voltage source (F, H).
    Source(Name),
}

/// An element statement.
#[derive(Clone, Debug)]
pub(crate) struct ElemStmt {
    /// The element name, lower-cased (with its letter).
    pub name: Name,
    /// What it is.
    pub syn: ElemSyn,
}

/// A `.subckt` definition.
#[derive(Clone, Debug)]
pub(crate) struct Subckt {
    /// Its name.
    pub name: Name,
    /// Port node names.
    pub ports: Vec<Name>,
    /// Parameter defaults.
    pub params: Vec<(Name, Val)>,
    /// The body.
    pub body: Vec<Stmt>,
}

/// Model types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ModelType {
    /// Voltage-controlled switch.
    Sw,
    /// Diode.
    D,
    /// Lossy transmission line (SPICE LTRA).
    Ltra,
    /// Current-controlled switch (`IT`, `IH`, `RON`, `ROFF`).
    Csw,
    /// PSpice's voltage-controlled switch (`VON`, `VOFF`, `RON`, `ROFF`), read as an SW switch.
    Vswitch,
    /// ngspice's semiconductor resistor (`RSH`, `NARROW`, `SHORT`, `DEFW`, `DEFL`, `TC1`, ...).
    R,
    /// ngspice's capacitor model (`CAP`, `TC1`, `TC2`, `TNOM`).
    C,
    /// ngspice's inductor model (`IND`, `TC1`, `TC2`, `TNOM`).
    L,
}

/// A `.model` card.
#[derive(Clone, Debug)]
pub(crate) struct ModelSyn {
    /// Model name.
    pub name: Name,
    /// Type.
    pub mtype: ModelType,
    /// Parameters, names lower-cased.
    pub params: Vec<(Name, Val)>,
}

/// `.tran` as written.
#[derive(Clone, Debug)]
pub(crate) struct TranSyn {
    /// Where.
    pub span: Span,
    /// TSTEP, TSTOP, TSTART, TMAX.
    pub vals: Vec<Val>,
    /// `UIC` given.
    pub uic: bool,
}

/// A probe request as written.
#[derive(Clone, Debug)]
pub(crate) struct ProbeSyn {
    /// The label (the text as written, lower-cased).
    pub label: String,
    /// The measurement.
    pub what: ProbeWhat,
    /// Where.
    pub span: Span,
}

/// A `.meas tran` line as written.
#[derive(Clone, Debug)]
pub(crate) struct MeasSyn {
    /// The result's name.
    pub name: Name,
    /// Where the line starts.
    pub span: Span,
    /// What it computes.
    pub kind: super::meas::MeasKindSyn,
}

/// A statement.
#[derive(Clone, Debug)]
pub(crate) enum Stmt {
    /// An element.
    Elem(Box<ElemStmt>),
    /// `.param` definitions.
    Param(Vec<(Name, Val)>),
    /// A subcircuit definition.
    Subckt(Rc<Subckt>),
    /// A model.
    Model(Rc<ModelSyn>),
    /// `.tran`.
    Tran(TranSyn),
    /// `.save`/`.probe`/`.print`.
    Save {
        /// The probes named.
        probes: Vec<ProbeSyn>,
        /// Where `all` was written, if it was.
        all: Option<Span>,
    },
    /// `.meas tran NAME ...`.
    Meas(Box<MeasSyn>),
    /// `.ic v(node)=value ...`: initial node voltages.
    Ic(Vec<(Name, Val)>),
    /// `.temp T ...` or `.options temp=T`: the circuit temperature (degrees C), the first value
    /// of the line, and where it is written (`tnom` false); `.options tnom=T` (`tnom` true).
    Temp {
        /// The temperatures written (`.temp` may list several).
        vals: Vec<Val>,
        /// TNOM rather than TEMP.
        tnom: bool,
        /// Where.
        span: Span,
    },
    /// `.if (cond) ... [.elseif (cond) ...]... [.else ...] .endif` (ngspice): the branches in order, each
    /// with its condition (`None` for `.else`); the first whose condition is non-zero is elaborated.
    If(Vec<(Option<Val>, Vec<Stmt>)>),
}

/// A parsed file tree.
#[derive(Debug, Default)]
pub(crate) struct Parsed {
    /// The title line.
    pub title: String,
    /// The top-level statements (includes spliced in).
    pub stmts: Vec<Stmt>,
}
