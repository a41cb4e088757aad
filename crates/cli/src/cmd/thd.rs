//! `emt thd`: FFT/THD of one signal of a waveform file (CSV or COMTRADE), the powergui way or
//! over integer harmonics only; text table, `--json`, and the powergui-style figure (`--plot`).

use crate::exit::{CmdResult, Exit};
use emt_analysis::{analyse, read_waveform, ThdConfig, ThdMode};
use std::path::PathBuf;
use std::process::ExitCode;

/// Which bins count in the THD.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Mode {
    /// MATLAB powergui: every bin above the fundamental up to --max-freq (interharmonics count).
    Powergui,
    /// Integer harmonics 2..=--max-order only (IEEE 519).
    Harmonic,
}

/// Arguments of `emt thd`.
#[derive(clap::Args)]
pub struct Args {
    /// Waveform file: `.csv` (header row, time first) or COMTRADE `.cfg` (with the `.dat` beside it).
    pub file: PathBuf,
    /// Signal (column or channel) name.
    #[arg(long)]
    pub signal: String,
    /// Fundamental frequency, Hz.
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    pub f0: f64,
    /// Window start, s (the window starts at the last sample at or before it; default: first sample).
    #[arg(long, allow_negative_numbers = true)]
    pub start: Option<f64>,
    /// Window length in whole cycles of f0.
    #[arg(long, default_value_t = 1)]
    pub cycles: usize,
    /// THD definition.
    #[arg(long, value_enum, default_value_t = Mode::Powergui)]
    pub mode: Mode,
    /// Highest frequency in the THD sum, Hz (default: Nyquist).
    #[arg(long)]
    pub max_freq: Option<f64>,
    /// Highest harmonic order in the table, the figure and (harmonic mode) the THD sum.
    #[arg(long, default_value_t = 50)]
    pub max_order: usize,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    pub json: bool,
    /// Also draw the powergui-style figure (signal with the window in red, spectrum bars) to FILE (.png or .svg).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
}

/// Run `emt thd`.
pub fn run(a: Args) -> CmdResult {
    if let Some(p) = &a.plot {
        emt_plot::ImageFormat::from_path(p).map_err(Exit::bad_input)?;
    }
    let w = read_waveform(&a.file).map_err(Exit::bad_input)?;
    let ch = w
        .channel(&a.signal)
        .map_err(|e| Exit::bad_input(format!("{}: {e}", a.file.display())))?;
    let cfg = ThdConfig {
        f0: a.f0,
        start: a.start.unwrap_or(w.time[0]),
        cycles: a.cycles,
        mode: match a.mode {
            Mode::Powergui => ThdMode::Powergui,
            Mode::Harmonic => ThdMode::Harmonic,
        },
        max_freq: a.max_freq,
        max_order: a.max_order,
    };
    let r = analyse(&w.time, &ch.values, &cfg)
        .map_err(|e| Exit::bad_input(format!("{}: {e}", a.file.display())))?;
    if r.thd_percent.is_nan() {
        // no fundamental in the window (an all-zero or DC signal, or a wrong --f0): no THD to report
        let top = r
            .spectrum
            .iter()
            .fold(None::<&emt_analysis::SpectrumBin>, |m, b| match m {
                Some(m) if m.magnitude >= b.magnitude => Some(m),
                _ => Some(b),
            });
        let largest = top.map_or("no component".to_string(), |b| {
            format!("{:e} at {} Hz", b.magnitude, b.frequency_hz)
        });
        return Err(Exit::bad_input(format!(
            "{}: signal `{}`: THD undefined: the fundamental at {} Hz is {:e} in the window {} s .. {} s, \
             negligible against the largest component ({largest}); is --f0 right, or is the signal zero?",
            a.file.display(),
            ch.name,
            a.f0,
            r.fundamental,
            r.window_start,
            r.window_end
        )));
    }
    let mode_name = match a.mode {
        Mode::Powergui => "powergui",
        Mode::Harmonic => "harmonic",
    };
    if a.json {
        let harmonics: Vec<serde_json::Value> = r
            .harmonics
            .iter()
            .map(|h| {
                serde_json::json!({
                    "order": h.order, "frequency_hz": h.frequency_hz, "magnitude": h.magnitude, "percent": h.percent
                })
            })
            .collect();
        let obj = serde_json::json!({
            "signal": ch.name,
            "unit": ch.unit,
            "mode": mode_name,
            "f0": a.f0,
            "cycles": a.cycles,
            "window_start": r.window_start,
            "window_end": r.window_end,
            "samples_per_cycle": r.samples_per_cycle,
            "resampled": r.resampled,
            "fundamental": r.fundamental,
            "fundamental_phase_deg": r.fundamental_phase_deg,
            "thd_percent": r.thd_percent,
            "dc": r.dc,
            "harmonics": harmonics,
        });
        println!("{obj}");
    } else {
        let unit = if ch.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", ch.unit)
        };
        println!(
            "{} `{}`: window {} s .. {} s ({} cycles of {} Hz, {} samples/cycle{})",
            a.file.display(),
            ch.name,
            r.window_start,
            r.window_end,
            a.cycles,
            a.f0,
            r.samples_per_cycle,
            if r.resampled {
                ", resampled linearly"
            } else {
                ""
            }
        );
        println!(
            "Fundamental ({} Hz) = {:.6}{unit} (peak), phase {:.3} deg",
            a.f0, r.fundamental, r.fundamental_phase_deg
        );
        let span = match (a.mode, a.max_freq) {
            (Mode::Powergui, Some(f)) => format!("all bins above the fundamental up to {f} Hz"),
            (Mode::Powergui, None) => "all bins above the fundamental up to Nyquist".to_string(),
            (Mode::Harmonic, _) => format!("harmonics 2..{}", a.max_order),
        };
        println!("THD = {:.4} % ({mode_name}: {span})", r.thd_percent);
        println!("DC = {:.6}{unit}", r.dc);
        println!(
            "{:>5} {:>11} {:>16} {:>10}",
            "order", "freq (Hz)", "magnitude", "% of fund"
        );
        for h in &r.harmonics {
            println!(
                "{:>5} {:>11.3} {:>16.6} {:>10.4}",
                h.order, h.frequency_hz, h.magnitude, h.percent
            );
        }
    }
    if let Some(p) = &a.plot {
        let label = if ch.unit.is_empty() {
            ch.name.clone()
        } else {
            format!("{} ({})", ch.name, ch.unit)
        };
        let fig = emt_plot::SpectrumFigure {
            time: &w.time,
            values: &ch.values,
            signal_label: label,
            result: &r,
            f0: a.f0,
            max_order: a.max_order,
            size: (900, 700),
        };
        emt_plot::spectrum(p, &fig).map_err(Exit::failed)?;
    }
    Ok(ExitCode::SUCCESS)
}
