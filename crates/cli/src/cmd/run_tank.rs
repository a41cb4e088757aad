//! `emt run` for `study = "tank"` cases: runs PID, IMC-PID and MPC on the conical-tank plant, prints
//! the source's Table 4.1 layout with our figures beside the source's, and writes `DIR/<case>/`
//! `summary.json`, `traces.csv`, `levels.png` and `valves.png`.

use super::run::Args;
use crate::exit::{CmdResult, Exit};
use emt_cases::case::CaseFile;
use emt_cases::tank::{self, TankCase, TankResult, SOURCE_TABLE};
use emt_cases::Error;
use emt_report::tank::LABELS;
use std::fmt::Write as _;
use std::process::ExitCode;

/// Map a tank-study error to an exit code: bad input 2, failed simulation 1.
fn exit_of(e: Error) -> Exit {
    match e {
        Error::TankDiverged { .. } => Exit::failed(e),
        Error::TankMpc { time, .. } if time > 0.0 => Exit::failed(e),
        _ => Exit::bad_input(e),
    }
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "n/a".to_string(), |x| format!("{x:.0}"))
}

/// Table 4.1's layout; each cell is `ours (source)`.
fn table(r: &TankResult) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table 4.1 layout, plant `{}`: ours (source). Our IAE/ISE/ITAE are in cm s, cm^2 s, cm s^2; the source's scaling is unstated.",
        r.plant.name()
    );
    let _ = writeln!(
        s,
        "{:<8} | {:>9} | {:>14} | {:>13} | {:>11} | {:>13} | {:>15} | {:>17} | {:>20} | {:>11}",
        "",
        "Set point",
        "Steady state",
        "Offset",
        "Rise time",
        "Settling time",
        "IAE",
        "ISE",
        "ITAE",
        "Valve"
    );
    let _ = writeln!(
        s,
        "{:<8} | {:>9} | {:>14} | {:>13} | {:>11} | {:>13} | {:>15} | {:>17} | {:>20} | {:>11}",
        "", "(cm)", "(cm)", "(cm)", "(s)", "(s)", "", "", "", "(%)"
    );
    for (i, run) in r.runs.iter().enumerate() {
        let m = &run.metrics;
        let src = &SOURCE_TABLE[i];
        let _ = writeln!(
            s,
            "{:<8} | {:>9} | {:>14} | {:>13} | {:>11} | {:>13} | {:>15} | {:>17} | {:>20} | {:>11}",
            LABELS[i],
            format!("{:.0} ({:.0})", r.setpoint_cm, src.setpoint),
            format!("{:.2} ({})", m.steady_state, src.steady_state),
            format!("{:.2} ({})", m.offset, src.offset),
            format!("{} ({})", fmt_opt(m.rise_time_s), src.rise_time_s),
            format!("{} ({})", fmt_opt(m.settling_time_s), src.settling_time_s),
            format!("{:.1} ({})", m.iae, src.iae),
            format!("{:.1} ({})", m.ise, src.ise),
            format!("{:.4e} ({})", m.itae, src.itae),
            format!("{:.1}..{:.1}", m.u_min, m.u_max),
        );
    }
    s
}

/// Run a `study = "tank"` case.
pub fn run(case: &CaseFile, args: &Args) -> CmdResult {
    let c = TankCase::from_case(case).map_err(exit_of)?;
    crate::exit::check_steps(
        &format!("{} (scenario.t_end_s, scenario.dt_s)", case.path.display()),
        c.scenario.t_end_s,
        c.scenario.dt_s,
        args.max_steps,
    )?;
    let r = tank::run(&c).map_err(exit_of)?;
    let dir = args.out.join(&case.name);
    emt_report::tank::write_results(&dir, case, &c, &r).map_err(Exit::failed)?;
    print!("{}", table(&r));
    if args.stats {
        for run in &r.runs {
            println!(
                "{}: peak {:.3} cm, valve at an MPC bound in {} samples, QP iterations max {}",
                run.controller, run.metrics.peak_cm, run.samples_at_bound, run.qp_iterations_max
            );
        }
    }
    println!("wrote {}", dir.display());
    Ok(ExitCode::SUCCESS)
}
