//! The files of a tank case run in `DIR/<case>/`: `summary.json`, `traces.csv`, `levels.png` and
//! `valves.png`.

use crate::{create_dir, write_err, write_text, Error};
use emt_cases::case::CaseFile;
use emt_cases::tank::{TankCase, TankResult, SOURCE_TABLE};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::Path;

/// The controllers' labels, in run order.
pub const LABELS: [&str; 3] = ["PID", "IMC-PID", "MPC"];

fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, |x| json!(x))
}

/// The summary object written to `summary.json`.
pub fn summary(case: &CaseFile, c: &TankCase, r: &TankResult) -> Value {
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

/// Downsample the integration grid to one point per second (plots and CSV).
fn every(r: &TankResult) -> usize {
    let dt = if r.time.len() > 1 {
        r.time[1] - r.time[0]
    } else {
        1.0
    };
    ((1.0 / dt).round() as usize).max(1)
}

/// `traces.csv`: the levels and valve positions at 1 s.
pub fn write_csv(path: &Path, r: &TankResult) -> Result<(), Error> {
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
    write_text(path, &s)
}

/// `levels.png` and `valves.png`.
pub fn write_plots(dir: &Path, c: &TankCase, r: &TankResult) -> Result<(), Error> {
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
    waveforms(&p, &fig).map_err(|e| write_err(&p, e))?;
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
    waveforms(&p, &fig).map_err(|e| write_err(&p, e))
}

/// Write `summary.json`, `traces.csv` and the figures of a run into `dir`.
pub fn write_results(
    dir: &Path,
    case: &CaseFile,
    c: &TankCase,
    r: &TankResult,
) -> Result<(), Error> {
    create_dir(dir)?;
    let json = serde_json::to_string_pretty(&summary(case, c, r))?;
    write_text(&dir.join("summary.json"), &(json + "\n"))?;
    write_csv(&dir.join("traces.csv"), r)?;
    write_plots(dir, c, r)
}
