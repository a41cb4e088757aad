//! `emt run` for `study = "dvr"` cases: runs the case with a progress bar, prints the summary and
//! writes `DIR/<case>/`: `summary.json`, the waveforms (`waveforms.csv`, COMTRADE `waveforms.cfg` +
//! `.dat`) and the figures (`load_voltage.png`, `spectrum.png`, `phase_a.png`, `inverter_dc.png`).

use super::run::Args;
use crate::exit::{CmdResult, Exit};
use emt_cases::case::CaseFile;
use emt_cases::dvr::{self, DvrOutcome};
use emt_cases::Error;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

/// Map a DVR error to an exit code: a failed simulation 1, everything else is bad input (2).
pub fn exit_of(e: Error) -> Exit {
    match e {
        Error::DvrSim { .. } | Error::DvrThd { .. } => Exit::failed(e),
        _ => Exit::bad_input(e),
    }
}

/// Run one DVR case file; with `bar`, a progress bar appears on standard error once the run has taken
/// more than a second.
/// A run needing more than `max_steps` network steps is refused before it starts.
pub fn simulate(case: &CaseFile, bar: bool, max_steps: f64) -> Result<DvrOutcome, Exit> {
    simulate_to(case, bar, max_steps, None, false)
}

/// [`simulate`]; with `dir`, the waveforms stream to `dir/waveforms.csv` and `dir/waveforms.cfg` as
/// they are produced (each renamed into place when complete, also after Ctrl-C, which stops the run:
/// `summary.complete` is then false) and only a thinned copy stays in memory for the figures. With
/// `profile`, the step loop's phases are timed (`--stats`).
pub fn simulate_to(
    case: &CaseFile,
    bar: bool,
    max_steps: f64,
    dir: Option<&Path>,
    profile: bool,
) -> Result<DvrOutcome, Exit> {
    let c = dvr::load(case).map_err(exit_of)?;
    crate::exit::check_steps(
        &format!("{} (sim.t_stop, sim.dt)", case.path.display()),
        c.sim.t_stop,
        c.sim.dt,
        max_steps,
    )?;
    let pb = ProgressBar::with_draw_target(
        Some((c.sim.t_stop * 1e3) as u64),
        ProgressDrawTarget::hidden(),
    );
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:40}] {pos}/{len} ms simulated, {elapsed} elapsed, eta {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_prefix(case.name.clone());
    let start = Instant::now();
    let mut shown = false;
    let mut progress = |t: f64| {
        if bar && !shown && start.elapsed().as_secs_f64() > 1.0 {
            pb.set_draw_target(ProgressDrawTarget::stderr());
            shown = true;
        }
        pb.set_position((t * 1e3) as u64);
    };
    let Some(dir) = dir else {
        let out = dvr::run(&case.name, &c, &mut progress).map_err(exit_of);
        pb.finish_and_clear();
        return out;
    };
    let mut go = |t: f64| {
        progress(t);
        !crate::interrupt::requested()
    };
    let out = emt_report::dvr::run_to_dir(
        &case.name,
        &c,
        dir,
        emt_report::dvr::DirRun {
            progress: &mut go,
            extra: &mut [],
            profile,
            reason: &|| crate::interrupt::reason().to_string(),
        },
    );
    pb.finish_and_clear();
    out.map_err(report_exit)
}

/// Map a result-file error to an exit code: the run's own errors as [`exit_of`], a file that
/// cannot be written 1.
pub fn report_exit(e: emt_report::Error) -> Exit {
    match e {
        emt_report::Error::Case(e) => exit_of(e),
        e => Exit::failed(e),
    }
}

/// One line describing the ITIC event that sets the margin.
pub fn itic_event_text(e: &emt_cases::dvr::itic::Event) -> String {
    format!(
        "worst ITIC event: {} {:?} from {:.4} s lasting {:.2} ms (extreme {:.3} pu); {:.3} pu held for {:.2} ms, margin {:+.3} pu",
        e.signal,
        e.kind,
        e.start_s,
        e.duration_s * 1e3,
        e.extreme_pu,
        e.point_pu,
        e.point_duration_s * 1e3,
        e.margin_pu
    )
    .to_lowercase()
}

/// Write summary.json, the waveforms and the figures of a run into `dir`.
pub fn write_outputs(out: &DvrOutcome, dir: &Path) -> Result<(), Exit> {
    write_results(out, dir, true)
}

/// Write summary.json and the figures, and the waveform files when `waveforms` (not already streamed).
fn write_results(out: &DvrOutcome, dir: &Path, waveforms: bool) -> Result<(), Exit> {
    emt_report::dvr::write_results(out, dir, waveforms).map_err(Exit::failed)
}

/// One line per criterion, for the terminal.
pub fn print_summary(out: &DvrOutcome) {
    let s = &out.summary;
    println!(
        "{} ({}, {} scheme): load-voltage THD {:.3} % (a {:.3}, b {:.3}, c {:.3}), fundamental (a) {:.4} pu",
        s.case,
        s.controller,
        if s.reference { "reference" } else { "delta" },
        s.thd_percent,
        s.thd_percent_phases[0],
        s.thd_percent_phases[1],
        s.thd_percent_phases[2],
        s.fundamental_pu
    );
    println!(
        "  load voltage {:.4} pu, PCC voltage {:.4} pu, response time {}",
        s.load_voltage_pu,
        s.pcc_voltage_pu,
        s.response_time_ms.map_or(
            if s.complete {
                "never (not recovered)"
            } else {
                "unknown (run stopped)"
            }
            .to_string(),
            |r| format!("{r:.2} ms")
        )
    );
    for c in &s.criteria {
        let value = c.value.map_or("null".to_string(), |v| format!("{v:.4}"));
        println!(
            "  {:<17} {:>10} limit {:<8} {}",
            c.name,
            value,
            c.limit,
            if c.passed { "pass" } else { "FAIL" }
        );
        if let Some(e) = &c.event {
            println!("    {}", itic_event_text(e));
        }
    }
    let sim_s = out.case.sim.t_stop;
    println!(
        "  {} steps, {:.2} s wall for {:.2} s simulated ({:.2} s per simulated second), {} factorisations, {} cache hits",
        s.steps,
        s.wall_time_s,
        sim_s,
        s.wall_time_s / sim_s,
        out.stats.factorisations,
        out.stats.cache_hits
    );
}

/// Run a `study = "dvr"` case.
pub fn run(case: &CaseFile, args: &Args) -> CmdResult {
    if let Err(e) = crate::interrupt::install() {
        eprintln!("warning: {e}");
    }
    let dir = args.out.join(&case.name);
    let out = simulate_to(case, true, args.max_steps, Some(&dir), args.stats)?;
    print_summary(&out);
    if let Some(h) = &out.harmonics {
        let m = &h.margins;
        println!(
            "  harmonic compensation {:?}: loop phase margin {} at {}, gain margin {}",
            h.orders,
            m.phase_margin_deg
                .map_or("none".into(), |p| format!("{p:.1} deg")),
            m.gain_crossover.map_or("-".into(), |w| format!(
                "{:.0} Hz",
                w / (2.0 * std::f64::consts::PI)
            )),
            m.gain_margin
                .map_or("infinite".into(), |g| format!("{:.1} dB", 20.0 * g.log10())),
        );
    }
    if args.stats {
        print!(
            "{}",
            super::sim::stats_table(&out.stats, out.case.sim.t_stop)
        );
        println!("  detector transitions (s, injecting): {:?}", out.events);
        println!("  controller: {:?}", out.gains);
    }
    write_results(&out, &dir, false)?;
    println!("  wrote {}", dir.display());
    if !out.summary.complete {
        eprintln!(
            "emt run: interrupted ({}); the waveforms up to the stop are in waveforms.partial.csv/.cfg (marked incomplete) and summary.json says \"complete\": false",
            crate::interrupt::reason()
        );
        return Ok(ExitCode::from(crate::interrupt::exit_code()));
    }
    Ok(ExitCode::SUCCESS)
}
