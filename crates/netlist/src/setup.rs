//! A validated netlist to a simulation ready to run, the one way `emt sim` and the Python package
//! (`emt.simulate`) run a netlist: the times (given, else `.tran`), the probes (given, else the
//! netlist's `.save`/`.probe`/`.print` selection, else every top-level node voltage), the probes
//! the `.meas` lines read (hidden columns after the output ones), lowering, the netlist's own
//! controller, and the run that hands the output rows from TSTART on to a sink. Prints nothing:
//! warnings are returned as text.

mod start;
pub use start::{Init, Started};

use crate::{parse, parse_probe, LoadOptions, Loaded, MeasKind, Netlist, NetlistError, ProbeError};
use crate::{ElementKind, ExprOp, NetlistControl, ProbeWhat};
use emt_analysis::meas::{Kind, Measurer};
use emt_core::{
    Controller, CoreError, RowsError, RunStats, SimError, SimOptions, Simulation, Sink, SinkError,
};
use std::path::Path;

/// Why a netlist cannot be set up for a run. Option names are the caller's to add (`--tstop` in
/// the CLI, `tstop=` in Python): the variants carry which value is missing or wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SetupError {
    /// No `.tran` and no stop time (or step) given.
    #[error("no `.tran` in the netlist and no {what}")]
    NoTran {
        /// `tstop` or `dt`.
        what: &'static str,
    },
    /// The time step is longer than the stop time.
    #[error("time step {dt} s is longer than the stop time {tstop} s")]
    StepAboveStop {
        /// Time step, s.
        dt: f64,
        /// Stop time, s.
        tstop: f64,
    },
    /// More probes requested than the netlist limit allows.
    #[error("{given} probes given, more than limit MAX_PROBES = {max}")]
    TooManyProbes {
        /// Probes requested.
        given: usize,
        /// The limit.
        max: usize,
    },
    /// Requested probes that are not probes of this netlist (each with its text and why).
    #[error("{}", probes.iter().map(|(p, e)| format!("probe `{p}`: {e}")).collect::<Vec<_>>().join("\n"))]
    BadProbes {
        /// The probe text as given and why it is refused.
        probes: Vec<(String, ProbeError)>,
    },
    /// Lowering the netlist failed (every diagnostic in the error).
    #[error(transparent)]
    Netlist(#[from] NetlistError),
    /// A probe of the netlist that the lowered circuit cannot measure.
    #[error("probe `{label}`: {source}")]
    Probe {
        /// The probe's label.
        label: String,
        /// Why.
        source: ProbeError,
    },
    /// The core refused the circuit or a probe; `at` is the element's file:line:col when the error
    /// names an element of the netlist, else the netlist file.
    #[error("{at}: {source}")]
    Core {
        /// Where.
        at: String,
        /// The core's error.
        source: CoreError,
    },
    /// A state file (`--load-state`) that this run cannot continue from.
    #[error("{file}: cannot continue from this state: {reason}")]
    State {
        /// The state file.
        file: String,
        /// Why.
        reason: String,
    },
    /// An initial node voltage that cannot be applied.
    #[error("initial voltage of node `{node}`: {reason}")]
    Initial {
        /// The node as given.
        node: String,
        /// Why.
        reason: String,
    },
}

/// Where the netlist comes from.
#[derive(Debug, Clone, Copy)]
pub enum Source<'a> {
    /// A file (includes relative to it).
    File(&'a Path),
    /// Netlist text, named `name` in diagnostics (includes relative to the working folder).
    Text {
        /// The name in diagnostics.
        name: &'a Path,
        /// The text.
        text: &'a str,
    },
}

/// Read, parse and validate a netlist from a file or from text (see [`crate::load_with`]).
pub fn load(source: Source<'_>, opts: &LoadOptions<'_>) -> Result<Loaded, NetlistError> {
    match source {
        Source::File(path) => crate::load_with(path, opts),
        Source::Text { name, text } => crate::load_str_with(name, text, &parse::RealFiles, opts),
    }
}

/// The times of a run, s.
#[derive(Debug, Clone, PartialEq)]
pub struct Times {
    /// Stop time, s.
    pub tstop: f64,
    /// Time step, s.
    pub dt: f64,
    /// The first time output, s (`.tran` TSTART; 0 without `.tran`).
    pub tstart: f64,
    /// Steps per output row: 1, unless the step was chosen finer than a `.tran` TSTEP that is a
    /// print interval (no TMAX, no given step).
    pub every: u64,
    /// Why the step is finer than TSTEP, for the caller to say (`None` when it is not).
    pub note: Option<String>,
    /// The step is coarser than the network asks for (limited per row or by `max_steps`): the
    /// caller says the note as a warning.
    pub coarse: bool,
    /// Rows every TSTEP sample a periodic source fewer than twice per period: a warning for the
    /// caller to say (`None` when they do not).
    pub alias: Option<String>,
}

/// The default limit of steps in one run (`emt sim --max-steps`, Python's `simulate`).
pub const DEFAULT_MAX_STEPS: f64 = 1e9;

/// The stop time and step: the given ones, else the netlist's `.tran`: TMAX as the step; without
/// TMAX, TSTEP is SPICE's print interval and the step is [`crate::choose_step`]'s integer fraction
/// of it (the output every TSTEP), no finer than `max_steps` steps over the run allow. Given values
/// must be positive and finite (the caller parses them).
pub fn times(
    nl: &Netlist,
    tstop: Option<f64>,
    dt: Option<f64>,
    max_steps: f64,
) -> Result<Times, SetupError> {
    let tran = nl.tran.as_ref();
    let tstop = match (tstop, tran) {
        (Some(s), _) => s,
        (None, Some(t)) => t.tstop,
        (None, None) => return Err(SetupError::NoTran { what: "tstop" }),
    };
    let (mut every, mut note, mut coarse, mut alias) = (1, None, false, None);
    let dt = match (dt, tran) {
        (Some(s), _) => s,
        (None, Some(t)) if t.tmax.is_none_or(|m| m <= 0.0) && t.tstep <= tstop => {
            let c = crate::choose_step(nl, t);
            // no finer than the step limit allows
            let fit = (max_steps * t.tstep / tstop).floor().max(1.0) as u64;
            every = c.every.min(fit);
            let dt = t.tstep / every as f64;
            alias = c
                .fastest
                .as_ref()
                .filter(|(f, _)| f * t.tstep >= 0.5)
                .map(|(f, what)| {
                    format!(
                    "`.tran` TSTEP {} s gives {:.3} rows per period of {what} ({f:.4e} Hz): rows \
                     one TSTEP apart cannot show it (they alias it); give a smaller TSTEP, or \
                     --every-step for a row at every step ({dt:.3e} s)",
                    t.tstep,
                    1.0 / (f * t.tstep),
                )
                });
            if every > 1 {
                let limit = if every < c.every {
                    ", limited by --max-steps".to_string()
                } else if c.need < dt * (1.0 - 1e-9) {
                    format!(
                        ", limited to {} steps per row: it needs {:.3e} s (give TMAX, the `.tran`'s \
                         fourth value, or --dt for a finer step)",
                        crate::MAX_STEPS_PER_TSTEP,
                        c.need
                    )
                } else {
                    String::new()
                };
                coarse = !limit.is_empty();
                note = Some(format!(
                    "`.tran` TSTEP {} s is the print interval: step {dt:.6e} s ({every} steps per row) for {}{limit}",
                    t.tstep, c.reason,
                ));
            }
            dt
        }
        (None, Some(t)) => t.dt(),
        (None, None) => return Err(SetupError::NoTran { what: "dt" }),
    };
    let tstart = tran.map_or(0.0, |t| t.tstart);
    if dt > tstop {
        return Err(SetupError::StepAboveStop { dt, tstop });
    }
    Ok(Times {
        tstop,
        dt,
        tstart,
        every,
        note,
        coarse,
        alias,
    })
}

/// The probes (label, what): `requested` (probe texts, labels lower-cased) when not empty, else the
/// netlist's selection, else every top-level node voltage. Every bad requested probe is reported.
pub fn select_probes(
    nl: &Netlist,
    requested: &[String],
) -> Result<Vec<(String, ProbeWhat)>, SetupError> {
    if requested.is_empty() {
        return Ok(if nl.probes.is_empty() {
            nl.top_nodes
                .iter()
                .map(|n| (format!("v({n})"), ProbeWhat::V(n.clone(), None)))
                .collect()
        } else {
            nl.probes
                .iter()
                .map(|p| (p.label.clone(), p.what.clone()))
                .collect()
        });
    }
    // requested probes replace the netlist's and are bounded by the same limit
    let max = crate::limits::MAX_PROBES;
    if requested.len() > max {
        return Err(SetupError::TooManyProbes {
            given: requested.len(),
            max,
        });
    }
    let mut probes = Vec::new();
    let mut bad = Vec::new();
    for p in requested {
        match parse_probe(p).and_then(|w| nl.check_probe(&w).map(|_| w)) {
            Ok(w) => probes.push((p.to_ascii_lowercase(), w)),
            Err(e) => bad.push((p.clone(), e)),
        }
    }
    if bad.is_empty() {
        Ok(probes)
    } else {
        Err(SetupError::BadProbes { probes: bad })
    }
}

/// Set initial node voltages as `.ic` does (UIC): every capacitor touching a listed node starts at
/// the difference of its nodes' values (a node not listed is 0). A node the netlist does not have,
/// or a capacitor whose initial voltage the netlist already sets (`IC=` or `.ic`), is an error: the
/// value would otherwise be ignored.
pub fn set_initial_voltages(nl: &mut Netlist, v0: &[(String, f64)]) -> Result<(), SetupError> {
    let mut at = std::collections::HashMap::new();
    for (n, v) in v0 {
        let name = n.trim().to_ascii_lowercase();
        if !(nl.nodes.contains(&name) || name == "0" || name == "gnd") {
            return Err(SetupError::Initial {
                node: n.clone(),
                reason: "no such node in the netlist".into(),
            });
        }
        if !v.is_finite() {
            return Err(SetupError::Initial {
                node: n.clone(),
                reason: format!("the value {v} is not finite"),
            });
        }
        at.insert(name, *v);
    }
    let value = |n: &str| at.get(n).copied().unwrap_or(0.0);
    for e in &mut nl.elements {
        if let ElementKind::Capacitor { a, b, ic, .. } = &mut e.kind {
            if !(at.contains_key(a.as_str()) || at.contains_key(b.as_str())) {
                continue;
            }
            if ic.is_some() {
                let node = if at.contains_key(a.as_str()) { &a } else { &b };
                return Err(SetupError::Initial {
                    node: node.to_string(),
                    reason: format!(
                        "{}: capacitor `{}` already has an initial voltage (IC= or .ic)",
                        e.span, e.name
                    ),
                });
            }
            *ic = Some(value(a) - value(b));
        }
    }
    Ok(())
}

/// A simulation ready to run: the simulation with its probes, its controller and its times.
pub struct Prepared {
    /// The simulation, probes added (the output columns, then the measurements' hidden ones).
    pub sim: Simulation,
    /// The netlist's own controller, when it has something to do.
    pub control: Option<NetlistControl>,
    /// The times.
    pub times: Times,
    /// The output columns (the first probes; the others are read by the measurements only).
    pub columns: usize,
    /// The `.meas` evaluator (`None` without measurements).
    pub meas: Option<Measurer>,
    /// Warnings for the caller to show (an IGBT that no controller drives).
    pub warnings: Vec<String>,
    /// The columns computed per row when some are probe expressions (`None`: the probes are the
    /// columns).
    calc: Option<Calc>,
}

impl Prepared {
    /// Start in the periodic steady state of the sources (`emt sim --init steady`), with what the
    /// netlist's own controller sets at t = 0 (its closed `.emt switch`es, its sources' `init=`).
    /// Call before the run.
    ///
    /// # Errors
    /// [`SetupError::Core`] with the element's file:line:col when the network has no steady state
    /// (`emt_core::CoreError::SteadyState`) or a matrix is singular.
    pub fn start_steady(&mut self, nl: &Netlist, file: &Path) -> Result<(), SetupError> {
        let (closed, inits) = match &self.control {
            Some(c) => (c.closed_at_start().to_vec(), c.initial_values().to_vec()),
            None => (Vec::new(), Vec::new()),
        };
        self.sim
            .start_steady_with(&closed, &inits)
            .map_err(|e| core_error(nl, file, e))
    }
}

/// A core build error with where it points: the element's file:line:col when it names one of the
/// netlist's elements, else the netlist file.
fn core_error(nl: &Netlist, file: &Path, source: CoreError) -> SetupError {
    let named = match &source {
        CoreError::InvalidValue { element, .. }
        | CoreError::WrongElement { element, .. }
        | CoreError::LineTooShort { element, .. }
        | CoreError::LineTooLong { element, .. }
        | CoreError::SteadyState { element, .. }
        | CoreError::OperatingPoint { name: element, .. } => Some(element.as_str()),
        _ => None,
    };
    let at = match named.and_then(|n| nl.elements.iter().find(|x| x.name == n)) {
        Some(el) => el.span.to_string(),
        None => file.display().to_string(),
    };
    SetupError::Core { at, source }
}

/// Lower `nl` (read from `file`) to a simulation with `probes` as its output columns, the
/// measurements' probes after them, and the netlist's controller; `opts` are the simulation's
/// options (`opts.dt` is used as given: pass `times.dt`; `opts.record_every` becomes
/// `times.every`).
pub fn prepare(
    nl: &Netlist,
    file: &Path,
    probes: &[(String, ProbeWhat)],
    times: Times,
    mut opts: SimOptions,
) -> Result<Prepared, SetupError> {
    let columns = probes.len();
    let mut all = probes.to_vec();
    let kinds = meas_kinds(nl, &mut all);
    let meas = (!kinds.is_empty())
        .then(|| Measurer::new(&kinds, all.iter().map(|p| p.0.clone()).collect()));
    let built = crate::build(nl)?;
    let (leaves, calc) = compile_columns(&all);
    let mut core_probes = Vec::with_capacity(leaves.len());
    for (label, w) in &leaves {
        core_probes.push(built.probe(w).map_err(|source| SetupError::Probe {
            label: label.clone(),
            source,
        })?);
    }
    let control = built.control.clone();
    let control = control.is_needed().then_some(control);
    let warnings = nl
        .elements
        .iter()
        .filter(|e| matches!(e.kind, ElementKind::Igbt { ctrl: None, .. }))
        .map(|e| {
            format!(
                "{}: IGBT `{}` has no `ctrl=` and no controller drives it in `emt sim`: it stays off",
                e.span, e.name
            )
        })
        .collect();
    opts.record_every = u32::try_from(times.every).unwrap_or(u32::MAX);
    let mut sim = Simulation::new(built.circuit, opts).map_err(|e| core_error(nl, file, e))?;
    for p in core_probes {
        sim.add_probe(p).map_err(|source| SetupError::Core {
            at: file.display().to_string(),
            source,
        })?;
    }
    Ok(Prepared {
        sim,
        control,
        times,
        columns,
        meas,
        warnings,
        calc,
    })
}

/// One computed column: a probe's value, or a probe expression's postfix program over the
/// probes' values.
#[derive(Debug, Clone)]
enum Col {
    Probe(usize),
    Expr(Vec<Op>),
}

/// A probe expression's operation, its probes as indices into the simulation's probe values.
#[derive(Debug, Clone, Copy)]
enum Op {
    Probe(usize),
    Num(f64),
    Neg,
    Add,
    Sub,
    Mul,
    Div,
    Call(crate::ProbeFn),
}

/// The columns computed from the simulation's probe values when some are probe expressions:
/// one per output and measurement column, with the row and stack buffers of their evaluation.
#[derive(Debug, Clone)]
struct Calc {
    cols: Vec<Col>,
    row: Vec<f64>,
    stack: Vec<f64>,
}

impl Calc {
    /// Evaluate every column from the probe values `v` into the row.
    fn eval(&mut self, v: &[f64]) {
        for (out, c) in self.row.iter_mut().zip(&self.cols) {
            *out = match c {
                Col::Probe(k) => v[*k],
                Col::Expr(ops) => {
                    let st = &mut self.stack;
                    let mut n = 0;
                    for op in ops {
                        match *op {
                            Op::Probe(k) => {
                                st[n] = v[k];
                                n += 1;
                            }
                            Op::Num(x) => {
                                st[n] = x;
                                n += 1;
                            }
                            Op::Neg => st[n - 1] = -st[n - 1],
                            Op::Call(f) => st[n - 1] = f.apply(st[n - 1]),
                            Op::Add | Op::Sub | Op::Mul | Op::Div => {
                                let (a, b) = (st[n - 2], st[n - 1]);
                                n -= 1;
                                st[n - 1] = match *op {
                                    Op::Add => a + b,
                                    Op::Sub => a - b,
                                    Op::Mul => a * b,
                                    _ => a / b,
                                };
                            }
                        }
                    }
                    st[0]
                }
            };
        }
    }
}

/// The simulation's probes for the columns `all` (label, simple probe) and, when some columns are
/// probe expressions, how to compute the columns from them. Without expressions the probes are the
/// columns, one to one; with them, the simple columns keep their place and the expressions' leaves
/// not among them follow.
fn compile_columns(all: &[(String, ProbeWhat)]) -> (Vec<(String, ProbeWhat)>, Option<Calc>) {
    let mut leaves: Vec<(String, ProbeWhat)> = Vec::with_capacity(all.len());
    let mut cols = Vec::with_capacity(all.len());
    for (label, w) in all {
        if !matches!(w, ProbeWhat::Expr(_)) {
            cols.push(Col::Probe(leaves.len()));
            leaves.push((label.clone(), w.clone()));
        } else {
            cols.push(Col::Probe(usize::MAX));
        }
    }
    let mut depth = 1;
    for (c, (label, w)) in cols.iter_mut().zip(all) {
        let ProbeWhat::Expr(x) = w else { continue };
        depth = depth.max(x.depth());
        let mut ops = Vec::with_capacity(x.ops.len());
        for o in &x.ops {
            ops.push(match o {
                ExprOp::Probe(p) => {
                    let k = match leaves.iter().position(|(_, q)| q == p) {
                        Some(k) => k,
                        None => {
                            leaves.push((label.clone(), p.clone()));
                            leaves.len() - 1
                        }
                    };
                    Op::Probe(k)
                }
                ExprOp::Num(b) => Op::Num(f64::from_bits(*b)),
                ExprOp::Neg => Op::Neg,
                ExprOp::Add => Op::Add,
                ExprOp::Sub => Op::Sub,
                ExprOp::Mul => Op::Mul,
                ExprOp::Div => Op::Div,
                ExprOp::Call(f) => Op::Call(*f),
            });
        }
        *c = Col::Expr(ops);
    }
    let any = cols.iter().any(|c| matches!(c, Col::Expr(_)));
    let calc = any.then(|| Calc {
        row: vec![0.0; cols.len()],
        cols,
        stack: vec![0.0; depth],
    });
    (leaves, calc)
}

/// The probe measurements of `nl` (in the order of `Netlist::meas` without the `PARAM=` ones),
/// their signals as column indices; `probes` is extended with the probes they read that are not
/// columns already.
fn meas_kinds(nl: &Netlist, probes: &mut Vec<(String, ProbeWhat)>) -> Vec<Kind<usize>> {
    let mut kinds = Vec::new();
    for m in &nl.meas {
        if let MeasKind::Probe(k) = &m.kind {
            kinds.push(k.map(
                &mut |p| match probes.iter().position(|(_, w)| *w == p.what) {
                    Some(i) => i,
                    None => {
                        probes.push((p.label.clone(), p.what.clone()));
                        probes.len() - 1
                    }
                },
            ));
        }
    }
    kinds
}

/// The sink of [`Prepared::run`]: the measurements see every row from TSTART on, the output its
/// columns, `go` every step.
struct Rows<'a> {
    out: &'a mut dyn Sink,
    go: &'a mut dyn FnMut(f64) -> bool,
    tstart: f64,
    columns: usize,
    meas: Option<&'a mut Measurer>,
    calc: Option<&'a mut Calc>,
}

impl Sink for Rows<'_> {
    fn record(&mut self, t: f64, values: &[f64]) -> Result<bool, SinkError> {
        let mut go_on = true;
        if t >= self.tstart {
            let values = match self.calc.as_mut() {
                Some(c) => {
                    c.eval(values);
                    &c.row[..]
                }
                None => values,
            };
            if let Some(m) = self.meas.as_mut() {
                m.step(t, values);
            }
            go_on = self.out.record(t, &values[..self.columns])?;
        }
        Ok((self.go)(t) && go_on)
    }

    /// Blocks when the output takes them and no probe expression is computed from the row.
    fn block_rows(&self) -> usize {
        if self.calc.is_none() {
            self.out.block_rows()
        } else {
            1
        }
    }

    /// As [`Rows::record`] row by row, the output's rows (from TSTART up to the row whose `go`
    /// stops the run) passed on in one block; when the whole block is output and nothing is
    /// measured, `go` is called once for it, with its last row's time.
    fn record_rows(&mut self, n: usize, rows: &[f64]) -> Result<bool, RowsError> {
        let w = n + 1;
        if self.calc.is_some() || n != self.columns {
            for r in rows.chunks_exact(w) {
                match self.record(r[0], &r[1..]) {
                    Ok(true) => {}
                    Ok(false) => return Ok(false),
                    Err(source) => return Err(RowsError { t: r[0], source }),
                }
            }
            return Ok(true);
        }
        let last = rows.len().saturating_sub(w);
        if self.meas.is_none() && rows.first().is_some_and(|&t| t >= self.tstart) {
            // every row passed on, nothing measured: `go` once, with the block's last time
            let passed = self.out.record_rows(n, rows)?;
            return Ok((self.go)(rows[last]) && passed);
        }
        let (mut first, mut end, mut go_on) = (None, rows.len(), true);
        for (i, r) in rows.chunks_exact(w).enumerate() {
            let t = r[0];
            if t >= self.tstart {
                first.get_or_insert(i);
                if let Some(m) = self.meas.as_mut() {
                    m.step(t, &r[1..]);
                }
            }
            if !(self.go)(t) {
                (end, go_on) = ((i + 1) * w, false);
                break;
            }
        }
        let passed = match first {
            Some(i) => self.out.record_rows(n, &rows[i * w..end])?,
            None => true,
        };
        Ok(go_on && passed)
    }
}

impl Prepared {
    /// Run to the stop time: `out` receives the output columns of every step from TSTART on (its
    /// `false` stops the run after that row), `go` is called with the time of every step, before
    /// TSTART too, after the row was passed on (its `false` stops the run there: polling for stop
    /// requests). An `out` that takes blocks of rows ([`Sink::block_rows`]) gets them a block at
    /// a time, and `go` is then called once per block of output rows without measurements, with
    /// its last time (a stop takes effect at the end of a block).
    pub fn run(
        &mut self,
        out: &mut dyn Sink,
        go: &mut dyn FnMut(f64) -> bool,
    ) -> Result<RunStats, SimError> {
        self.run_until(self.times.tstop, out, go)
    }

    /// [`Prepared::run`] to `t_end` (s, rounded to the step grid, at most the stop time): a run
    /// continued by later calls is the same run (a snapshot is taken between two calls).
    pub fn run_until(
        &mut self,
        t_end: f64,
        out: &mut dyn Sink,
        go: &mut dyn FnMut(f64) -> bool,
    ) -> Result<RunStats, SimError> {
        let mut controllers: Vec<&mut dyn Controller> = Vec::new();
        if let Some(c) = self.control.as_mut() {
            controllers.push(c);
        }
        let mut rows = Rows {
            out,
            go,
            tstart: self.times.tstart,
            columns: self.columns,
            meas: self.meas.as_mut(),
            calc: self.calc.as_mut(),
        };
        self.sim
            .run(t_end.min(self.times.tstop), &mut controllers, &mut rows)
    }

    /// Every measurement's result in netlist order (`PARAM=` ones evaluated from the earlier
    /// ones); a measurement without a finite value has the reason.
    pub fn meas_results(&self, nl: &Netlist) -> Vec<(String, Result<f64, String>)> {
        let mut probe = self
            .meas
            .as_ref()
            .map(Measurer::results)
            .unwrap_or_default()
            .into_iter();
        let mut out: Vec<(String, Result<f64, String>)> = Vec::new();
        for meas in &nl.meas {
            let r = match &meas.kind {
                MeasKind::Probe(_) => probe
                    .next()
                    .unwrap_or_else(|| Err("internal: no result".into())),
                MeasKind::Param(e) => e.eval(&|n| {
                    // the last result of that name so far (a name may be defined again)
                    out.iter()
                        .rev()
                        .find(|(name, _)| name == n)
                        .map(|(_, r)| r.as_ref().ok().copied())
                }),
                MeasKind::Failed(why) => Err(why.clone()),
            };
            let r = r.and_then(|v| {
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(format!("the value is {v}"))
                }
            });
            out.push((meas.name.clone(), r));
        }
        out
    }
}
