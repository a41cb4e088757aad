//! `emt run` for `study = "dvr"` cases: runs the case with a progress bar, prints the summary and
//! writes `DIR/<case>/`: `summary.json`, the waveforms (`waveforms.csv`, COMTRADE `waveforms.cfg` +
//! `.dat`) and the figures (`load_voltage.png`, `spectrum.png`, `phase_a.png`, `inverter_dc.png`).

use super::run::Args;
use crate::exit::{CmdResult, Exit};
use emt_analysis::{create_writer, write_waveform, ComtradeOptions, RowSink};
use emt_cases::case::CaseFile;
use emt_cases::dvr::{self, DvrOutcome};
use emt_cases::Error;
use emt_plot::{Panel, SpectrumFigure, Trace, WaveformFigure};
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

/// Rows kept in memory for the figures when the waveforms are streamed to files.
const FIGURE_ROWS: usize = 100_000;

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
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let specs = dvr::channels(&c);
    let opts = ComtradeOptions {
        station: format!("emt {}", case.name),
        ..ComtradeOptions::default()
    };
    let mut files = Vec::new();
    for name in ["waveforms.csv", "waveforms.cfg"] {
        let p = dir.join(name);
        files.push((
            create_writer(&p, &specs, &opts).map_err(|e| io_err(&p, e))?,
            p,
        ));
    }
    let out = {
        let mut sinks: Vec<&mut dyn RowSink> = files
            .iter_mut()
            .map(|(w, _)| w.as_mut() as &mut dyn RowSink)
            .collect();
        let mut go = |t: f64| {
            progress(t);
            !crate::interrupt::requested()
        };
        dvr::run_with(
            &case.name,
            &c,
            dvr::RunOptions {
                progress: &mut go,
                stream: &mut sinks,
                keep_rows: FIGURE_ROWS,
                profile,
            },
        )
        .map_err(exit_of)
    };
    pb.finish_and_clear();
    let out = out?; // on an error the writers are dropped and their temporary files removed
    if out.summary.complete {
        for (w, p) in &mut files {
            w.finish().map_err(|e| io_err(p, e))?;
        }
    } else {
        // as `emt sim` does: the rows so far under `<name>.partial.<ext>`, marked incomplete
        let note = format!(
            "interrupted ({}) at t = {} s of {} s",
            crate::interrupt::reason(),
            out.stats.steps as f64 * c.sim.dt,
            c.sim.t_stop
        );
        for (w, p) in &mut files {
            let partial = emt_analysis::atomic::partial_path(p);
            w.finish_partial(&partial, &note)
                .map_err(|e| io_err(&partial, e))?;
        }
    }
    Ok(out)
}

/// `itic.png`: each load-voltage excursion as the (duration, magnitude) point that sets its margin,
/// on the ITI (CBEMA) curve.
fn itic_figure(out: &DvrOutcome, p: &Path, title: &str) -> Result<(), Exit> {
    use emt_cases::dvr::itic;
    let (x0, x1) = (1e-5, 100.0);
    // the envelopes as polylines: the sloped piece, then the steps (vertical at each breakpoint)
    let mut upper = vec![(x0, itic::UPPER[0].1), itic::UPPER[0], itic::UPPER[1]];
    let mut prev = itic::UPPER[1].0;
    for &(d, v) in &itic::UPPER[2..] {
        upper.push((prev, v));
        prev = d.min(x1);
        upper.push((prev, v));
    }
    let mut lower = Vec::new();
    let mut prev = x0;
    for &(d, v) in &itic::LOWER {
        lower.push((prev, v));
        prev = d.min(x1);
        lower.push((prev, v));
    }
    let pts = |sv: bool| -> Vec<(f64, f64)> {
        out.summary
            .itic_events
            .iter()
            .filter(|e| (e.signal == "sv") == sv)
            .map(|e| (e.point_duration_s, e.point_pu))
            .collect()
    };
    let fig = emt_plot::CurveFigure {
        title: title.into(),
        envelopes: vec![&upper, &lower],
        points: vec![
            ("space vector (every step)", pts(true)),
            ("phases a, b, c (Urms(1/2))", pts(false)),
        ],
        x_range: (x0, x1),
        y_range: (0.0, 2.0),
        x_label: "duration (s)".into(),
        y_label: "load voltage (pu)".into(),
        size: (900, 600),
    };
    emt_plot::curve(p, &fig).map_err(|e| io_err(p, e))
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

fn io_err(path: &Path, e: impl std::fmt::Display) -> Exit {
    Exit::failed(format!("{}: {e}", path.display()))
}

/// Write summary.json, the waveforms and the figures of a run into `dir`.
pub fn write_outputs(out: &DvrOutcome, dir: &Path) -> Result<(), Exit> {
    write_results(out, dir, true)
}

/// Write summary.json and the figures, and the waveform files when `waveforms` (not already streamed).
fn write_results(out: &DvrOutcome, dir: &Path, waveforms: bool) -> Result<(), Exit> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let json = serde_json::to_string_pretty(&out.summary).map_err(Exit::failed)?;
    let p = dir.join("summary.json");
    emt_analysis::atomic::write_atomic(&p, (json + "\n").as_bytes()).map_err(|e| io_err(&p, e))?;
    let w = &out.waveforms;
    for name in ["waveforms.csv", "waveforms.cfg"]
        .iter()
        .filter(|_| waveforms)
    {
        let p = dir.join(name);
        let opts = ComtradeOptions {
            station: format!("emt {}", out.summary.case),
            ..ComtradeOptions::default()
        };
        write_waveform(&p, w, &opts).map_err(|e| io_err(&p, e))?;
    }
    let pu = |name: &str| -> Result<Vec<f64>, Exit> {
        let c = w.channel(name).map_err(Exit::failed)?;
        Ok(c.values.iter().map(|v| v / out.v_nom_pk).collect())
    };
    let t = &w.time;
    let (la, lb, lc) = (pu("v(load_a)")?, pu("v(load_b)")?, pu("v(load_c)")?);
    let title = |what: &str| {
        format!(
            "{}: {what} ({}, {})",
            out.summary.case,
            out.summary.controller,
            if out.summary.reference {
                "reference scheme"
            } else {
                "delta scheme"
            }
        )
    };
    let p = dir.join("load_voltage.png");
    emt_plot::three_phase(
        &p,
        &title("load voltage"),
        t,
        [("Va (pu)", &la), ("Vb (pu)", &lb), ("Vc (pu)", &lc)],
    )
    .map_err(|e| io_err(&p, e))?;
    let p = dir.join("spectrum.png");
    // the analysis in pu, so the title reads like the thesis's "Fundamental (50Hz) = 0.9351"
    // (none for a run stopped before its THD window ended)
    let mut thd_pu = out.thd[0].clone();
    if !thd_pu.spectrum.is_empty() {
        let k = 1.0 / out.v_nom_pk;
        thd_pu.fundamental *= k;
        thd_pu.dc *= k;
        thd_pu.harmonics.iter_mut().for_each(|h| h.magnitude *= k);
        thd_pu.spectrum.iter_mut().for_each(|b| b.magnitude *= k);
        let fig = SpectrumFigure {
            time: t,
            values: &la,
            signal_label: "Va (pu)".into(),
            result: &thd_pu,
            f0: out.case.network.f,
            max_order: 20,
            size: (900, 650),
        };
        emt_plot::spectrum(&p, &fig).map_err(|e| io_err(&p, e))?;
    }
    itic_figure(
        out,
        &dir.join("itic.png"),
        &title("load voltage against the ITI (CBEMA) curve"),
    )?;
    let (pa, ia) = (pu("v(pcc_a)")?, pu("v(inj_a)")?);
    let p = dir.join("phase_a.png");
    let fig = WaveformFigure {
        title: title("phase a"),
        time: t,
        panels: vec![
            Panel {
                y_label: "PCC (pu)".into(),
                traces: vec![Trace {
                    label: "",
                    values: &pa,
                }],
            },
            Panel {
                y_label: "injected (pu)".into(),
                traces: vec![Trace {
                    label: "",
                    values: &ia,
                }],
            },
            Panel {
                y_label: "load (pu)".into(),
                traces: vec![Trace {
                    label: "",
                    values: &la,
                }],
            },
        ],
        size: (900, 700),
    };
    emt_plot::waveforms(&p, &fig).map_err(|e| io_err(&p, e))?;
    let kv = |name: &str| -> Result<Vec<f64>, Exit> {
        Ok(w.channel(name)
            .map_err(Exit::failed)?
            .values
            .iter()
            .map(|v| v / 1e3)
            .collect())
    };
    let (va, vb, vc) = (kv("v(inv_a)")?, kv("v(inv_b)")?, kv("v(inv_c)")?);
    let dc = if w.channel("v(rect_dc)").is_ok() {
        Some(kv("v(rect_dc)")?)
    } else {
        None
    };
    let mut panels = vec![Panel {
        y_label: "inverter (kV)".into(),
        traces: vec![
            Trace {
                label: "a",
                values: &va,
            },
            Trace {
                label: "b",
                values: &vb,
            },
            Trace {
                label: "c",
                values: &vc,
            },
        ],
    }];
    if let Some(dc) = &dc {
        panels.push(Panel {
            y_label: "rectifier DC (kV)".into(),
            traces: vec![Trace {
                label: "",
                values: dc,
            }],
        });
    }
    let p = dir.join("inverter_dc.png");
    let fig = WaveformFigure {
        title: title("inverter output and DC side"),
        time: t,
        panels,
        size: (900, 600),
    };
    emt_plot::waveforms(&p, &fig).map_err(|e| io_err(&p, e))?;
    Ok(())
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
