//! One-call controller designs with their nominal-loop analysis (what `emt design` prints):
//! IMC from a rational plant, IMC-PID and Cohen-Coon from a FOPDT model.

use crate::analysis::{Margins, Peak, Response, StepMetrics};
use crate::imc::{ImcDesign, PidEquivalent};
use crate::tf::Tf;
use crate::tuning::{cohen_coon, fopdt, imc_pid, CohenCoonForm, ImcPidForm, Tuning};
use crate::ControlError;

/// A design and its nominal closed-loop analysis.
#[derive(Debug, Clone)]
pub struct DesignReport {
    /// IMC controller `q(s)` (IMC only).
    pub q: Option<Tf>,
    /// Feedback controller `Gc(s)` (absent for IMC with dead time, where it is not rational).
    pub controller: Option<Tf>,
    /// PID parameters, where the controller is exactly an ideal PID (times a first-order filter).
    pub pid: Option<PidEquivalent>,
    /// The analysed loop.
    pub response: Response,
    /// Step metrics, or why they are undefined (unstable loop...).
    pub step: Result<StepMetrics, String>,
    /// Margins.
    pub margins: Margins,
    /// Peak sensitivity.
    pub ms: Peak,
    /// Peak complementary sensitivity.
    pub mt: Peak,
}

fn analyse(
    q: Option<Tf>,
    controller: Option<Tf>,
    pid: Option<PidEquivalent>,
    response: Response,
) -> Result<DesignReport, ControlError> {
    // A step response beyond its sample limit is not a property of the loop (unlike an unstable or
    // never-settling one): refuse the input rather than report the loop as not stable.
    let step = match response.step_metrics() {
        Ok((m, _, _)) => Ok(m),
        Err(e @ ControlError::Limit { .. }) => return Err(e),
        Err(e) => Err(e.to_string()),
    };
    let margins = response.margins()?;
    let ms = response.ms()?;
    let mt = response.mt()?;
    Ok(DesignReport {
        q,
        controller,
        pid,
        response,
        step,
        margins,
        ms,
        mt,
    })
}

/// IMC for `G(s) e^{-delay s}` with filter `1/(lambda s + 1)^order`.
pub fn design_imc(
    plant: &Tf,
    delay: f64,
    lambda: f64,
    order: Option<usize>,
) -> Result<(ImcDesign, DesignReport), ControlError> {
    let d = ImcDesign::new(plant, delay, lambda, order)?;
    let response = Response::Closed {
        t: d.closed_loop(),
        delay,
    };
    let r = analyse(Some(d.q.clone()), d.gc.clone(), d.pid, response)?;
    Ok((d, r))
}

fn tuning_report(t: Tuning, k: f64, tau: f64, theta: f64) -> Result<DesignReport, ControlError> {
    let c = t.controller_tf();
    let l0 = c.series(&fopdt(k, tau)?);
    let pid = PidEquivalent {
        kc: t.kc,
        ti: t.ti,
        td: t.td,
        tf: t.tf,
    };
    analyse(
        None,
        Some(c),
        Some(pid),
        Response::Loop { l0, delay: theta },
    )
}

/// IMC-PID for `K e^{-theta s}/(tau s + 1)`; the analysis uses the exact dead time.
pub fn design_imc_pid(
    k: f64,
    tau: f64,
    theta: f64,
    lambda: f64,
    form: ImcPidForm,
) -> Result<DesignReport, ControlError> {
    tuning_report(imc_pid(k, tau, theta, lambda, form)?, k, tau, theta)
}

/// Cohen-Coon for `K e^{-theta s}/(tau s + 1)`; the analysis uses the exact dead time.
pub fn design_cohen_coon(
    k: f64,
    tau: f64,
    theta: f64,
    form: CohenCoonForm,
) -> Result<DesignReport, ControlError> {
    tuning_report(cohen_coon(k, tau, theta, form)?, k, tau, theta)
}
