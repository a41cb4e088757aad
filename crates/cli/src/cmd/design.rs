//! `emt design`: controller design from a plant model (IMC, IMC-PID, Cohen-Coon) with the nominal
//! loop's step metrics, margins, Ms and Mt; text report or `--json`; `--bode` draws L, S and T.

use crate::exit::{CmdResult, Exit};
use emt_control::analysis::Response;
use emt_control::design::{design_cohen_coon, design_imc, design_imc_pid, DesignReport};
use emt_control::design_summary::DesignSummary;
use emt_control::imc::ImcDesign;
use emt_control::poly::format_sig;
use emt_control::tuning::{CohenCoonForm, ImcPidForm};
use emt_control::{ControlError, Tf};
use std::path::PathBuf;
use std::process::ExitCode;

/// The design methods.
#[derive(clap::Subcommand)]
pub enum Design {
    /// Internal model control from a rational plant (optionally with dead time).
    Imc(ImcArgs),
    /// IMC-PID (Rivera-Morari-Skogestad, first-order Pade) from K e^(-theta s)/(tau s + 1).
    ImcPid(ImcPidArgs),
    /// Cohen-Coon PI/PID from K e^(-theta s)/(tau s + 1).
    CohenCoon(CohenCoonArgs),
}

/// Arguments of `emt design imc`.
#[derive(clap::Args)]
pub struct ImcArgs {
    /// Plant numerator coefficients, descending powers of s, e.g. "1.6667e7".
    #[arg(long, allow_hyphen_values = true)]
    pub plant_num: String,
    /// Plant denominator coefficients, descending powers of s, e.g. "1 333.33 1.6667e7".
    #[arg(long, allow_hyphen_values = true)]
    pub plant_den: String,
    /// Plant dead time, s.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub delay: f64,
    /// IMC filter time constant lambda, s.
    #[arg(long, allow_negative_numbers = true)]
    pub lambda: f64,
    /// IMC filter order n (default: the smallest that makes q(s) proper).
    #[arg(long)]
    pub order: Option<usize>,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    pub json: bool,
    /// Draw the Bode plot of the loop L, sensitivity S and complementary sensitivity T to FILE (.png or .svg).
    #[arg(long, value_name = "FILE")]
    pub bode: Option<PathBuf>,
}

/// FOPDT model and output flags shared by imc-pid and cohen-coon.
#[derive(clap::Args)]
pub struct Fopdt {
    /// Process gain K.
    #[arg(long, allow_negative_numbers = true)]
    pub k: f64,
    /// Time constant tau, s.
    #[arg(long, allow_negative_numbers = true)]
    pub tau: f64,
    /// Dead time theta, s.
    #[arg(long, allow_negative_numbers = true)]
    pub theta: f64,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    pub json: bool,
}

/// IMC-PID form.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ImcPidFormArg {
    /// PI (Rivera's improved PI).
    Pi,
    /// Ideal PID.
    Pid,
    /// Ideal PID with a first-order filter.
    PidFilter,
}

/// Cohen-Coon form.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum CohenCoonFormArg {
    /// PI.
    Pi,
    /// Ideal PID.
    Pid,
}

/// Arguments of `emt design imc-pid`.
#[derive(clap::Args)]
pub struct ImcPidArgs {
    #[command(flatten)]
    fopdt: Fopdt,
    /// IMC filter time constant lambda, s.
    #[arg(long, allow_negative_numbers = true)]
    pub lambda: f64,
    /// Controller form.
    #[arg(long, value_enum, default_value_t = ImcPidFormArg::Pid)]
    pub form: ImcPidFormArg,
}

/// Arguments of `emt design cohen-coon`.
#[derive(clap::Args)]
pub struct CohenCoonArgs {
    #[command(flatten)]
    fopdt: Fopdt,
    /// Controller form.
    #[arg(long, value_enum, default_value_t = CohenCoonFormArg::Pid)]
    pub form: CohenCoonFormArg,
}

/// Run `emt design`.
pub fn run(d: Design) -> CmdResult {
    match d {
        Design::Imc(a) => run_imc(a),
        Design::ImcPid(a) => {
            let f = &a.fopdt;
            let form = match a.form {
                ImcPidFormArg::Pi => ImcPidForm::Pi,
                ImcPidFormArg::Pid => ImcPidForm::Pid,
                ImcPidFormArg::PidFilter => ImcPidForm::PidFilter,
            };
            let r = design_imc_pid(f.k, f.tau, f.theta, a.lambda, form).map_err(fopdt_bad)?;
            let title = format!(
                "IMC-PID ({:?}) for {} e^(-{} s)/({} s + 1), lambda = {} s",
                a.form,
                format_sig(f.k),
                format_sig(f.theta),
                format_sig(f.tau),
                format_sig(a.lambda)
            );
            emit(&title, &r, f.json, None)
        }
        Design::CohenCoon(a) => {
            let f = &a.fopdt;
            let form = match a.form {
                CohenCoonFormArg::Pi => CohenCoonForm::Pi,
                CohenCoonFormArg::Pid => CohenCoonForm::Pid,
            };
            let r = design_cohen_coon(f.k, f.tau, f.theta, form).map_err(fopdt_bad)?;
            let title = format!(
                "Cohen-Coon ({:?}) for {} e^(-{} s)/({} s + 1)",
                a.form,
                format_sig(f.k),
                format_sig(f.theta),
                format_sig(f.tau)
            );
            emit(&title, &r, f.json, None)
        }
    }
}

/// A design error of the FOPDT commands, naming `--tau`/`--theta` for a grid refused as too large.
fn fopdt_bad(e: ControlError) -> Exit {
    match e {
        ControlError::Numerical { .. } | ControlError::Limit { .. } => {
            Exit::bad_input(format!("--tau/--theta: {e}"))
        }
        e => Exit::bad_input(e),
    }
}

fn bad(e: ControlError) -> Exit {
    Exit::bad_input(e)
}

/// Parse "C0 C1 ..." (spaces and/or commas) into numbers; `flag` names the option in errors.
fn parse_coeffs(flag: &str, s: &str) -> Result<Vec<f64>, Exit> {
    let v: Result<Vec<f64>, Exit> = s
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| Exit::bad_input(format!("{flag}: `{t}` is not a finite number")))
        })
        .collect();
    let v = v?;
    if v.is_empty() {
        return Err(Exit::bad_input(format!("{flag}: no coefficients given")));
    }
    Ok(v)
}

fn run_imc(a: ImcArgs) -> CmdResult {
    if let Some(p) = &a.bode {
        emt_plot::ImageFormat::from_path(p).map_err(Exit::bad_input)?;
    }
    let num = parse_coeffs("--plant-num", &a.plant_num)?;
    let den = parse_coeffs("--plant-den", &a.plant_den)?;
    if den.iter().all(|&x| x == 0.0) {
        return Err(Exit::bad_input("--plant-den: the denominator is all zeros"));
    }
    let plant = Tf::new(&num, &den).map_err(bad)?;
    let (d, r) = design_imc(&plant, a.delay, a.lambda, a.order)
        .map_err(|e| Exit::bad_input(format!("--order/--delay/--plant-den: {e}")))?;
    if let Some(p) = &a.bode {
        draw_bode(p, &r.response).map_err(Exit::failed)?;
    }
    let title = format!(
        "IMC for G(s) = {}{}, lambda = {} s, filter order {}",
        plant.pretty(),
        if d.delay > 0.0 {
            format!(" e^(-{} s)", format_sig(d.delay))
        } else {
            String::new()
        },
        format_sig(d.lambda),
        d.order
    );
    emit(&title, &r, a.json, Some(&d))
}

fn emit(title: &str, r: &DesignReport, as_json: bool, imc: Option<&ImcDesign>) -> CmdResult {
    let m = &r.margins;
    if as_json {
        let o = serde_json::to_value(DesignSummary::of(r, imc)).map_err(Exit::failed)?;
        println!("{o}");
        return Ok(ExitCode::SUCCESS);
    }
    println!("{title}");
    if let Some(q) = &r.q {
        println!("  q(s)  = {}", q.pretty());
    }
    match &r.controller {
        Some(c) => println!("  Gc(s) = {}", c.pretty()),
        None => println!("  Gc(s) = q / (1 - q G e^(-theta s)) (not rational with dead time: use the IMC structure)"),
    }
    match r.pid {
        Some(p) => println!(
            "  PID equivalent Kc (1 + 1/(tau_I s) + tau_D s)/(tau_F s + 1): Kc = {}, tau_I = {} s, tau_D = {} s, tau_F = {} s",
            format_sig(p.kc),
            format_sig(p.ti),
            format_sig(p.td),
            format_sig(p.tf)
        ),
        None => println!("  PID equivalent: none (Gc is not exactly an ideal PID times a first-order filter)"),
    }
    let opt = |x: Option<f64>, unit: &str| {
        x.map_or("undefined".to_string(), |v| {
            format!("{} {unit}", format_sig(v))
        })
    };
    match &r.step {
        Ok(s) => println!(
            "  closed-loop step: rise time (10-90 %) {}, settling time (2 %) {}, overshoot {} %, peak time {}",
            opt(s.rise_time, "s"),
            opt(s.settling_time, "s"),
            format_sig(s.overshoot_percent),
            s.peak_time.map_or("none (no overshoot)".to_string(), |v| format!("{} s", format_sig(v)))
        ),
        Err(e) => println!("  closed-loop step: {e}"),
    }
    println!(
        "  gain margin {}{}; phase margin {}{}",
        m.gain_margin_db()
            .map_or("inf (no phase crossover)".to_string(), |g| format!(
                "{} dB",
                format_sig(g)
            )),
        m.phase_crossover
            .map_or(String::new(), |w| format!(" at {} rad/s", format_sig(w))),
        m.phase_margin_deg
            .map_or("inf (no gain crossover)".to_string(), |p| format!(
                "{} deg",
                format_sig(p)
            )),
        m.gain_crossover
            .map_or(String::new(), |w| format!(" at {} rad/s", format_sig(w)))
    );
    println!(
        "  Ms = {} dB at {} rad/s, Mt = {} dB at {} rad/s",
        format_sig(r.ms.db()),
        format_sig(r.ms.w),
        format_sig(r.mt.db()),
        format_sig(r.mt.w)
    );
    Ok(ExitCode::SUCCESS)
}

fn draw_bode(path: &std::path::Path, resp: &Response) -> Result<(), String> {
    let ws = resp.freq_grid().map_err(|e| e.to_string())?;
    let l = resp.bode(&ws);
    let s = emt_control::analysis::bode_of(|w| resp.s_freq(w), &ws);
    let t = emt_control::analysis::bode_of(|w| resp.t_freq(w), &ws);
    let cols = |b: &[emt_control::analysis::BodePoint]| -> (Vec<f64>, Vec<f64>) {
        (
            b.iter().map(|p| p.mag_db).collect(),
            b.iter().map(|p| p.phase_deg).collect(),
        )
    };
    let (lm, lp) = cols(&l);
    let (sm, sp) = cols(&s);
    let (tm, tp) = cols(&t);
    let curves = [
        emt_plot::BodeCurve {
            label: "L = Gc G",
            freq: &ws,
            mag_db: &lm,
            phase_deg: &lp,
        },
        emt_plot::BodeCurve {
            label: "S = 1/(1+L)",
            freq: &ws,
            mag_db: &sm,
            phase_deg: &sp,
        },
        emt_plot::BodeCurve {
            label: "T = L/(1+L)",
            freq: &ws,
            mag_db: &tm,
            phase_deg: &tp,
        },
    ];
    emt_plot::bode(
        path,
        "IMC loop, sensitivity and complementary sensitivity",
        emt_plot::FreqUnit::RadPerSec,
        &curves,
    )
    .map_err(|e| format!("cannot draw {}: {e}", path.display()))
}
