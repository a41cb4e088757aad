//! The element families of the compiled network, one module each: its flat struct-of-arrays data
//! with named fields, its compile step (stamp pattern and values), its history, update and event
//! code. A family knows nothing of the others except through [`Cur`]; no I/O, no time stepping.

pub(crate) mod branch;
pub(crate) mod capacitor;
pub(crate) mod coupled;
pub(crate) mod line;
pub(crate) mod nonlinear;
pub(crate) mod saturable;
pub(crate) mod source;
pub(crate) mod supernode;
pub(crate) mod switch;
pub(crate) mod waves;

/// An elementary branch current (a -> b), used to evaluate element and source currents: an index
/// into the family that holds it.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Cur {
    /// A resistor (no state): conductance `g` (S) between MNA indices `a` and `b`.
    Res {
        /// Terminal a (MNA index).
        a: u32,
        /// Terminal b (MNA index).
        b: u32,
        /// Conductance, S.
        g: f64,
    },
    /// R-L branch `k` of [`branch::RlBranches`].
    Rl(u32),
    /// Capacitor `k` of [`capacitor::Capacitors`].
    Cap(u32),
    /// Port `k` of the coupled groups ([`coupled::CoupledGroups`]).
    Grp(u32),
    /// The solved branch current at unknown `k` of an MNA voltage source.
    Mna(u32),
    /// A current source: the value of source `src`.
    Isrc {
        /// Index into [`source::Sources`].
        src: u32,
    },
    /// Switching device `k` of [`switch::Switches`].
    Sw(u32),
    /// Port `k` of the lines ([`line::Lines`]): the current into the line at a conductor, out at
    /// its end's reference.
    Line(u32),
    /// Nonlinear device `k` of [`nonlinear::Nonlinear`].
    Nl(u32),
    /// Saturable inductor `k` of [`saturable::Saturables`].
    Sat(u32),
}

/// What an element of the circuit compiled to (for probes, controllers and error messages).
#[derive(Debug, Clone)]
pub(crate) enum ElemRef {
    /// Nothing to evaluate (a coupling, an element of a merged chain's inner part).
    None,
    /// One elementary branch current.
    Cur(Cur),
    /// A member of a merged series chain: the chain's current times `sign`.
    Chain {
        /// The chain's current.
        cur: Cur,
        /// +1 if the element is oriented along the chain.
        sign: f64,
    },
    /// A grounded voltage source fixing known node `node` (MNA index), `sign` +1 if `node` is its
    /// positive terminal.
    KnownSrc {
        /// The known node (MNA index).
        node: u32,
        /// +1 if the node is the positive terminal, -1 if the negative one.
        sign: f64,
    },
    /// A voltage source eliminated into a supernode: member `k` of [`supernode::Supernodes`].
    OffSrc {
        /// Index into the supernode members.
        k: u32,
    },
    /// An IGBT with its antiparallel diode: devices `sw` and `d` of [`switch::Switches`].
    Igbt {
        /// The IGBT's device index.
        sw: u32,
        /// The diode's device index.
        d: u32,
    },
    /// Switching device `k` (switch or diode).
    Switch(u32),
    /// A controlled current source (G, F) from `a` through the source to `b`: `gain` times `cur`
    /// (G: a unit conductance across its control nodes; F: its controlling source's current).
    Controlled {
        /// Terminal a (MNA index).
        a: u32,
        /// Terminal b (MNA index).
        b: u32,
        /// The controlling quantity.
        cur: Cur,
        /// Its gain (S or A/A).
        gain: f64,
    },
    /// Coupled series R-L branches: `m` ports from `grp_off` in the coupled groups.
    Group {
        /// First port in the coupled groups.
        grp_off: u32,
        /// Number of ports.
        m: u32,
    },
    /// A line: its `ports` ports from `port0` in [`line::Lines`] (end 1's conductors, then end 2's).
    Line {
        /// First port.
        port0: u32,
        /// Number of ports (twice the conductors).
        ports: u32,
    },
    /// A transformer: winding 1's series branch `w1` (if `series`), the magnetising resistance
    /// `rm`, and its `m` ports from `grp_off` in the coupled groups.
    Transformer {
        /// Winding 1's series branch (leakage R-L or resistor), when `series`.
        w1: Cur,
        /// Magnetising resistance, if finite.
        rm: Option<Cur>,
        /// First port in the coupled groups.
        grp_off: u32,
        /// Number of ports (windings).
        m: u32,
        /// Whether winding 1 has a series branch before the magnetising node.
        series: bool,
    },
}
