//! The tank study's controllers as designed for a case (deviation variables: level in cm, valve signal
//! in mA): the PID with the source's gains, the IMC-PID by the Rivera rules, the MPC on model (b).
//! Design only: no plant, no closed loop.

use super::params::TankCase;
use super::plant::ss_model;
use crate::Error;
use emt_control::block::Block;
use emt_control::mpc::{Mpc, MpcConfig, ObserverWeights, SoftOutputBounds};
use emt_control::pid::{Pid, PidGains, PidOptions};
use emt_control::tuning::{imc_pid, ImcPidForm};
use emt_control::ControlError;
use serde::Serialize;

/// The designs actually used (reported beside the results).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Designs {
    /// PID proportional gain, mA/cm.
    pub pid_kp: f64,
    /// PID integral gain, mA/(cm s).
    pub pid_ki: f64,
    /// PID derivative gain, mA s/cm.
    pub pid_kd: f64,
    /// IMC-PID controller gain Kc, mA/cm.
    pub imc_kc: f64,
    /// IMC-PID integral time tau_I, s.
    pub imc_ti_s: f64,
    /// IMC-PID derivative time tau_D, s.
    pub imc_td_s: f64,
    /// The IMC filter time constant lambda that produced the IMC-PID gains, s.
    pub imc_lambda_s: f64,
    /// MPC lower valve bound in model units, mA (deviation from the operating point).
    pub mpc_u_min: f64,
    /// MPC upper valve bound in model units, mA (deviation from the operating point).
    pub mpc_u_max: f64,
}

/// One of the study's controllers (deviation variables).
pub(super) enum Controller {
    /// The PID or the IMC-PID.
    Pid(Pid),
    /// The MPC.
    Mpc(Box<Mpc>),
}

impl Controller {
    /// One sample: the valve signal (mA deviation) for the level deviation `y_dev` and set point
    /// `r_dev` (cm).
    pub(super) fn update(&mut self, y_dev: f64, r_dev: f64) -> Result<f64, ControlError> {
        match self {
            Controller::Pid(p) => Ok(p.step(r_dev - y_dev)),
            Controller::Mpc(m) => Ok(m.step(&[y_dev], &[r_dev])?[0]),
        }
    }
}

/// The controllers of a run: (name, controller, sample time in s).
pub(super) type ControllerSet = Vec<(&'static str, Controller, f64)>;

/// The PID, IMC-PID and MPC as built for a case.
pub(super) fn build_controllers(case: &TankCase) -> Result<(ControllerSet, Designs), Error> {
    let sc = &case.scenario;
    let per = sc.percent_per_unit;
    let phys = (
        (sc.valve_min_percent - sc.valve_percent) / per,
        (sc.valve_max_percent - sc.valve_percent) / per,
    );
    let pid_err = |controller, source| Error::TankControl { controller, source };
    // PID with the source's gains.
    let ps = &case.pid;
    let td = if ps.kp != 0.0 { ps.kd / ps.kp } else { 0.0 };
    let pid = Pid::new(
        PidGains::Parallel {
            kp: ps.kp,
            ki: ps.ki,
            kd: ps.kd,
        },
        PidOptions {
            tf: ps.filter_fraction * td,
            u_min: phys.0,
            u_max: phys.1,
            i0: 0.0,
        },
        ps.ts_s,
    )
    .map_err(|e| pid_err("pid", e))?;
    // IMC-PID by the Rivera rules on the FOPDT model.
    let f = &case.fopdt;
    let t = imc_pid(
        f.k,
        f.tau_s,
        f.theta_s,
        case.imc_pid.lambda_s,
        ImcPidForm::Pid,
    )
    .map_err(|e| pid_err("imc_pid", e))?;
    let imc = Pid::new(
        PidGains::Ideal {
            kc: t.kc,
            ti: t.ti,
            td: t.td,
        },
        PidOptions {
            tf: case.imc_pid.filter_fraction * t.td,
            u_min: phys.0,
            u_max: phys.1,
            i0: 0.0,
        },
        case.imc_pid.ts_s,
    )
    .map_err(|e| pid_err("imc_pid", e))?;
    // MPC on model (b).
    let ms = &case.mpc;
    let model = ss_model(&case.state_space, ms.ts_s)
        .map_err(|source| Error::TankMpc { time: 0.0, source })?;
    let mut cfg = MpcConfig::siso(ms.prediction_horizon, ms.control_horizon, ms.move_weight);
    let bounds = (
        (ms.valve_min_percent - sc.valve_percent) / per,
        (ms.valve_max_percent - sc.valve_percent) / per,
    );
    cfg.u_min = vec![bounds.0];
    cfg.u_max = vec![bounds.1];
    if ms.valve_rate_percent > 0.0 {
        cfg.du_min = vec![-ms.valve_rate_percent / per];
        cfg.du_max = vec![ms.valve_rate_percent / per];
    }
    if ms.level_soft_max_cm > 0.0 {
        cfg.soft_output = Some(SoftOutputBounds {
            y_min: vec![f64::NEG_INFINITY],
            y_max: vec![ms.level_soft_max_cm - sc.level_cm],
            weight: ms.soft_weight,
        });
    }
    cfg.observer = ObserverWeights {
        process: ms.observer_process,
        disturbance: ms.observer_disturbance,
        measurement: ms.observer_measurement,
    };
    let mpc = Mpc::new(model, cfg).map_err(|source| Error::TankMpc { time: 0.0, source })?;
    let designs = Designs {
        pid_kp: ps.kp,
        pid_ki: ps.ki,
        pid_kd: ps.kd,
        imc_kc: t.kc,
        imc_ti_s: t.ti,
        imc_td_s: t.td,
        imc_lambda_s: case.imc_pid.lambda_s,
        mpc_u_min: bounds.0,
        mpc_u_max: bounds.1,
    };
    Ok((
        vec![
            ("pid", Controller::Pid(pid), ps.ts_s),
            ("imc_pid", Controller::Pid(imc), case.imc_pid.ts_s),
            ("mpc", Controller::Mpc(Box::new(mpc)), ms.ts_s),
        ],
        designs,
    ))
}

#[cfg(test)]
mod tests {
    use super::super::params::{default_case as case, PlantKind};
    use super::*;

    #[test]
    fn imc_pid_lambda_32_s_gives_the_source_gains() {
        let (_, d) = build_controllers(&case(PlantKind::Fopdt)).unwrap();
        let (kc, ti, td) = (d.imc_kc, d.imc_ti_s, d.imc_td_s);
        assert!((kc - 0.9658).abs() < 5e-5, "Kc {kc}");
        // the source prints 2.26 min and 0.2839 min; the rules give 135 s = 2.25 min and 17.04 s
        assert!((ti / 60.0 - 2.26).abs() < 0.011, "tau_I {ti} s");
        assert!((td / 60.0 - 0.2839).abs() < 5e-4, "tau_D {td} s");
    }
}
