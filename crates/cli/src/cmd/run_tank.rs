//! `emt run` for `study = "tank"` cases: runs PID, IMC-PID and MPC on the conical-tank plant, prints
//! the source's Table 4.1 layout with our figures beside the source's, and writes `DIR/<case>/`
//! `summary.json`, `traces.csv`, `levels.png` and `valves.png`.

use super::run::Args;
use crate::exit::{CmdResult, Exit};
use emt_cases::case::CaseFile;
use emt_cases::tank::{self, TankCase, TankResult, SOURCE_TABLE};
use emt_cases::Error;
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;

/// Map a tank-study error to an exit code: bad input 2, failed simulation 1.
fn exit_of(e: Error) -> Exit {
    match e {
        Error::TankDiverged { .. } => Exit::failed(e),
        Error::TankMpc { time, .. } if time > 0.0 => Exit::failed(e),
        _ => Exit::bad_input(e),
    }
}

const LABELS: [&str; 3] = ["PID", "IMC-PID", "MPC"];

fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, |x| json!(x))
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "n/a".to_string(), |x| format!("{x:.0}"))
}

/// The summary object written to `summary.json`.
fn summary(case: &CaseFile, c: &TankCase, r: &TankResult) -> Value {
    let mut controllers = serde_json::Map::new();
    let mut details = serde_json::Map::new();
    for run in &r.runs {
        let m = &run.metrics;
        controllers.insert(
            run.controller.to_string(),
            json!({
                "steady_state": m.steady_state,
                "offset": m.offset,
                "rise_time_s": opt(m.rise_time_s),
                "settling_time_s": opt(m.settling_time_s),
                "iae": m.iae,
                "ise": m.ise,
                "itae": m.itae,
                "u_min": m.u_min,
                "u_max": m.u_max,
            }),
        );
        details.insert(
            run.controller.to_string(),
            json!({ "peak_cm": m.peak_cm, "qp_iterations_max": run.qp_iterations_max, "samples_at_valve_bound": run.samples_at_bound }),
        );
    }
    let d = &r.designs;
    json!({
        "study": "tank",
        "case": case.name,
        "plant": r.plant.name(),
        "setpoint_cm": r.setpoint_cm,
        "initial_level_cm": r.initial_level_cm,
        "t_end_s": c.scenario.t_end_s,
        "units": {
            "steady_state": "cm", "offset": "cm (set point - steady state)", "rise_time_s": "s (10-90 %)",
            "settling_time_s": "s (2 % band)", "iae": "cm s", "ise": "cm^2 s", "itae": "cm s^2", "u_min": "% valve", "u_max": "% valve"
        },
        "controllers": controllers,
        "details": details,
        "designs": {
            "pid": { "kp": d.pid_kp, "ki": d.pid_ki, "kd": d.pid_kd, "ts_s": c.pid.ts_s },
            "imc_pid": { "kc": d.imc_kc, "tau_i_s": d.imc_ti_s, "tau_d_s": d.imc_td_s, "lambda_s": d.imc_lambda_s, "ts_s": c.imc_pid.ts_s },
            "mpc": {
                "ts_s": c.mpc.ts_s, "prediction_horizon": c.mpc.prediction_horizon, "control_horizon": c.mpc.control_horizon,
                "move_weight": c.mpc.move_weight, "valve_min_percent": c.mpc.valve_min_percent, "valve_max_percent": c.mpc.valve_max_percent,
                "u_bounds_model_units": [d.mpc_u_min, d.mpc_u_max]
            }
        },
        "source_table_4_1": SOURCE_TABLE,
    })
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

fn io_err(path: &Path, e: impl std::fmt::Display) -> Exit {
    Exit::failed(format!("{}: {e}", path.display()))
}

/// Downsample the integration grid to one point per second (plots and CSV).
fn every(r: &TankResult) -> usize {
    let dt = if r.time.len() > 1 {
        r.time[1] - r.time[0]
    } else {
        1.0
    };
    ((1.0 / dt).round() as usize).max(1)
}

fn write_csv(path: &Path, r: &TankResult) -> Result<(), Exit> {
    let mut s = String::from(
        "# conical-tank study: levels (cm) and valve positions (%) at 1 s, written by `emt run`\n",
    );
    s.push_str("t_s,setpoint_cm,level_pid_cm,level_imc_pid_cm,level_mpc_cm,valve_pid_percent,valve_imc_pid_percent,valve_mpc_percent\n");
    let step = every(r);
    for i in (0..r.time.len()).step_by(step) {
        let _ = write!(s, "{},{}", r.time[i], r.setpoint_cm);
        for run in &r.runs {
            let _ = write!(s, ",{}", run.level_cm[i]);
        }
        for run in &r.runs {
            let _ = write!(s, ",{}", run.valve_percent[i]);
        }
        s.push('\n');
    }
    emt_analysis::atomic::write_atomic(path, s.as_bytes()).map_err(|e| io_err(path, e))
}

fn write_plots(dir: &Path, c: &TankCase, r: &TankResult) -> Result<(), Exit> {
    use emt_plot::{waveforms, Panel, Trace, WaveformFigure};
    let step = every(r);
    let pick = |v: &[f64]| -> Vec<f64> { v.iter().step_by(step).copied().collect() };
    let time = pick(&r.time);
    let levels: Vec<Vec<f64>> = r.runs.iter().map(|run| pick(&run.level_cm)).collect();
    let valves: Vec<Vec<f64>> = r.runs.iter().map(|run| pick(&run.valve_percent)).collect();
    let sp = vec![r.setpoint_cm; time.len()];
    let lo = vec![c.mpc.valve_min_percent; time.len()];
    let hi = vec![c.mpc.valve_max_percent; time.len()];
    let mut lt: Vec<Trace> = (0..3)
        .map(|i| Trace {
            label: LABELS[i],
            values: &levels[i],
        })
        .collect();
    lt.push(Trace {
        label: "set point",
        values: &sp,
    });
    let fig = WaveformFigure {
        title: format!(
            "Tank level, set point {} cm (plant: {})",
            r.setpoint_cm,
            r.plant.name()
        ),
        time: &time,
        panels: vec![Panel {
            y_label: "level (cm)".into(),
            traces: lt,
        }],
        size: (1000, 600),
    };
    let p = dir.join("levels.png");
    waveforms(&p, &fig).map_err(|e| io_err(&p, e))?;
    let mut vt: Vec<Trace> = (0..3)
        .map(|i| Trace {
            label: LABELS[i],
            values: &valves[i],
        })
        .collect();
    vt.push(Trace {
        label: "MPC bounds",
        values: &lo,
    });
    vt.push(Trace {
        label: "",
        values: &hi,
    });
    let fig = WaveformFigure {
        title: format!("Valve stem lift (plant: {})", r.plant.name()),
        time: &time,
        panels: vec![Panel {
            y_label: "valve (%)".into(),
            traces: vt,
        }],
        size: (1000, 600),
    };
    let p = dir.join("valves.png");
    waveforms(&p, &fig).map_err(|e| io_err(&p, e))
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
    std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
    let json = serde_json::to_string_pretty(&summary(case, &c, &r)).map_err(Exit::failed)?;
    let p = dir.join("summary.json");
    emt_analysis::atomic::write_atomic(&p, (json + "\n").as_bytes()).map_err(|e| io_err(&p, e))?;
    write_csv(&dir.join("traces.csv"), &r)?;
    write_plots(&dir, &c, &r)?;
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
