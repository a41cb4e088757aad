//! `emt sim`: simulate a netlist and stream the probed waveforms to CSV (file or stdout) or COMTRADE.
//!
//! Parses the arguments, runs and reports; formats no numbers for files: the writers of emt-analysis
//! (picked by `create_writer_with`) do, on threads of their own.

use crate::exit::{CmdResult, Exit};
use emt_analysis::atomic::partial_path;
use emt_analysis::{
    ChannelSpec, CsvWriter, Error as WriteError, FileFormat, RowSink, WriterOptions,
};
use emt_core::{RowsError, RunStats, SimError, SimOptions, Sink, SinkError};
use emt_netlist::setup::{self, Prepared, SetupError, Times};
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
    /// Write a row at every simulation step, not only every `.tran` TSTEP (when the step was
    /// chosen finer than a TSTEP that is SPICE's print interval).
    #[arg(long)]
    pub every_step: bool,
    /// Write the `.meas tran` results to this JSON file (`{"name": value, ...}`, `null` for a
    /// measurement without a value); they are printed on standard error in any case.
    #[arg(long, value_name = "FILE.json")]
    pub meas_out: Option<PathBuf>,
    /// The start: `auto` (what SPICE means: `op` for a `.tran` without UIC, else `rest`), `rest`
    /// (the elements' initial conditions, zero unless given: SPICE's UIC), `op` (the DC operating
    /// point: sources at t = 0, capacitors open, inductors shorted, diodes and switches in a
    /// consistent state, nonlinear devices by Newton) or `steady` (the periodic steady state of
    /// the sources: the phasor solution of each source frequency, DC as 0 Hz; switches in their
    /// initial state, diodes off).
    #[arg(long, value_enum, default_value_t = Init::Auto)]
    pub init: Init,
    /// Threads for the subnetworks of a network split at its lines (default: all cores; 1: one
    /// after the other). The results are the same bits on any thread count.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Split the network at its lines into subnetworks: `auto` (at most 8 engines of about equal
    /// node counts and at least 64 nodes, the parts between lines grouped in node order; one
    /// engine when that leaves one), `never`
    /// (one engine), `always` (every part its own engine), or N (engines of at least N nodes).
    #[arg(long, value_name = "WHEN", default_value = "auto")]
    pub split: String,
    /// Save the complete run state (network and netlist controller) at `--at` to this state file
    /// (JSON, docs/netlist.md "Snapshots"); the run goes on to its stop time.
    #[arg(long, value_name = "FILE", requires = "at")]
    pub save_state: Option<PathBuf>,
    /// The time of `--save-state`, s (SPICE suffixes allowed; rounded to the step grid).
    #[arg(long, value_name = "S", requires = "save_state")]
    pub at: Option<String>,
    /// Continue from a state file saved by `--save-state` from this netlist (element values may
    /// differ; the same step): the output starts at the state's time.
    #[arg(long, value_name = "FILE", conflicts_with = "init")]
    pub load_state: Option<PathBuf>,
}

/// Where and when `--save-state` saves.
struct SaveAt {
    /// Time, s.
    at: f64,
    /// The state file.
    path: PathBuf,
    /// The netlist, as given (the file's `source`).
    source: String,
}

/// How `emt sim` starts (`--init`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Init {
    /// What SPICE means: the DC operating point for a `.tran` without UIC, else from rest.
    Auto,
    /// From the elements' initial conditions (zero unless given).
    Rest,
    /// From the periodic steady state of the sources.
    Steady,
    /// From the DC operating point.
    Op,
}

impl Init {
    /// The library's start.
    fn setup(self) -> setup::Init {
        match self {
            Init::Auto => setup::Init::Auto,
            Init::Rest => setup::Init::Rest,
            Init::Steady => setup::Init::Steady,
            Init::Op => setup::Init::Op,
        }
    }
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

/// The output of a run: passes the rows (from TSTART on, `emt_netlist::setup::Prepared::run`) to
/// the writer, stops the run at the first step after Ctrl-C (`crate::interrupt`), after passing that
/// step on, or when the output fails (the error is kept for the report), and remembers the last
/// simulated time.
struct Recording<'a> {
    /// The output writer.
    out: &'a mut dyn RowSink,
    /// The output's first error (the run stopped there).
    failed: Option<WriteError>,
}

impl Sink for Recording<'_> {
    fn record(&mut self, t: f64, values: &[f64]) -> Result<bool, SinkError> {
        match self.out.write_row(t, values) {
            Ok(()) => Ok(true),
            Err(e) => {
                self.failed = Some(e);
                Ok(false)
            }
        }
    }

    /// Blocks of rows (issue 24): one call per block instead of one per row down to the writer.
    fn block_rows(&self) -> usize {
        ROW_BLOCK
    }

    fn record_rows(&mut self, n: usize, rows: &[f64]) -> Result<bool, RowsError> {
        match self.out.write_rows(n, rows) {
            Ok(()) => Ok(true),
            Err(e) => {
                self.failed = Some(e);
                Ok(false)
            }
        }
    }
}

/// Rows per block handed from the step loop to the output writer.
const ROW_BLOCK: usize = 256;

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

/// Run `p` to its stop time, the rows from TSTART to `out`.
fn run_to(p: &mut Prepared, out: &mut dyn RowSink, save: Option<&SaveAt>) -> Outcome {
    let mut w = Recording { out, failed: None };
    let mut last_t = None;
    let mut interrupted = false;
    let mut go = |t: f64| {
        last_t = Some(t);
        interrupted = crate::interrupt::requested();
        !interrupted
    };
    let mut save_failed = None;
    let result = match save {
        None => p.run(&mut w, &mut go),
        Some(s) => match p.run_until(s.at, &mut w, &mut go) {
            Ok(stats) if crate::interrupt::requested() || w.failed.is_some() => Ok(stats),
            Ok(stats) => match p.save_state(&s.source).write(&s.path) {
                Ok(()) => {
                    eprintln!(
                        "emt sim: state at t = {} s saved to {}",
                        p.sim.time(),
                        s.path.display()
                    );
                    p.run(&mut w, &mut go)
                }
                Err(e) => {
                    save_failed = Some(format!("--save-state: {e}"));
                    Ok(stats)
                }
            },
            Err(e) => Err(e),
        },
    };
    let tstop = p.times.tstop;
    let reached = last_t.map_or_else(|| "no step".to_string(), |t| format!("t = {t} s"));
    let ending = match &result {
        _ if save_failed.is_some() => Ending::Failed(save_failed.unwrap_or_default()),
        Ok(_) if interrupted => Ending::Interrupted(format!(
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
        "  network: {} unknowns, {} nonzeros in L+U (critical path {}); {} solves, {} re-solves (max {} in a step), {} interpolated events, {} settled switching cycles, {} steps damped at source corners, {} steps split at source corners",
        s.unknowns, s.lu_nonzeros, s.solve_critical_path, s.solves, s.resolves, s.max_resolves_in_step, s.interpolated_events, s.settled_cycles, s.damped_corners, s.split_corners
    );
    let _ = writeln!(
        o,
        "  subnetworks: {} (independent parts of the matrix, e.g. cut by lines; the largest has {} unknowns)",
        s.subnetworks, s.largest_subnetwork
    );
    if s.parts > 0 {
        let _ = writeln!(
            o,
            "  split at lines: {} engines, each its own matrix, switching events and interpolation; they met {} times (blocks of up to {} steps between meetings without controllers)",
            s.parts, s.meetings, s.block_steps
        );
    }
    let _ = writeln!(
        o,
        "  switching states: {} factorisations, {} cache hits, {} cached",
        s.factorisations, s.cache_hits, s.cached_states
    );
    if s.newton_iterations > 0 {
        let _ = writeln!(
            o,
            "  Newton (nonlinear devices): {} iterations, {:.2} per solve (max {} in a solve)",
            s.newton_iterations,
            s.newton_iterations as f64 / s.solves.max(1) as f64,
            s.max_newton_iterations
        );
    }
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

/// The stop time, the time step, TSTART (s) and the steps per output row: the command line's, else
/// the netlist's `.tran` (TMAX as the step; without it TSTEP is the print interval and the step is
/// chosen from the network, `emt_netlist::choose_step`, said on stderr when it is finer); a run
/// longer than `--max-steps` is refused.
fn times(args: &Args, nl: &Netlist) -> Result<Times, Exit> {
    let tstop = args
        .tstop
        .as_deref()
        .map(|s| seconds(s, "tstop"))
        .transpose()?;
    let dt = args.dt.as_deref().map(|s| seconds(s, "dt")).transpose()?;
    let mut t = setup::times(nl, tstop, dt, args.max_steps).map_err(|e| match e {
        SetupError::NoTran { what } => Exit::bad_input(format!(
            "{}: no `.tran` in the netlist and no --{what}",
            args.netlist.display()
        )),
        e => Exit::bad_input(e),
    })?;
    if let Some(note) = &t.note {
        let what = if t.coarse { "warning" } else { "note" };
        eprintln!("{what}: {}: {note}", args.netlist.display());
    }
    if args.every_step {
        t.every = 1;
    } else if let Some(alias) = &t.alias {
        eprintln!("warning: {}: {alias}", args.netlist.display());
    }
    crate::exit::check_steps(
        &args.netlist.display().to_string(),
        t.tstop,
        t.dt,
        args.max_steps,
    )?;
    Ok(t)
}

/// The probes (label, what): the command line's, else the netlist's selection, else all top-level
/// node voltages.
fn select_probes(args: &Args, nl: &Netlist) -> Result<Vec<(String, ProbeWhat)>, Exit> {
    setup::select_probes(nl, &args.probes).map_err(|e| match e {
        SetupError::TooManyProbes { .. } => Exit::bad_input(format!("--probe: {e}")),
        SetupError::BadProbes { probes } => Exit::bad_input(
            probes
                .iter()
                .map(|(p, e)| format!("--probe `{p}`: {e}"))
                .collect::<Vec<_>>()
                .join("\n"),
        ),
        e => Exit::bad_input(e),
    })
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

/// Lower the netlist to a simulation with `probes` added and its controller (the lowering's
/// diagnostics and the warnings printed).
fn prepare(
    args: &Args,
    nl: &Netlist,
    probes: &[(String, ProbeWhat)],
    times: Times,
) -> Result<Prepared, Exit> {
    let mut opts = SimOptions::new(times.dt);
    opts.profile = args.stats;
    opts.parallel = global_threads(args.threads)?;
    opts.split = split_mode(&args.split)?;
    let p = setup::prepare(nl, &args.netlist, probes, times, opts).map_err(|e| match e {
        SetupError::Netlist(NetlistError::Invalid { diagnostics }) => {
            for d in &diagnostics {
                eprintln!("{d}");
            }
            Exit::bad_input(format!(
                "{} error(s) in {}",
                diagnostics.len(),
                args.netlist.display()
            ))
        }
        e => Exit::bad_input(e),
    })?;
    for w in &p.warnings {
        eprintln!("warning: {w}");
    }
    Ok(p)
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
fn to_stdout(p: &mut Prepared, labels: &[String], save: Option<&SaveAt>) -> Result<Outcome, Exit> {
    let names: Vec<&str> = labels.iter().map(String::as_str).collect();
    let stdout = Box::new(BufWriter::with_capacity(1 << 16, std::io::stdout()));
    let mut w = CsvWriter::to_stream(stdout, &names)
        .map_err(|e| Exit::failed(format!("standard output: {e}")))?;
    let mut o = run_to(p, &mut w, save);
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
    save: Option<&SaveAt>,
) -> Result<(Outcome, PathBuf), Exit> {
    let specs: Vec<ChannelSpec> = probes
        .iter()
        .map(|(l, w)| {
            let unit = match w {
                ProbeWhat::V(..) => "V",
                ProbeWhat::Expr(_) => "",
                _ => "A",
            };
            match format {
                FileFormat::Csv => ChannelSpec::new(l.clone(), unit),
                FileFormat::Comtrade => ChannelSpec::new(l.replace(',', ";"), unit),
            }
        })
        .collect();
    let mut opts = WriterOptions::default();
    // COMTRADE as FLOAT32, streamed: each row is encoded as it comes, so the run ends when its last
    // row is written (the 16-bit encoding needs every sample's range first). The declared span has
    // a margin for a last step that lands just past the stop time.
    opts.comtrade.format = emt_analysis::comtrade::DataFormat::Float32;
    opts.comtrade.span = Some((p.times.tstop - p.times.tstart.max(0.0)) * (1.0 + 1e-6));
    let mut w = emt_analysis::create_writer_with(path, &specs, &opts).map_err(|e| {
        let e = why(&e, format);
        Exit::bad_input(format!("cannot create `{}`: {e}", path.display()))
    })?;
    let mut o = run_to(p, w.as_mut(), save);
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

/// Continue from the state file `path` (`--load-state`).
fn load_state(p: &mut Prepared, path: &Path) -> Result<(), Exit> {
    let f = emt_analysis::state_file::StateFile::read(path).map_err(Exit::bad_input)?;
    p.load_state(&f, path).map_err(Exit::bad_input)?;
    eprintln!(
        "note: --load-state: continuing from t = {} s (step {}); the output and the `.meas` \
         results start there",
        f.time, f.step
    );
    Ok(())
}

/// The `--save-state` request, checked against the run's times.
fn save_at(args: &Args, p: &Prepared) -> Result<Option<SaveAt>, Exit> {
    let (Some(path), Some(at)) = (&args.save_state, &args.at) else {
        return Ok(None);
    };
    let at = seconds(at, "at")?;
    let (from, tstop) = (p.sim.time(), p.times.tstop);
    if at <= from || at > tstop {
        return Err(Exit::bad_input(format!(
            "--at {at} s: not inside the run ({from} s .. {tstop} s]"
        )));
    }
    super::outdir::refuse_folders("--save-state", std::slice::from_ref(path))?;
    Ok(Some(SaveAt {
        at,
        path: path.clone(),
        source: args.netlist.display().to_string(),
    }))
}

/// Run `emt sim`.
pub fn run(args: Args) -> CmdResult {
    let started = Instant::now();
    let loaded = load(&args.netlist, args.probes.is_empty())?;
    let nl = &loaded.netlist;
    let times = times(&args, nl)?;
    let probes = select_probes(&args, nl)?;
    let mut prepared = prepare(&args, nl, &probes, times)?;
    // a run continued from a state file starts there, not from a start of its own
    let start = match &args.load_state {
        Some(path) => {
            load_state(&mut prepared, path)?;
            setup::Started::Rest
        }
        None => prepared
            .start(nl, &args.netlist, args.init.setup())
            .map_err(Exit::bad_input)?,
    };
    match start {
        setup::Started::Steady => eprintln!(
            "note: --init steady: the run starts in the periodic steady state of the sources"
        ),
        setup::Started::Op(st) => eprintln!(
            "note: the run starts from the DC operating point ({}; {} Newton iteration(s), {} \
             conduction-state pass(es){}, {} two-state diode(s) conducting)",
            if args.init == Init::Op {
                "--init op"
            } else {
                "`.tran` without UIC"
            },
            st.newton_iterations,
            st.state_passes,
            [
                (st.source_stepping, ", source stepping"),
                (
                    st.inductor_loop,
                    ", a loop of voltage sources and inductors carries 0 A",
                ),
                (
                    st.latch,
                    ", a B source's linearisation singular at the point (a latch): its state from \
                     gmin 1e-12 S, as ngspice's",
                ),
            ]
            .iter()
            .filter(|(on, _)| *on)
            .map(|(_, s)| *s)
            .collect::<String>(),
            st.diodes_on
        ),
        setup::Started::Rest => {}
    }
    let save = save_at(&args, &prepared)?;
    let labels: Vec<String> = probes.iter().map(|p| p.0.clone()).collect();
    let out = args.output.as_deref().filter(|p| *p != Path::new("-"));
    if let Err(e) = crate::interrupt::install() {
        eprintln!("warning: {e}");
    }
    let (outcome, written) = match out {
        None => (
            to_stdout(&mut prepared, &labels, save.as_ref())?,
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
            to_file(&mut prepared, path, format, &probes, save.as_ref())?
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
        (Ok(_), Ending::Failed(note)) => {
            eprintln!(
                "emt sim: the waveforms up to there are in {} (marked incomplete)",
                written.display()
            );
            return Err(Exit::failed(note));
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
        eprint!("{}", stats_table(&stats, prepared.times.tstop));
    }
    let results = prepared.meas_results(nl);
    super::meas::print(nl, &results);
    if let Some(path) = &args.meas_out {
        super::meas::write(path, &results)?;
    }
    Ok(ExitCode::SUCCESS)
}
