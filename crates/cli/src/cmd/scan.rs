//! `emt scan`: the driving-point (and optionally a transfer) impedance of a netlist's or a DVR
//! case's network over a frequency grid (`emt_core::scan`): CSV, the resonances on stderr, a
//! Bode-style figure. The switch state: `scan_state.rs`.

use crate::exit::{CmdResult, Exit};
use emt_analysis::format_number;
use emt_core::scan::{self, Complex};
use emt_core::{Circuit, NodeId};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

/// Most grid points of one scan.
const MAX_POINTS: usize = 1_000_000;

/// Arguments of `emt scan`.
#[derive(clap::Args)]
pub struct Args {
    /// Netlist file (`.cir`; its sources and `.tran` are not needed: voltage sources are shorts,
    /// current sources open, switches and diodes in their initial state: `.emt switch ...
    /// closed` closed, the other gate switches and the IGBTs off, diodes off), or a DVR case file
    /// (`.toml`, with --dvr).
    pub netlist: PathBuf,
    /// For a DVR case file (required there): the DVR's switch state. `idle`: bypass closed, IGBTs
    /// off. `zero`: bypass open, every H-bridge cell outputting zero (lower IGBTs on), so the LC
    /// filter and the injection transformer are in circuit.
    #[arg(long, value_enum)]
    pub dvr: Option<super::scan_state::DvrState>,
    /// Also close these gate switches or IGBTs (comma-separated element names as lowered, e.g.
    /// `xda.byp` or `xd?.x*.qal`; `*` and `?` wildcards).
    #[arg(long, value_name = "NAMES")]
    pub on: Option<String>,
    /// Open these gate switches or IGBTs (as --on; applied after it).
    #[arg(long, value_name = "NAMES")]
    pub off: Option<String>,
    /// Override a DVR case's parameter by its dotted key, as in `emt run` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The LU of each point: `auto` (the sparse LU), `sparse` (faer's sparse LU, its symbolic
    /// factorisation once per scan), `dense` (faer's dense LU, a reference); both refine once.
    #[arg(long, value_enum, default_value_t = SolverArg::Auto)]
    pub solver: SolverArg,
    /// The port: NODE (against ground) or NODE,NODE2.
    #[arg(long)]
    pub port: String,
    /// Lowest frequency, Hz (> 0).
    #[arg(long, allow_negative_numbers = true)]
    pub from: f64,
    /// Highest frequency, Hz (> --from).
    #[arg(long, allow_negative_numbers = true)]
    pub to: f64,
    /// Number of frequencies (>= 2), --from and --to included.
    #[arg(long, default_value_t = 1000)]
    pub points: usize,
    /// Space the frequencies geometrically (default: evenly).
    #[arg(long)]
    pub log: bool,
    /// CSV output file: freq_hz,z_mag_ohm,z_deg,z_re_ohm,z_im_ohm (and the transfer's columns).
    #[arg(short = 'o', long, value_name = "FILE", default_value = "scan.csv")]
    pub output: PathBuf,
    /// Also draw |Z| and its angle against frequency to FILE (.png or .svg).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Also the transfer impedance v(OUT[,OUT2]) per ampere injected at the port (columns
    /// zt_mag_ohm,zt_deg,zt_re_ohm,zt_im_ohm).
    #[arg(long, value_name = "OUT[,OUT2]")]
    pub transfer: Option<String>,
}

/// The `--solver` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SolverArg {
    Auto,
    Dense,
    Sparse,
}

/// `NODE` or `NODE,NODE2` of the circuit (names as in the netlist, case-insensitive).
fn pair(c: &Circuit, what: &str, s: &str) -> Result<(NodeId, NodeId), Exit> {
    let node = |n: &str| -> Result<NodeId, Exit> {
        let n = n.trim();
        c.find_node(n)
            .or_else(|| c.find_node(&n.to_ascii_lowercase()))
            .ok_or_else(|| Exit::bad_input(format!("{what} `{s}`: no node `{n}` in the netlist")))
    };
    let p = match s.split_once(',') {
        Some((a, b)) => (node(a)?, node(b)?),
        None => (node(s)?, NodeId::GROUND),
    };
    if p.0 == p.1 {
        return Err(Exit::bad_input(format!(
            "{what} `{s}`: its two nodes are the same"
        )));
    }
    Ok(p)
}

fn check_grid(a: &Args) -> Result<(), Exit> {
    if !(a.from.is_finite() && a.from > 0.0) {
        return Err(Exit::bad_input(format!(
            "--from {}: must be a finite frequency > 0 Hz",
            a.from
        )));
    }
    if !(a.to.is_finite() && a.to > a.from) {
        return Err(Exit::bad_input(format!(
            "--to {}: must be finite and above --from {}",
            a.to, a.from
        )));
    }
    if !(2..=MAX_POINTS).contains(&a.points) {
        return Err(Exit::bad_input(format!(
            "--points {}: must be between 2 and {MAX_POINTS}",
            a.points
        )));
    }
    Ok(())
}

fn cols(out: &mut String, z: Complex<f64>) {
    let _ = write!(
        out,
        ",{},{},{},{}",
        format_number(z.norm()),
        format_number(z.arg().to_degrees()),
        format_number(z.re),
        format_number(z.im)
    );
}

/// Run `emt scan`.
pub fn run(a: Args) -> CmdResult {
    check_grid(&a)?;
    if let Some(p) = &a.plot {
        emt_plot::ImageFormat::from_path(p).map_err(Exit::bad_input)?;
    }
    let is_case = a
        .netlist
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    let mut net = if is_case {
        super::scan_state::case(&a.netlist, &a.set, a.dvr)?
    } else {
        if !a.set.is_empty() {
            return Err(Exit::bad_input(
                "--set: only for a DVR case file; a netlist's parameters are its `.param`s"
                    .to_string(),
            ));
        }
        super::scan_state::netlist(&a.netlist, a.dvr)?
    };
    super::scan_state::apply_on_off(&mut net, a.on.as_deref(), a.off.as_deref())?;
    let c = &net.circuit;
    let port = pair(c, "--port", &a.port)?;
    let mut outs = vec![port];
    if let Some(t) = &a.transfer {
        outs.push(pair(c, "--transfer", t)?);
    }
    let freqs = scan::grid(a.from, a.to, a.points, a.log);
    let solver = match a.solver {
        SolverArg::Auto => scan::Solver::Auto,
        SolverArg::Dense => scan::Solver::Dense,
        SolverArg::Sparse => scan::Solver::Sparse,
    };
    let z =
        scan::impedances_with(c, port, &outs, &freqs, &net.closed, solver).map_err(Exit::failed)?;
    let mut csv = String::from("freq_hz,z_mag_ohm,z_deg,z_re_ohm,z_im_ohm");
    if a.transfer.is_some() {
        csv.push_str(",zt_mag_ohm,zt_deg,zt_re_ohm,zt_im_ohm");
    }
    csv.push('\n');
    for (f, zs) in freqs.iter().zip(&z) {
        csv.push_str(&format_number(*f));
        for zk in zs {
            cols(&mut csv, *zk);
        }
        csv.push('\n');
    }
    emt_analysis::atomic::write_atomic(&a.output, csv.as_bytes())
        .map_err(|e| Exit::failed(format!("{}: {e}", a.output.display())))?;
    let zp: Vec<Complex<f64>> = z.iter().map(|zs| zs[0]).collect();
    let res = scan::resonances(&freqs, &zp);
    eprintln!("switch state: {}", net.state);
    eprintln!(
        "scan of {} at port {}: {} points, {} Hz .. {} Hz{}; {} resonance(s) (local extrema of |Z| on the grid):",
        a.netlist.display(),
        a.port,
        a.points,
        a.from,
        a.to,
        if a.log { " (log)" } else { "" },
        res.len()
    );
    for r in &res {
        eprintln!(
            "  {:>14.6} Hz  |Z| = {:<14.6e} ohm  {}",
            r.freq_hz,
            r.z_mag,
            if r.parallel {
                "maximum (parallel resonance)"
            } else {
                "minimum (series resonance)"
            }
        );
    }
    eprintln!("wrote {}", a.output.display());
    if let Some(p) = &a.plot {
        plot(p, &a, &freqs, &z)?;
        eprintln!("wrote {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn plot(p: &std::path::Path, a: &Args, freqs: &[f64], z: &[Vec<Complex<f64>>]) -> Result<(), Exit> {
    let db = |k: usize| -> Vec<f64> { z.iter().map(|zs| 20.0 * zs[k].norm().log10()).collect() };
    let deg = |k: usize| -> Vec<f64> { z.iter().map(|zs| zs[k].arg().to_degrees()).collect() };
    let (m0, d0) = (db(0), deg(0));
    let label0 = format!("Z({})", a.port);
    let mut curves = vec![emt_plot::BodeCurve {
        label: &label0,
        freq: freqs,
        mag_db: &m0,
        phase_deg: &d0,
    }];
    let (m1, d1) = (db(1.min(z[0].len() - 1)), deg(1.min(z[0].len() - 1)));
    let label1 = format!("Zt({})", a.transfer.as_deref().unwrap_or(""));
    if a.transfer.is_some() {
        curves.push(emt_plot::BodeCurve {
            label: &label1,
            freq: freqs,
            mag_db: &m1,
            phase_deg: &d1,
        });
    }
    let title = format!("{}: impedance (dB ohm)", a.netlist.display());
    emt_plot::bode(p, &title, emt_plot::FreqUnit::Hz, &curves).map_err(Exit::failed)
}
