//! `design_imc`, `design_imc_pid`, `design_cohen_coon`: the designs of `emt design imc|imc-pid|
//! cohen-coon` (`emt_control::design`) with the figures of `emt design --json`
//! (`emt_control::design_summary::DesignSummary`), returned as that JSON text.

use crate::errors::bad_arg;
use emt_control::design as lib;
use emt_control::design_summary::DesignSummary;
use emt_control::tuning::{CohenCoonForm, ImcPidForm};
use emt_control::{ControlError, Tf};
use pyo3::prelude::*;

fn json(s: &DesignSummary) -> PyResult<String> {
    serde_json::to_string(s).map_err(|e| bad_arg(e.to_string()))
}

fn control(what: &str, e: ControlError) -> PyErr {
    bad_arg(format!("{what}: {e}"))
}

/// IMC for `G(s) e^(-delay s)`, `G = num/den` (descending powers of s).
#[pyfunction]
#[pyo3(signature = (plant_num, plant_den, delay, lambda_, order))]
pub fn design_imc(
    py: Python<'_>,
    plant_num: Vec<f64>,
    plant_den: Vec<f64>,
    delay: f64,
    lambda_: f64,
    order: Option<usize>,
) -> PyResult<String> {
    for (name, c) in [("plant_num", &plant_num), ("plant_den", &plant_den)] {
        if c.is_empty() {
            return Err(bad_arg(format!("{name}: no coefficients given")));
        }
        if let Some(x) = c.iter().find(|x| !x.is_finite()) {
            return Err(bad_arg(format!("{name}: `{x}` is not a finite number")));
        }
    }
    let plant = Tf::new(&plant_num, &plant_den).map_err(|e| control("plant_den", e))?;
    let s = py.detach(|| {
        lib::design_imc(&plant, delay, lambda_, order).map(|(d, r)| DesignSummary::of(&r, Some(&d)))
    });
    json(&s.map_err(|e| control("order/delay/plant_den", e))?)
}

/// IMC-PID for `k e^(-theta s)/(tau s + 1)`; `form`: "pi", "pid" or "pid-filter".
#[pyfunction]
#[pyo3(signature = (k, tau, theta, lambda_, form))]
pub fn design_imc_pid(
    py: Python<'_>,
    k: f64,
    tau: f64,
    theta: f64,
    lambda_: f64,
    form: &str,
) -> PyResult<String> {
    let form = match form {
        "pi" => ImcPidForm::Pi,
        "pid" => ImcPidForm::Pid,
        "pid-filter" => ImcPidForm::PidFilter,
        f => {
            return Err(bad_arg(format!(
                "form={f:?}: expected \"pi\", \"pid\" or \"pid-filter\""
            )))
        }
    };
    let s = py.detach(|| {
        lib::design_imc_pid(k, tau, theta, lambda_, form).map(|r| DesignSummary::of(&r, None))
    });
    json(&s.map_err(fopdt_bad)?)
}

/// Cohen-Coon for `k e^(-theta s)/(tau s + 1)`; `form`: "pi" or "pid".
#[pyfunction]
#[pyo3(signature = (k, tau, theta, form))]
pub fn design_cohen_coon(
    py: Python<'_>,
    k: f64,
    tau: f64,
    theta: f64,
    form: &str,
) -> PyResult<String> {
    let form = match form {
        "pi" => CohenCoonForm::Pi,
        "pid" => CohenCoonForm::Pid,
        f => return Err(bad_arg(format!("form={f:?}: expected \"pi\" or \"pid\""))),
    };
    let s = py.detach(|| {
        lib::design_cohen_coon(k, tau, theta, form).map(|r| DesignSummary::of(&r, None))
    });
    json(&s.map_err(fopdt_bad)?)
}

/// As `emt design`: a grid refused as too large names tau/theta.
fn fopdt_bad(e: ControlError) -> PyErr {
    match e {
        ControlError::Numerical { .. } | ControlError::Limit { .. } => control("tau/theta", e),
        e => bad_arg(e.to_string()),
    }
}
