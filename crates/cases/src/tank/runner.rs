//! The tank study's closed-loop runs: each controller on the selected plant from the steady state, a
//! set-point step at t = 0, the valve clamped to its travel, and the runs' metrics. Simulation loop
//! only: the plants, controllers and metrics are built and computed by the sibling modules.

use super::cfg_err;
use super::controllers::{build_controllers, Controller, Designs};
use super::metrics::{metrics, Metrics};
use super::params::{PlantKind, TankCase};
use super::plant::{build_plant, whole_steps};
use crate::Error;

/// One controller's closed-loop run.
#[derive(Debug, Clone)]
pub struct Run {
    /// `pid`, `imc_pid` or `mpc`.
    pub controller: &'static str,
    /// Level, cm, on the integration grid.
    pub level_cm: Vec<f64>,
    /// Valve position applied, %, on the integration grid.
    pub valve_percent: Vec<f64>,
    /// The metrics.
    pub metrics: Metrics,
    /// MPC only: largest active-set iteration count of a QP in the run (0 otherwise).
    pub qp_iterations_max: usize,
    /// MPC only: number of samples at which a valve bound was active.
    pub samples_at_bound: usize,
}

/// The whole study: the three runs on one plant.
#[derive(Debug, Clone)]
pub struct TankResult {
    /// The plant used.
    pub plant: PlantKind,
    /// Time grid, s.
    pub time: Vec<f64>,
    /// Set point, cm.
    pub setpoint_cm: f64,
    /// Initial (steady-state) level of the plant, cm.
    pub initial_level_cm: f64,
    /// PID, IMC-PID, MPC in this order.
    pub runs: Vec<Run>,
    /// The controller designs.
    pub designs: Designs,
}

/// Highest operating level and set point, cm (ten times the source's 70 cm tanks, far above any
/// meaningful level; beyond it the MPC's QP is badly scaled).
pub const MAX_LEVEL_CM: f64 = 1000.0;

fn check_scenario(case: &TankCase) -> Result<(), Error> {
    let sc = &case.scenario;
    if !(sc.dt_s.is_finite() && sc.dt_s > 0.0) {
        return Err(cfg_err("scenario.dt_s", "must be positive"));
    }
    if !(sc.t_end_s.is_finite() && sc.t_end_s > 20.0 * sc.dt_s) {
        return Err(cfg_err(
            "scenario.t_end_s",
            "must be finite and at least 20 integration steps",
        ));
    }
    if !(sc.percent_per_unit.is_finite() && sc.percent_per_unit > 0.0) {
        return Err(cfg_err("scenario.percent_per_unit", "must be positive"));
    }
    if !(sc.valve_min_percent < sc.valve_percent && sc.valve_percent < sc.valve_max_percent) {
        return Err(cfg_err(
            "scenario.valve_percent",
            "must lie strictly inside the valve travel",
        ));
    }
    let ms = &case.mpc;
    if !(ms.valve_min_percent < sc.valve_percent && sc.valve_percent < ms.valve_max_percent) {
        return Err(cfg_err(
            "mpc.valve_min_percent",
            "the MPC valve bounds must contain the operating point",
        ));
    }
    if ms.valve_min_percent < sc.valve_min_percent || ms.valve_max_percent > sc.valve_max_percent {
        return Err(cfg_err(
            "mpc.valve_max_percent",
            "the MPC valve bounds must lie within the physical travel",
        ));
    }
    for (key, v) in [
        ("scenario.level_cm", sc.level_cm),
        ("scenario.setpoint_cm", sc.setpoint_cm),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= MAX_LEVEL_CM) {
            return Err(cfg_err(
                key,
                format!("{v} cm: must be a level above 0 and at most {MAX_LEVEL_CM} cm"),
            ));
        }
    }
    let soft = ms.level_soft_max_cm;
    if (soft > 0.0 || !soft.is_finite())
        && !(ms.level_soft_max_cm.is_finite() && ms.level_soft_max_cm > sc.setpoint_cm)
    {
        return Err(cfg_err(
            "mpc.level_soft_max_cm",
            format!(
                "{} cm: must be 0 (none) or above scenario.setpoint_cm = {} cm",
                ms.level_soft_max_cm, sc.setpoint_cm
            ),
        ));
    }
    if (sc.setpoint_cm - sc.level_cm).abs() < 1e-9 {
        return Err(cfg_err(
            "scenario.setpoint_cm",
            "must differ from the operating level",
        ));
    }
    Ok(())
}

/// Run the study: each controller on the selected plant from the steady state, set-point step at t = 0.
pub fn run(case: &TankCase) -> Result<TankResult, Error> {
    check_scenario(case)?;
    let sc = &case.scenario;
    let dt = sc.dt_s;
    let n_steps = whole_steps("scenario.t_end_s", sc.t_end_s, dt)?;
    let (controllers, designs) = build_controllers(case)?;
    let time: Vec<f64> = (0..=n_steps).map(|i| i as f64 * dt).collect();
    let mut runs = Vec::new();
    let mut initial_level = sc.level_cm;
    for (name, mut ctl, ts) in controllers {
        let key = match name {
            "pid" => "pid.ts_s",
            "imc_pid" => "imc_pid.ts_s",
            _ => "mpc.ts_s",
        };
        let n_sub = whole_steps(key, ts, dt)?;
        if n_sub == 0 {
            return Err(cfg_err(key, "must be positive"));
        }
        let (mut plant, level0) = build_plant(case)?;
        initial_level = level0;
        let r_dev = sc.setpoint_cm - sc.level_cm;
        let mut level = Vec::with_capacity(n_steps + 1);
        let mut valve = Vec::with_capacity(n_steps + 1);
        let mut v = sc.valve_percent;
        let (mut qp_max, mut at_bound) = (0usize, 0usize);
        for (i, &t) in time.iter().enumerate() {
            let y = plant.level();
            if !y.is_finite() || y < 0.5 {
                return Err(Error::TankDiverged {
                    controller: name,
                    plant: case.plant.name(),
                    time: t,
                    message: format!("level {y} cm left the tank"),
                });
            }
            if i % n_sub == 0 {
                let u = ctl
                    .update(y - sc.level_cm, r_dev)
                    .map_err(|source| Error::TankMpc { time: t, source })?;
                v = (sc.valve_percent + sc.percent_per_unit * u)
                    .clamp(sc.valve_min_percent, sc.valve_max_percent);
                if let Controller::Mpc(m) = &ctl {
                    qp_max = qp_max.max(m.last_qp_info().iterations);
                    let ms = &case.mpc;
                    if (v - ms.valve_min_percent).abs() < 1e-9
                        || (v - ms.valve_max_percent).abs() < 1e-9
                    {
                        at_bound += 1;
                    }
                }
            }
            level.push(y);
            valve.push(v);
            if i < n_steps {
                plant.step(v, dt);
            }
        }
        let metrics = metrics(&time, &level, &valve, sc.setpoint_cm, level0)?;
        runs.push(Run {
            controller: name,
            level_cm: level,
            valve_percent: valve,
            metrics,
            qp_iterations_max: qp_max,
            samples_at_bound: at_bound,
        });
    }
    Ok(TankResult {
        plant: case.plant,
        time,
        setpoint_cm: sc.setpoint_cm,
        initial_level_cm: initial_level,
        runs,
        designs,
    })
}

#[cfg(test)]
mod tests {
    use super::super::params::default_case as case;
    use super::*;

    #[test]
    fn mpc_never_violates_the_valve_bounds_on_any_plant() {
        for plant in [
            PlantKind::Fopdt,
            PlantKind::StateSpace,
            PlantKind::Nonlinear,
        ] {
            let r = run(&case(plant)).unwrap();
            let mpc = &r.runs[2];
            assert_eq!(mpc.controller, "mpc");
            for (k, v) in mpc.valve_percent.iter().enumerate() {
                assert!(
                    (25.0 - 1e-9..=75.0 + 1e-9).contains(v),
                    "{plant:?}: valve {v} % at sample {k}"
                );
            }
            assert!(
                mpc.samples_at_bound > 0,
                "{plant:?}: the valve constraint should be active at some sample"
            );
            // offset-free: integral action in all three controllers
            for run in &r.runs {
                assert!(
                    run.metrics.offset.abs() < 0.05,
                    "{plant:?} {}: offset {}",
                    run.controller,
                    run.metrics.offset
                );
            }
        }
    }
}
