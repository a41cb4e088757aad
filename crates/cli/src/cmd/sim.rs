//! `emt sim`: simulate a netlist and stream the probed waveforms to CSV (file or stdout) or COMTRADE.
//!
//! Parses the arguments, runs and reports; formats no numbers for files: the writers of emt-analysis
//! (picked by `create_writer_with`) do, on threads of their own.

use crate::exit::{CmdResult, Exit};
use emt_analysis::atomic::partial_path;
use emt_analysis::{
    ChannelSpec, CsvWriter, Error as WriteError, FileFormat, RowSink, WriterOptions,
};
use emt_core::{Controller, RunStats, SimError, SimOptions, Simulation, Sink, SinkError};
use emt_netlist::{Netlist, NetlistError, ProbeWhat, Severity};
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Arguments of `emt sim`.
#[derive(clap::Args)]
pub struct Args {
    /// The netlist file (SPICE subset, see docs/netlist.md).
    pub netlist: PathBuf,
    /// Stop time, s (SPICE suffixes allowed: 200m); default the netlist's `.tran` TSTOP.
    #[arg(long, value_name = "S")]
    pub tstop: Option<String>,
    /// Time step, s (SPICE suffixes allowed: 1u); default `.tran` TMAX, else TSTEP.
    #[arg(long, value_name = "S")]
    pub dt: Option<String>,
    /// A probe: v(node), v(n1,n2) or i(element); `x1.node`, `x1.r3` inside instances. Repeatable.
    /// Default: the netlist's .save/.probe/.print selection, else all top-level node voltages.
    #[arg(long = "probe", value_name = "EXPR")]
    pub probes: Vec<String>,
    /// Output: `out.csv`, `out.cfg` (COMTRADE, `.dat` beside it), or `-` for CSV on standard output
    /// (the default).
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Refuse up front a run that needs more time steps than this.
    #[arg(long, value_name = "N", default_value_t = crate::exit::DEFAULT_MAX_STEPS)]
    pub max_steps: f64,
    /// Print the step loop's statistics and profile by phase to standard error.
    #[arg(long)]
    pub stats: bool,
    /// Write the `.meas tran` results to this JSON file (`{"name": value, ...}`, `null` for a
    /// measurement without a value); they are printed on standard error in any case.
    #[arg(long, value_name = "FILE.json")]
    pub meas_out: Option<PathBuf>,
    /// Threads for the subnetworks of a network split at its lines (default: all cores; 1: one
    /// after the other). The results are the same bits on any thread count.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Split the network at its lines into subnetworks: `auto` (engines of at least 64 nodes,
    /// the parts between lines grouped in node order; one engine when that leaves one), `never`
    /// (one engine), `always` (every part its own engine), or N (engines of at least N nodes).
    #[arg(long, value_name = "WHEN", default_value = "auto")]
    pub split: String,
}

/// The `--split` value.
fn split_mode(s: &str) -> Result<emt_core::SplitMode, Exit> {
    match s {
        "auto" => Ok(emt_core::SplitMode::Auto),
        "never" => Ok(emt_core::SplitMode::Never),
        "always" => Ok(emt_core::SplitMode::Always),
        _ => match s.parse::<usize>() {
            Ok(n) if n > 0 => Ok(emt_core::SplitMode::MinNodes(n)),
            _ => Err(Exit::bad_input(format!(
                "--split `{s}`: expected auto, never, always or a node count (> 0)"
            ))),
        },
    }
}

/// `--threads N` (default all cores) as the size of the process's rayon pool, on which the
/// subnetworks of a split network run; whether they run in parallel (N > 1). `--threads 0` is
/// bad input. The pool is started once per process (a second call keeps the first size).
pub(crate) fn global_threads(threads: Option<usize>) -> Result<bool, Exit> {
    let n = match threads {
        Some(0) => return Err(Exit::bad_input("--threads 0: need at least 1")),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    if n > 1 {
        // an error means the pool exists already (its size stays): not a failure
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
    }
    Ok(n > 1)
}

fn seconds(s: &str, what: &str) -> Result<f64, Exit> {
    match emt_netlist::parse_number(s.trim()) {
        Some(v) if v > 0.0 && v.is_finite() => Ok(v),
        _ => Err(Exit::bad_input(format!(
            "--{what} `{s}` is not a positive time in seconds"
        ))),
    }
}

/// The CSV text: header `time,probe...`, then one row per step from TSTART, numbers with at least 10
/// Passes the rows from TSTART on to the output, stops the run at the first recorded step after
/// Ctrl-C (`crate::interrupt`), after passing that step on, or when the output fails (the error is
/// kept for the report), and remembers the last recorded time.
struct Recording<'a> {
    /// The output writer.
    out: &'a mut dyn RowSink,
    /// Rows before this time (s) are not written.
    tstart: f64,
    /// The last recorded time, s.
    last_t: Option<f64>,
    /// Stopped by Ctrl-C.
    interrupted: bool,
    /// The output's first error (the run stopped there).
    failed: Option<WriteError>,
    /// The output columns: the first values of a row (the others are read by the measurements).
    columns: usize,
    /// The `.meas` evaluator, given every recorded row from TSTART on.
    meas: Option<&'a mut emt_analysis::meas::Measurer>,
}

impl Sink for Recording<'_> {
    fn record(&mut self, t: f64, values: &[f64]) -> Result<bool, SinkError> {
        if t >= self.tstart {
            if let Some(m) = self.meas.as_mut() {
                m.step(t, values);
            }
        }
        let go_on = t < self.tstart
            || match self.out.write_row(t, &values[..self.columns]) {
                Ok(()) => true,
                Err(e) => {
                    self.failed = Some(e);
                    false
                }
            };
        self.last_t = Some(t);
        if crate::interrupt::requested() {
            self.interrupted = true;
            return Ok(false);
        }
        Ok(go_on)
    }
}

/// How a run ended, for the output files.
enum Ending {
    /// Reached the stop time: the file goes to its final name.
    Complete,
    /// Stopped by Ctrl-C: the rows so far go to `<name>.partial.<ext>`, marked with this note
    /// ("interrupted (Ctrl-C) at t = ... s of ... s"); exit code 130.
    Interrupted(String),
    /// The simulation failed: the rows so far go to `<name>.partial.<ext>` with this note; exit 1.
    Failed(String),
}

/// A run's outcome: the simulation's result, how it ended, and the output's first error.
struct Outcome {
    /// The simulation's result.
    result: Result<RunStats, SimError>,
    /// How the run ended.
    ending: Ending,
    /// The output's first error, if the output failed (the run stopped there).
    failed: Option<WriteError>,
}

/// A simulation ready to run: the simulation with its probes, its controller and its times.
struct Prepared {
    /// The simulation, probes added.
    sim: Simulation,
    /// The netlist's own controller, when it has something to do.
    control: Option<emt_netlist::NetlistControl>,
    /// Stop time, s.
    tstop: f64,
    /// The first time written, s (`.tran` TSTART).
    tstart: f64,
    /// The output columns (the first probes; the others are for the measurements).
    columns: usize,
    /// The `.meas` evaluator.
    meas: Option<emt_analysis::meas::Measurer>,
}

impl Prepared {
    /// Run to the stop time, the rows from TSTART to `out`.
    fn run(&mut self, out: &mut dyn RowSink) -> Outcome {
        let mut controllers: Vec<&mut dyn Controller> = Vec::new();
        if let Some(c) = self.control.as_mut() {
            controllers.push(c);
        }
        let mut w = Recording {
            out,
            tstart: self.tstart,
            last_t: None,
            interrupted: false,
            failed: None,
            columns: self.columns,
            meas: self.meas.as_mut(),
        };
        let tstop = self.tstop;
        let result = self.sim.run(tstop, &mut controllers, &mut w);
        let reached = w
            .last_t
            .map_or_else(|| "no step".to_string(), |t| format!("t = {t} s"));
        let ending = match &result {
            Ok(_) if w.interrupted => Ending::Interrupted(format!(
                "interrupted ({}) at {reached} of {tstop} s",
                crate::interrupt::reason()
            )),
            Ok(_) => Ending::Complete,
            Err(e) => Ending::Failed(format!("simulation failed after {reached}: {e}")),
        };
        Outcome {
            result,
            ending,
            failed: w.failed,
        }
    }
}

/// The `--stats` table of `emt sim` and `emt run`: speed, solver counts and the step loop's profile by
/// phase (`emt_core::PhaseTimes`; the phases other than factorisation are sampled estimates).
pub(crate) fn stats_table(s: &emt_core::RunStats, simulated_s: f64) -> String {
    use std::fmt::Write as _;
    let p = &s.phases;
    let run = p.run_ns as f64 * 1e-9;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "  step loop: {:.3} s wall for {:.4} s simulated = {:.3} s per simulated second, {:.0} steps/s, {:.0} ns/step",
        run,
        simulated_s,
        if simulated_s > 0.0 { run / simulated_s } else { f64::NAN },
        s.steps as f64 / run.max(1e-12),
        p.run_ns as f64 / (s.steps.max(1)) as f64
    );
    let _ = writeln!(
        o,
        "  network: {} unknowns, {} nonzeros in L+U (critical path {}); {} solves, {} re-solves (max {} in a step), {} interpolated events",
        s.unknowns, s.lu_nonzeros, s.solve_critical_path, s.solves, s.resolves, s.max_resolves_in_step, s.interpolated_events
    );
    let _ = writeln!(
        o,
        "  subnetworks: {} (independent parts of the matrix, e.g. cut by lines; the largest has {} unknowns)",
        s.subnetworks, s.largest_subnetwork
    );
    if s.parts > 0 {
        let _ = writeln!(
            o,
            "  split at lines: {} engines, each its own matrix, switching events and interpolation",
            s.parts
        );
    }
    let _ = writeln!(
        o,
        "  switching states: {} factorisations, {} cache hits, {} cached",
        s.factorisations, s.cache_hits, s.cached_states
    );
    let phases = [
        ("assembly (sources, history injections)", p.assembly_ns),
        ("triangular solve", p.solve_ns),
        ("history update (branch states)", p.update_ns),
        ("switching (events, interpolation, cache)", p.switching_ns),
        ("factorisation (cache misses, measured)", p.factorise_ns),
        ("controllers", p.controllers_ns),
        ("output (probes, sink)", p.output_ns),
    ];
    let listed: u64 = phases.iter().map(|x| x.1).sum();
    let _ = writeln!(
        o,
        "  {:<42} {:>9} {:>7} {:>9}   ({} of {} steps timed, {} dropped as descheduled)",
        "phase", "s", "%", "ns/step", p.sampled_steps, s.steps, p.dropped_samples
    );
    let other = p.run_ns.saturating_sub(listed);
    for (name, ns) in phases
        .iter()
        .copied()
        .chain([("other (checks, loop; time descheduled)", other)])
    {
        let _ = writeln!(
            o,
            "  {:<42} {:>9.4} {:>6.1}% {:>9.1}",
            name,
            ns as f64 * 1e-9,
            100.0 * ns as f64 / p.run_ns.max(1) as f64,
            ns as f64 / s.steps.max(1) as f64
        );
    }
    o
}

/// Load the netlist, printing its diagnostics; an empty file or a netlist with errors is bad input.
/// With `own_probes` false (`--probe` given), the netlist's own output selection is skipped.
pub(crate) fn load(path: &Path, own_probes: bool) -> Result<emt_netlist::Loaded, Exit> {
    if std::fs::metadata(path).is_ok_and(|m| m.is_file() && m.len() == 0) {
        return Err(Exit::bad_input(format!(
            "{}: the netlist is empty (a title line, elements and a `.tran` are expected)",
            path.display()
        )));
    }
    let opts = emt_netlist::LoadOptions {
        own_probes,
        ..Default::default()
    };
    let loaded = match emt_netlist::load_with(path, &opts) {
        Ok(l) => l,
        Err(NetlistError::Invalid { diagnostics }) => {
            for d in &diagnostics {
                eprintln!("{d}");
            }
            let n = diagnostics
                .iter()
                .filter(|d| d.severity == Severity::Error)
                .count();
            return Err(Exit::bad_input(format!(
                "{n} error(s) in {}",
                path.display()
            )));
        }
        Err(e) => return Err(Exit::bad_input(e)),
    };
    for d in &loaded.diagnostics {
        eprintln!("{d}");
    }
    Ok(loaded)
}

/// The stop time, the time step and TSTART (s): the command line's, else the netlist's `.tran`;
/// a run longer than `--max-steps` is refused.
fn times(args: &Args, nl: &Netlist) -> Result<(f64, f64, f64), Exit> {
    let tran = nl.tran.as_ref();
    let tstop = match (&args.tstop, tran) {
        (Some(s), _) => seconds(s, "tstop")?,
        (None, Some(t)) => t.tstop,
        (None, None) => {
            return Err(Exit::bad_input(format!(
                "{}: no `.tran` in the netlist and no --tstop",
                args.netlist.display()
            )))
        }
    };
    let dt = match (&args.dt, tran) {
        (Some(s), _) => seconds(s, "dt")?,
        (None, Some(t)) => t.dt(),
        (None, None) => {
            return Err(Exit::bad_input(format!(
                "{}: no `.tran` in the netlist and no --dt",
                args.netlist.display()
            )))
        }
    };
    let tstart = tran.map_or(0.0, |t| t.tstart);
    if dt > tstop {
        return Err(Exit::bad_input(format!(
            "time step {dt} s is longer than the stop time {tstop} s"
        )));
    }
    crate::exit::check_steps(
        &args.netlist.display().to_string(),
        tstop,
        dt,
        args.max_steps,
    )?;
    Ok((tstop, dt, tstart))
}

/// The probes (label, what): the command line's, else the netlist's selection, else all top-level
/// node voltages.
fn select_probes(args: &Args, nl: &Netlist) -> Result<Vec<(String, ProbeWhat)>, Exit> {
    if !args.probes.is_empty() {
        // the command line's probes replace the netlist's and are bounded by the same limit
        let max = emt_netlist::limits::MAX_PROBES;
        if args.probes.len() > max {
            return Err(Exit::bad_input(format!(
                "--probe: {} probes given, more than limit MAX_PROBES = {max}",
                args.probes.len()
            )));
        }
        let mut probes = Vec::new();
        let mut bad = Vec::new();
        for p in &args.probes {
            match emt_netlist::parse_probe(p).and_then(|w| nl.check_probe(&w).map(|_| w)) {
                Ok(w) => probes.push((p.to_ascii_lowercase(), w)),
                Err(e) => bad.push(format!("--probe `{p}`: {e}")),
            }
        }
        if !bad.is_empty() {
            return Err(Exit::bad_input(bad.join("\n")));
        }
        Ok(probes)
    } else if !nl.probes.is_empty() {
        Ok(nl
            .probes
            .iter()
            .map(|p| (p.label.clone(), p.what.clone()))
            .collect())
    } else {
        Ok(nl
            .top_nodes
            .iter()
            .map(|n| (format!("v({n})"), ProbeWhat::V(n.clone(), None)))
            .collect())
    }
}

/// Refuse (exit 2, before anything is written) an output that is the netlist or a file it includes:
/// `emt sim net.cir -o net.cir` would otherwise replace the input with the waveforms.
fn refuse_overwriting_inputs(
    out: &Path,
    format: FileFormat,
    netlist: &Path,
    nl: &Netlist,
) -> Result<(), Exit> {
    let mut outputs = vec![out.to_path_buf()];
    if format == FileFormat::Comtrade {
        outputs.push(emt_analysis::comtrade::dat_path(out));
    }
    let mut inputs: Vec<PathBuf> = vec![netlist.to_path_buf()];
    for e in &nl.elements {
        let f = Path::new(&*e.span.file);
        if !inputs.iter().any(|p| p == f) {
            inputs.push(f.to_path_buf());
        }
    }
    let inputs: Vec<(PathBuf, PathBuf)> = inputs
        .into_iter()
        .filter_map(|p| std::fs::canonicalize(&p).ok().map(|c| (p, c)))
        .collect();
    for o in &outputs {
        let Ok(co) = std::fs::canonicalize(o) else {
            continue; // not there yet: it cannot be an input
        };
        if let Some((p, _)) = inputs.iter().find(|(_, c)| *c == co) {
            return Err(Exit::bad_input(format!(
                "output `{}` is the input `{}`: refusing to overwrite it",
                o.display(),
                p.display()
            )));
        }
    }
    Ok(())
}

/// A core build error with where it points: the element's file:line:col when it names one of the
/// netlist's elements, else the netlist file.
fn core_error_at(nl: &Netlist, file: &Path, e: &emt_core::CoreError) -> String {
    let named = match e {
        emt_core::CoreError::InvalidValue { element, .. }
        | emt_core::CoreError::WrongElement { element, .. }
        | emt_core::CoreError::LineTooShort { element, .. }
        | emt_core::CoreError::LineTooLong { element, .. } => Some(element.as_str()),
        _ => None,
    };
    match named.and_then(|n| nl.elements.iter().find(|x| x.name == n)) {
        Some(el) => format!("{}: {e}", el.span),
        None => format!("{}: {e}", file.display()),
    }
}

/// Lower the netlist to a simulation with `probes` added and its controller.
fn prepare(
    args: &Args,
    nl: &Netlist,
    probes: &[(String, ProbeWhat)],
    (tstop, dt, tstart): (f64, f64, f64),
) -> Result<Prepared, Exit> {
    // the measurements' probes that are not output columns are recorded as hidden columns
    let columns = probes.len();
    let mut all = probes.to_vec();
    let plan = super::meas::Plan::new(nl, &mut all);
    let meas = plan.measurer(all.iter().map(|p| p.0.clone()).collect());
    let probes = &all[..];
    let built = match emt_netlist::build(nl) {
        Ok(b) => b,
        Err(NetlistError::Invalid { diagnostics }) => {
            for d in &diagnostics {
                eprintln!("{d}");
            }
            return Err(Exit::bad_input(format!(
                "{} error(s) in {}",
                diagnostics.len(),
                args.netlist.display()
            )));
        }
        Err(e) => return Err(Exit::bad_input(e)),
    };
    let mut core_probes = Vec::with_capacity(probes.len());
    for (label, w) in probes {
        core_probes.push(
            built
                .probe(w)
                .map_err(|e| Exit::bad_input(format!("probe `{label}`: {e}")))?,
        );
    }
    let control = built.control.clone();
    let control = control.is_needed().then_some(control);
    for e in &nl.elements {
        if let emt_netlist::ElementKind::Igbt { ctrl: None, .. } = e.kind {
            eprintln!("warning: {}: IGBT `{}` has no `ctrl=` and no controller drives it in `emt sim`: it stays off", e.span, e.name);
        }
    }
    let parallel = global_threads(args.threads)?;
    let mut sim_opts = SimOptions::new(dt);
    sim_opts.profile = args.stats;
    sim_opts.parallel = parallel;
    sim_opts.split = split_mode(&args.split)?;
    let mut sim = Simulation::new(built.circuit, sim_opts)
        .map_err(|e| Exit::bad_input(core_error_at(nl, &args.netlist, &e)))?;
    for p in core_probes {
        sim.add_probe(p)
            .map_err(|e| Exit::bad_input(format!("{}: {e}", args.netlist.display())))?;
    }
    Ok(Prepared {
        sim,
        control,
        tstop,
        tstart,
        columns,
        meas,
    })
}

/// The text of a writer's error in the messages of `emt sim`: for CSV the I/O error alone (the
/// message names the file), for COMTRADE the writer's whole message.
fn why(e: &WriteError, format: FileFormat) -> String {
    match (e, format) {
        (WriteError::Io { source, .. }, FileFormat::Csv) => source.to_string(),
        (e, _) => e.to_string(),
    }
}

fn write_failed(path: &Path, why: &str) -> Exit {
    Exit::failed(format!(
        "writing `{}` failed: {why} (no output file was left)",
        path.display()
    ))
}

/// Run with CSV on standard output; a closed pipe (`| head`) ends the output quietly.
fn to_stdout(p: &mut Prepared, labels: &[String]) -> Result<Outcome, Exit> {
    let names: Vec<&str> = labels.iter().map(String::as_str).collect();
    let stdout = Box::new(BufWriter::with_capacity(1 << 16, std::io::stdout()));
    let mut w = CsvWriter::to_stream(stdout, &names)
        .map_err(|e| Exit::failed(format!("standard output: {e}")))?;
    let mut o = p.run(&mut w);
    let ended = match o.failed.take() {
        Some(e) => Err(e),
        None => w.end_rows(),
    };
    match ended {
        Ok(()) => match &o.ending {
            Ending::Interrupted(note) | Ending::Failed(note) => {
                let _ = w.finish_partial(Path::new("-"), note);
            }
            Ending::Complete => {
                let _ = w.finish();
            }
        },
        Err(WriteError::Io { source, .. }) if source.kind() == std::io::ErrorKind::BrokenPipe => {}
        Err(e) => {
            let e = why(&e, FileFormat::Csv);
            return Err(Exit::failed(format!("standard output: {e}")));
        }
    }
    Ok(o)
}

/// Run with the output `path` (CSV or COMTRADE by its extension); returns the outcome and the file
/// written: complete under `path`, incomplete under `<name>.partial.<ext>` (Ctrl-C, failed
/// simulation); a failed output leaves no file.
fn to_file(
    p: &mut Prepared,
    path: &Path,
    format: FileFormat,
    probes: &[(String, ProbeWhat)],
) -> Result<(Outcome, PathBuf), Exit> {
    let specs: Vec<ChannelSpec> = probes
        .iter()
        .map(|(l, w)| {
            let unit = if matches!(w, ProbeWhat::V(..)) {
                "V"
            } else {
                "A"
            };
            match format {
                FileFormat::Csv => ChannelSpec::new(l.clone(), unit),
                FileFormat::Comtrade => ChannelSpec::new(l.replace(',', ";"), unit),
            }
        })
        .collect();
    let opts = WriterOptions::default();
    let mut w = emt_analysis::create_writer_with(path, &specs, &opts).map_err(|e| {
        let e = why(&e, format);
        Exit::bad_input(format!("cannot create `{}`: {e}", path.display()))
    })?;
    let mut o = p.run(w.as_mut());
    let ended = match o.failed.take() {
        Some(e) => Err(e),
        None => w.end_rows(),
    };
    ended.map_err(|e| write_failed(path, &why(&e, format)))?;
    let written = match &o.ending {
        Ending::Complete => {
            w.finish()
                .map_err(|e| write_failed(path, &why(&e, format)))?;
            path.to_path_buf()
        }
        Ending::Interrupted(note) | Ending::Failed(note) => {
            let partial = partial_path(path);
            match w.finish_partial(&partial, note) {
                Ok(()) => partial,
                // No rows yet (stopped before the first sample): nothing to keep.
                Err(WriteError::BadSample { .. }) => PathBuf::from("(no file: no rows)"),
                Err(e) => return Err(write_failed(&partial, &why(&e, format))),
            }
        }
    };
    Ok((o, written))
}

/// Run `emt sim`.
pub fn run(args: Args) -> CmdResult {
    let started = Instant::now();
    let loaded = load(&args.netlist, args.probes.is_empty())?;
    let nl = &loaded.netlist;
    let times = times(&args, nl)?;
    let probes = select_probes(&args, nl)?;
    let mut prepared = prepare(&args, nl, &probes, times)?;
    let labels: Vec<String> = probes.iter().map(|p| p.0.clone()).collect();
    let out = args.output.as_deref().filter(|p| *p != Path::new("-"));
    if let Err(e) = crate::interrupt::install() {
        eprintln!("warning: {e}");
    }
    let (outcome, written) = match out {
        None => (
            to_stdout(&mut prepared, &labels)?,
            PathBuf::from("standard output"),
        ),
        Some(path) => {
            let format = FileFormat::from_path(path).map_err(|_| {
                Exit::bad_input(format!(
                    "output `{}`: unknown format (use .csv, .cfg or -)",
                    path.display()
                ))
            })?;
            let mut files = vec![path.to_path_buf(), partial_path(path)];
            if format == FileFormat::Comtrade {
                for p in [path.to_path_buf(), partial_path(path)] {
                    files.push(emt_analysis::comtrade::dat_path(&p));
                }
            }
            super::outdir::refuse_folders("-o", &files)?;
            refuse_overwriting_inputs(path, format, &args.netlist, nl)?;
            to_file(&mut prepared, path, format, &probes)?
        }
    };
    let stats = match (outcome.result, outcome.ending) {
        (Ok(stats), Ending::Complete) => stats,
        (_, Ending::Interrupted(note)) => {
            eprintln!(
                "emt sim: {note}; the waveforms up to there are in {} (marked incomplete)",
                written.display()
            );
            return Ok(ExitCode::from(crate::interrupt::exit_code()));
        }
        (Err(e), _) => {
            eprintln!(
                "emt sim: the waveforms up to the failure are in {} (marked incomplete)",
                written.display()
            );
            return Err(Exit::failed(format!(
                "simulation of {} failed: {e}",
                args.netlist.display()
            )));
        }
        (Ok(_), Ending::Failed(_)) => {
            return Err(Exit::failed("internal: inconsistent run ending"))
        }
    };
    eprintln!(
        "emt sim: {} steps, {} re-solves, {} factorisations, {} cache hits, {:.3} s wall",
        stats.steps,
        stats.resolves,
        stats.factorisations,
        stats.cache_hits,
        started.elapsed().as_secs_f64()
    );
    if args.stats {
        eprint!("{}", stats_table(&stats, prepared.tstop));
    }
    let results = super::meas::results(nl, prepared.meas.as_ref());
    super::meas::print(nl, &results);
    if let Some(path) = &args.meas_out {
        super::meas::write(path, &results)?;
    }
    Ok(ExitCode::SUCCESS)
}
