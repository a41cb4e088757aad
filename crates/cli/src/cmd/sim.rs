//! `emt sim`: simulate a netlist and stream the probed waveforms to CSV (file or stdout) or COMTRADE.

use crate::exit::{CmdResult, Exit};
use emt_analysis::atomic::{partial_path, AtomicFile};
use emt_analysis::{ChannelSpec, ComtradeOptions, ComtradeWriter, RowSink};
use emt_core::{Controller, SimOptions, Simulation, Sink, SinkError};
use emt_netlist::{NetlistError, ProbeWhat, Severity};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, sync_channel, Receiver, SyncSender};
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
}

fn seconds(s: &str, what: &str) -> Result<f64, Exit> {
    match emt_netlist::lex::parse_number(s.trim()) {
        Some(v) if v > 0.0 && v.is_finite() => Ok(v),
        _ => Err(Exit::bad_input(format!(
            "--{what} `{s}` is not a positive time in seconds"
        ))),
    }
}

/// The CSV text: header `time,probe...`, then one row per step from TSTART, numbers with at least 10
/// significant digits (exact round trip).
struct CsvOut<W: Write> {
    out: W,
    line: Vec<u8>,
    num: ryu::Buffer,
}

/// Append `v` with at least 10 significant digits and never fewer than needed to read back the same
/// double: ryu's shortest round-trip text when it has 10 digits or more (`-6224.165725297748`), else
/// those digits padded with zeros in scientific notation (`5.000000000e-1`).
fn push_num(line: &mut Vec<u8>, v: f64, buf: &mut ryu::Buffer) {
    if !v.is_finite() {
        line.extend_from_slice(if v.is_nan() {
            b"nan"
        } else if v > 0.0 {
            b"inf"
        } else {
            b"-inf"
        });
        return;
    }
    if v == 0.0 {
        line.extend_from_slice(b"0.000000000e0");
        return;
    }
    let s = buf.format_finite(v).as_bytes();
    // fastest path: no exponent (it would be in the last 5 bytes) and a nonzero leading digit, so every
    // digit is significant, and at least 10 of them
    let lead = usize::from(s[0] == b'-');
    if s.len() >= 11 + lead && s[lead] != b'0' && !s[s.len() - 5..].contains(&b'e') {
        line.extend_from_slice(s);
        return;
    }
    // fast path: ryu's text already has 10 or more significant digits (most simulated values)
    let mut sig = 0;
    let mut seen = false;
    for &c in s {
        match c {
            b'e' | b'E' => break,
            b'1'..=b'9' => {
                seen = true;
                sig += 1;
            }
            b'0' if seen => sig += 1,
            _ => {}
        }
    }
    if sig >= 10 {
        line.extend_from_slice(s);
        return;
    }
    let (s, neg) = match s.first() {
        Some(b'-') => (&s[1..], true),
        _ => (s, false),
    };
    let (mant, exp) = match s.iter().position(|c| *c == b'e' || *c == b'E') {
        Some(k) => {
            let (mut e, mut sign, mut i) = (0i32, 1i32, k + 1);
            if s.get(i) == Some(&b'-') {
                sign = -1;
                i += 1;
            }
            for &c in &s[i..] {
                e = e * 10 + (c - b'0') as i32;
            }
            (&s[..k], sign * e)
        }
        None => (s, 0),
    };
    // digits without the point (at most 17 from ryu), and the position of the point
    let point = mant.iter().position(|c| *c == b'.').unwrap_or(mant.len()) as i32;
    let mut dig = [0u8; 40];
    let mut n = 0;
    let mut lead = 0;
    for &c in mant {
        if c == b'.' {
            continue;
        }
        if n == 0 && c == b'0' {
            lead += 1;
            continue;
        }
        if n < dig.len() {
            dig[n] = c;
            n += 1;
        }
    }
    while n > 1 && dig[n - 1] == b'0' {
        n -= 1;
    }
    let e10 = exp + point - 1 - lead;
    if neg {
        line.push(b'-');
    }
    line.push(dig[0]);
    line.push(b'.');
    line.extend_from_slice(&dig[1..n]);
    for _ in n..10 {
        line.push(b'0');
    }
    line.push(b'e');
    if e10 < 0 {
        line.push(b'-');
    }
    let e = e10.unsigned_abs();
    if e >= 100 {
        line.push(b'0' + (e / 100) as u8);
    }
    if e >= 10 {
        line.push(b'0' + (e / 10 % 10) as u8);
    }
    line.push(b'0' + (e % 10) as u8);
}

impl<W: Write> CsvOut<W> {
    fn new(mut out: W, labels: &[String]) -> std::io::Result<Self> {
        let mut header = String::from("time");
        for l in labels {
            header.push(',');
            if l.contains([',', '"']) {
                header.push('"');
                header.push_str(&l.replace('"', "\"\""));
                header.push('"');
            } else {
                header.push_str(l);
            }
        }
        header.push('\n');
        out.write_all(header.as_bytes())?;
        Ok(CsvOut {
            out,
            line: Vec::with_capacity(512),
            num: ryu::Buffer::new(),
        })
    }
}

impl<W: Write> CsvOut<W> {
    fn write_row(&mut self, row: &[f64]) -> std::io::Result<()> {
        self.line.clear();
        for (k, v) in row.iter().enumerate() {
            if k > 0 {
                self.line.push(b',');
            }
            push_num(&mut self.line, *v, &mut self.num);
        }
        self.line.push(b'\n');
        self.out.write_all(&self.line)
    }
}

/// Rows per block handed to the formatting thread.
const BLOCK_ROWS: usize = 4096;

/// The simulation side of the CSV output: rows (time first) are collected in blocks and handed to a
/// formatting thread, so that stepping and number formatting run on two cores. The file is the same as
/// a single-threaded write; block buffers are recycled, so the step loop does not allocate once warm.
struct BlockSink<'a> {
    block: Vec<f64>,
    width: usize,
    tstart: f64,
    tx: Option<SyncSender<Vec<f64>>>,
    back: Receiver<Vec<f64>>,
    stop: &'a AtomicBool,
}

impl BlockSink<'_> {
    fn send(&mut self) -> Result<(), SinkError> {
        if self.block.is_empty() {
            return Ok(());
        }
        let next = self
            .back
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(self.width * BLOCK_ROWS));
        let full = std::mem::replace(&mut self.block, next);
        match &self.tx {
            Some(tx) => tx
                .send(full)
                .map_err(|_| SinkError("the CSV writer stopped".into())),
            None => Ok(()),
        }
    }
}

impl Sink for BlockSink<'_> {
    fn record(&mut self, t: f64, values: &[f64]) -> Result<bool, SinkError> {
        if self.stop.load(Ordering::Relaxed) {
            return Ok(false);
        }
        if t < self.tstart {
            return Ok(true);
        }
        self.block.push(t);
        self.block.extend_from_slice(values);
        if self.block.len() >= self.width * BLOCK_ROWS {
            self.send()?;
        }
        Ok(true)
    }
}

/// Run `body` with a CSV sink writing to `out`; returns the body's result and the writer, flushed, or
/// its first write error (a broken pipe, e.g. `| head`, is `ErrorKind::BrokenPipe`: the caller stops
/// quietly).
fn with_csv<W: Write + Send, R>(
    out: W,
    labels: &[String],
    tstart: f64,
    body: impl FnOnce(&mut dyn Sink) -> R,
) -> (R, std::io::Result<W>) {
    let width = labels.len() + 1;
    let (tx, rx) = sync_channel::<Vec<f64>>(4);
    let (back_tx, back_rx) = channel::<Vec<f64>>();
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        let stop_ref = &stop;
        let writer = s.spawn(move || -> std::io::Result<W> {
            let mut csv = match CsvOut::new(out, labels) {
                Ok(c) => c,
                Err(e) => {
                    stop_ref.store(true, Ordering::Relaxed);
                    return Err(e);
                }
            };
            let mut err: Option<std::io::Error> = None;
            for mut block in rx {
                if err.is_none() {
                    for row in block.chunks_exact(width) {
                        if let Err(e) = csv.write_row(row) {
                            err = Some(e);
                            stop_ref.store(true, Ordering::Relaxed);
                            break;
                        }
                    }
                }
                block.clear();
                let _ = back_tx.send(block);
            }
            if err.is_none() {
                if let Err(e) = csv.out.flush() {
                    err = Some(e);
                }
            }
            match err {
                None => Ok(csv.out),
                Some(e) => Err(e),
            }
        });
        let mut sink = BlockSink {
            block: Vec::with_capacity(width * BLOCK_ROWS),
            width,
            tstart,
            tx: Some(tx),
            back: back_rx,
            stop: stop_ref,
        };
        let r = body(&mut sink);
        let _ = sink.send();
        drop(sink.tx.take());
        let w = writer
            .join()
            .unwrap_or_else(|_| Err(std::io::Error::other("the CSV writer thread panicked")));
        (r, w)
    })
}

/// COMTRADE rows through emt-analysis's streaming writer.
struct CfgOut {
    w: ComtradeWriter,
    tstart: f64,
}

/// Stops the run at the first recorded step after Ctrl-C (`crate::interrupt`), after passing that
/// step on, and remembers the last recorded time.
struct Interruptible<'a> {
    inner: &'a mut dyn Sink,
    last_t: Option<f64>,
    interrupted: bool,
}

impl Sink for Interruptible<'_> {
    fn record(&mut self, t: f64, values: &[f64]) -> Result<bool, SinkError> {
        let go_on = self.inner.record(t, values)?;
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
    /// Writing the output failed (full disk, ...): no file is left.
    OutputFailed,
}

/// Run the simulation through an [`Interruptible`] wrapper around `sink`; returns the result and how
/// the run ended.
fn run_to_end(
    sim: &mut Simulation,
    tstop: f64,
    controllers: &mut [&mut dyn Controller],
    sink: &mut dyn Sink,
) -> (Result<emt_core::RunStats, emt_core::SimError>, Ending) {
    let mut w = Interruptible {
        inner: sink,
        last_t: None,
        interrupted: false,
    };
    let r = sim.run(tstop, controllers, &mut w);
    let reached = w
        .last_t
        .map_or_else(|| "no step".to_string(), |t| format!("t = {t} s"));
    let ending = match &r {
        Ok(_) if w.interrupted => {
            Ending::Interrupted(format!("interrupted (Ctrl-C) at {reached} of {tstop} s"))
        }
        Ok(_) => Ending::Complete,
        Err(emt_core::SimError::Sink { .. }) => Ending::OutputFailed,
        Err(e) => Ending::Failed(format!("simulation failed after {reached}: {e}")),
    };
    (r, ending)
}

impl Sink for CfgOut {
    fn record(&mut self, t: f64, values: &[f64]) -> Result<bool, SinkError> {
        if t < self.tstart {
            return Ok(true);
        }
        self.w
            .write_row(t, values)
            .map_err(|e| SinkError(e.to_string()))?;
        Ok(true)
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

/// Run `emt sim`.
pub fn run(args: Args) -> CmdResult {
    let started = Instant::now();
    if std::fs::metadata(&args.netlist).is_ok_and(|m| m.is_file() && m.len() == 0) {
        return Err(Exit::bad_input(format!(
            "{}: the netlist is empty (a title line, elements and a `.tran` are expected)",
            args.netlist.display()
        )));
    }
    let loaded = match emt_netlist::load(&args.netlist) {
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
                args.netlist.display()
            )));
        }
        Err(e) => return Err(Exit::bad_input(e)),
    };
    for d in &loaded.diagnostics {
        eprintln!("{d}");
    }
    let nl = &loaded.netlist;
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
    // probes: command line, netlist selection, all top-level nodes
    let mut probes: Vec<(String, ProbeWhat)> = Vec::new();
    if !args.probes.is_empty() {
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
    } else if !nl.probes.is_empty() {
        probes = nl
            .probes
            .iter()
            .map(|p| (p.label.clone(), p.what.clone()))
            .collect();
    } else {
        probes = nl
            .top_nodes
            .iter()
            .map(|n| (format!("v({n})"), ProbeWhat::V(n.clone(), None)))
            .collect();
    }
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
    for (label, w) in &probes {
        core_probes.push(
            built
                .probe(w)
                .map_err(|e| Exit::bad_input(format!("probe `{label}`: {e}")))?,
        );
    }
    let mut control = built.control.clone();
    let needs_control = control.is_needed();
    for e in &nl.elements {
        if let emt_netlist::ElementKind::Igbt { ctrl: None, .. } = e.kind {
            eprintln!("warning: {}: IGBT `{}` has no `ctrl=` and no controller drives it in `emt sim`: it stays off", e.span, e.name);
        }
    }
    let mut sim = Simulation::new(built.circuit, SimOptions::new(dt))
        .map_err(|e| Exit::bad_input(format!("{}: {e}", args.netlist.display())))?;
    for p in core_probes {
        sim.add_probe(p);
    }
    let labels: Vec<String> = probes.iter().map(|p| p.0.clone()).collect();
    let mut controllers: Vec<&mut dyn Controller> = Vec::new();
    if needs_control {
        controllers.push(&mut control);
    }

    let out = args.output.as_deref().filter(|p| *p != Path::new("-"));
    let ext = out
        .and_then(|p| p.extension())
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    if let Err(e) = crate::interrupt::install() {
        eprintln!("warning: {e}");
    }
    let cannot_create = |path: &Path, e: &dyn std::fmt::Display| {
        Exit::bad_input(format!("cannot create `{}`: {e}", path.display()))
    };
    let write_failed = |path: &Path, e: &dyn std::fmt::Display| {
        Exit::failed(format!(
            "writing `{}` failed: {e} (no output file was left)",
            path.display()
        ))
    };
    // Each arm runs the simulation and leaves its output complete under the final name, incomplete
    // under `<name>.partial.<ext>` (Ctrl-C, failed simulation) or absent (the output failed).
    let (result, ending, written) = match (out, ext.as_deref()) {
        (None, _) => {
            let stdout = BufWriter::with_capacity(1 << 16, std::io::stdout());
            let ((r, ending), w) = with_csv(stdout, &labels, tstart, |sink| {
                run_to_end(&mut sim, tstop, &mut controllers, sink)
            });
            match w {
                Ok(mut o) => {
                    if let Ending::Interrupted(note) | Ending::Failed(note) = &ending {
                        let _ = writeln!(o, "# incomplete: {note}").and_then(|()| o.flush());
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
                Err(e) => return Err(Exit::failed(format!("standard output: {e}"))),
            }
            (r, ending, PathBuf::from("standard output"))
        }
        (Some(path), Some("csv")) => {
            let f = AtomicFile::create(path).map_err(|e| cannot_create(path, &e))?;
            let ((r, ending), w) = with_csv(f, &labels, tstart, |sink| {
                run_to_end(&mut sim, tstop, &mut controllers, sink)
            });
            // On a write error the writer thread dropped the file: its temporary name is gone.
            let mut f = w.map_err(|e| write_failed(path, &e))?;
            let written = match &ending {
                Ending::Complete => {
                    f.commit().map_err(|e| write_failed(path, &e))?;
                    path.to_path_buf()
                }
                Ending::Interrupted(note) | Ending::Failed(note) => {
                    let p = partial_path(path);
                    writeln!(f, "# incomplete: {note}")
                        .and_then(|()| f.commit_as(&p))
                        .map_err(|e| write_failed(&p, &e))?;
                    p
                }
                Ending::OutputFailed => PathBuf::new(),
            };
            (r, ending, written)
        }
        (Some(path), Some("cfg")) => {
            let specs: Vec<ChannelSpec> = probes
                .iter()
                .map(|(l, w)| {
                    ChannelSpec::new(
                        l.replace(',', ";"),
                        if matches!(w, ProbeWhat::V(..)) {
                            "V"
                        } else {
                            "A"
                        },
                    )
                })
                .collect();
            let w = ComtradeWriter::create(path, &specs, &ComtradeOptions::default())
                .map_err(|e| cannot_create(path, &e))?;
            let mut sink = CfgOut { w, tstart };
            let (r, ending) = run_to_end(&mut sim, tstop, &mut controllers, &mut sink);
            let written = match &ending {
                Ending::Complete => {
                    sink.w.finish().map_err(|e| write_failed(path, &e))?;
                    path.to_path_buf()
                }
                Ending::Interrupted(note) | Ending::Failed(note) => {
                    let p = partial_path(path);
                    match sink.w.finish_partial(&p, note) {
                        Ok(()) => p,
                        // No rows yet (stopped before the first sample): nothing to keep.
                        Err(emt_analysis::Error::BadSample { .. }) => {
                            PathBuf::from("(no file: no rows)")
                        }
                        Err(e) => return Err(write_failed(&p, &e)),
                    }
                }
                Ending::OutputFailed => PathBuf::new(),
            };
            (r, ending, written)
        }
        (Some(path), _) => {
            return Err(Exit::bad_input(format!(
                "output `{}`: unknown format (use .csv, .cfg or -)",
                path.display()
            )))
        }
    };
    let stats = match (result, ending) {
        (Ok(stats), Ending::Complete) => stats,
        (_, Ending::Interrupted(note)) => {
            eprintln!(
                "emt sim: {note}; the waveforms up to there are in {} (marked incomplete)",
                written.display()
            );
            return Ok(ExitCode::from(crate::interrupt::EXIT_CODE));
        }
        (Err(e), Ending::OutputFailed) => {
            let file = out.map_or_else(|| "standard output".into(), |p| p.display().to_string());
            return Err(Exit::failed(format!(
                "writing `{file}` failed: {e} (no output file was left)"
            )));
        }
        (r, _) => {
            if let Err(e) = &r {
                eprintln!(
                    "emt sim: the waveforms up to the failure are in {} (marked incomplete)",
                    written.display()
                );
                return Err(Exit::failed(format!(
                    "simulation of {} failed: {e}",
                    args.netlist.display()
                )));
            }
            return Err(Exit::failed("internal: inconsistent run ending"));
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
        eprint!("{}", stats_table(&stats, tstop));
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::push_num;

    /// A disk with room for `.0` more bytes: then every write fails with ENOSPC.
    struct FullAfter(usize);

    impl std::io::Write for FullAfter {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            if self.0 == 0 {
                return Err(std::io::Error::from_raw_os_error(28));
            }
            let n = b.len().min(self.0);
            self.0 -= n;
            Ok(n)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// The CSV output stops the run (the sink answers `Ok(false)`) and hands back the ENOSPC error
    /// once the writer fails, instead of panicking or carrying on.
    #[test]
    fn a_full_disk_stops_the_run_and_returns_the_error() {
        let labels = vec!["v(a)".to_string()];
        let limit = 10_000_000u64;
        let (recorded, w) = super::with_csv(FullAfter(50_000), &labels, 0.0, |sink| {
            let mut k = 0u64;
            while k < limit && matches!(sink.record(k as f64 * 1e-6, &[1.0]), Ok(true)) {
                k += 1;
            }
            k
        });
        let e = w.err().expect("the write error");
        assert_eq!(e.raw_os_error(), Some(28), "{e}");
        assert_eq!(e.kind(), std::io::ErrorKind::StorageFull);
        assert!(recorded < limit, "the sink never asked the run to stop");
    }

    fn fmt(v: f64) -> String {
        let mut s = Vec::new();
        push_num(&mut s, v, &mut ryu::Buffer::new());
        String::from_utf8(s).unwrap()
    }

    #[test]
    fn at_least_ten_significant_digits_and_exact() {
        for (v, want) in [
            (0.5, "5.000000000e-1"),
            (-0.5, "-5.000000000e-1"),
            (1e-6, "1.000000000e-6"),
            (0.0, "0.000000000e0"),
            (15556.349186174146, "15556.349186174146"),
            (123.456, "1.234560000e2"),
            (1e21, "1.000000000e21"),
            (0.000123, "1.230000000e-4"),
            (1.0, "1.000000000e0"),
            (100.0, "1.000000000e2"),
        ] {
            assert_eq!(fmt(v), want, "{v}");
        }
        // round trip on awkward values
        for v in [
            std::f64::consts::PI,
            1.0 / 3.0,
            -2.2250738585072014e-308,
            1.7976931348623157e308,
            4.9e-324,
            0.1 + 0.2,
        ] {
            let s = fmt(v);
            assert_eq!(s.parse::<f64>().unwrap(), v, "{s}");
            let mant = s
                .trim_start_matches('-')
                .split('e')
                .next()
                .unwrap()
                .replace('.', "");
            assert!(mant.len() >= 10, "{s}");
        }
    }
}
