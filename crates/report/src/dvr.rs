//! The files of a DVR case run in `DIR/<case>/`: `summary.json`, the waveforms and the figures.

use crate::{create_dir, write_err, write_text, Error};
use emt_analysis::{create_writer, write_waveform, ComtradeOptions, RowSink};
use emt_cases::dvr::DvrOutcome;
use emt_plot::{Panel, SpectrumFigure, Trace, WaveformFigure};
use std::path::Path;

/// The `summary.json` text of a run (pretty, with a final line break).
pub fn summary_json(out: &DvrOutcome) -> Result<String, Error> {
    Ok(serde_json::to_string_pretty(&out.summary)? + "\n")
}

/// The COMTRADE options of a case's waveform files.
pub fn comtrade_options(case: &str) -> ComtradeOptions {
    ComtradeOptions {
        station: format!("emt {case}"),
        ..ComtradeOptions::default()
    }
}

/// `itic.png`: each load-voltage excursion as the (duration, magnitude) point that sets its margin,
/// on the ITI (CBEMA) curve.
fn itic_figure(out: &DvrOutcome, p: &Path, title: &str) -> Result<(), Error> {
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
    emt_plot::curve(p, &fig).map_err(|e| write_err(p, e))
}

/// Write summary.json and the figures, and the waveform files when `waveforms` (not already streamed).
pub fn write_results(out: &DvrOutcome, dir: &Path, waveforms: bool) -> Result<(), Error> {
    create_dir(dir)?;
    write_text(&dir.join("summary.json"), &summary_json(out)?)?;
    let w = &out.waveforms;
    for name in ["waveforms.csv", "waveforms.cfg"]
        .iter()
        .filter(|_| waveforms)
    {
        let p = dir.join(name);
        write_waveform(&p, w, &comtrade_options(&out.summary.case))
            .map_err(|e| write_err(&p, e))?;
    }
    let pu = |name: &str| -> Result<Vec<f64>, Error> {
        let c = w.channel(name)?;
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
    .map_err(|e| write_err(&p, e))?;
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
        emt_plot::spectrum(&p, &fig).map_err(|e| write_err(&p, e))?;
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
    emt_plot::waveforms(&p, &fig).map_err(|e| write_err(&p, e))?;
    let kv = |name: &str| -> Result<Vec<f64>, Error> {
        Ok(w.channel(name)?.values.iter().map(|v| v / 1e3).collect())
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
    emt_plot::waveforms(&p, &fig).map_err(|e| write_err(&p, e))?;
    Ok(())
}

/// Rows kept in memory for the figures when the waveforms are streamed to files.
pub const FIGURE_ROWS: usize = 100_000;

/// How [`run_to_dir`] reports and stops.
pub struct DirRun<'a> {
    /// Called with the simulated time (s); `false` stops the run (`summary.complete` is then false).
    pub progress: &'a mut dyn FnMut(f64) -> bool,
    /// More sinks of the decimated rows, after the two files (e.g. a copy of every row in memory).
    pub extra: &'a mut [&'a mut dyn RowSink],
    /// Time the step loop's phases (`--stats`).
    pub profile: bool,
    /// Why a stopped run stopped, for the partial files' note (e.g. `Ctrl-C`).
    pub reason: &'a dyn Fn() -> String,
}

/// Run the DVR case `c` (named `name`) streaming its waveforms to `dir/waveforms.csv` and
/// `dir/waveforms.cfg` (+ `.dat`) as they are produced: each renamed into place when complete, or
/// for a stopped run written as `waveforms.partial.*` marked incomplete. Only a thinned copy
/// ([`FIGURE_ROWS`]) stays in the outcome's waveforms, for the figures. On an error the partial
/// files are removed.
pub fn run_to_dir(
    name: &str,
    c: &emt_cases::dvr::DvrCase,
    dir: &Path,
    run: DirRun<'_>,
) -> Result<DvrOutcome, Error> {
    create_dir(dir)?;
    let specs = emt_cases::dvr::channels(c);
    let opts = comtrade_options(name);
    let mut files = Vec::new();
    for file in ["waveforms.csv", "waveforms.cfg"] {
        let p = dir.join(file);
        files.push((
            create_writer(&p, &specs, &opts).map_err(|e| write_err(&p, e))?,
            p,
        ));
    }
    let out = {
        let mut sinks: Vec<&mut dyn RowSink> = files
            .iter_mut()
            .map(|(w, _)| w.as_mut() as &mut dyn RowSink)
            .collect();
        for s in run.extra.iter_mut() {
            sinks.push(&mut **s);
        }
        emt_cases::dvr::run_with(
            name,
            c,
            emt_cases::dvr::RunOptions {
                progress: run.progress,
                stream: &mut sinks,
                keep_rows: FIGURE_ROWS,
                profile: run.profile,
            },
        )?
    }; // on an error the writers are dropped and their temporary files removed
    if out.summary.complete {
        for (w, p) in &mut files {
            w.finish().map_err(|e| write_err(p, e))?;
        }
    } else {
        // as `emt sim` does: the rows so far under `<name>.partial.<ext>`, marked incomplete
        let note = format!(
            "interrupted ({}) at t = {} s of {} s",
            (run.reason)(),
            out.stats.steps as f64 * c.sim.dt,
            c.sim.t_stop
        );
        for (w, p) in &mut files {
            let partial = emt_analysis::atomic::partial_path(p);
            w.finish_partial(&partial, &note)
                .map_err(|e| write_err(&partial, e))?;
        }
    }
    Ok(out)
}
