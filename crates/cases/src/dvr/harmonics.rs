//! Selective harmonic compensation (`controller.harmonics`): per phase, a resonant term at each chosen
//! harmonic order h on the load voltage's departure from its fundamental, added to the modulation
//! reference,
//!
//! `R_h(s) = k 2 w_c (s cos(phi_h) - h w0 sin(phi_h)) / (s^2 + 2 w_c s + (h w0)^2)`,
//!
//! whose response at `h w0` is `k e^{j phi_h}`: the lead `phi_h` cancels the phase of the LC-filter
//! plant (with the active damping's resistance) and of the one-sample delay there, so that the loop is
//! real and positive at each harmonic. Each term is discretised by Tustin prewarped at `h w0` with the
//! controller's sample time. The fundamental is removed from the error first: it is the load voltage's
//! dq components averaged over half a cycle (which cancels the even multiples of the fundamental in
//! dq: the 5th, 7th, 11th, 13th harmonics and a negative sequence), rotated back to abc.
//!
//! The design is checked before the run ([`design`]): the loop `Gp(s) sum_h R_h(s) e^{-s Td}` must
//! have a stable closed loop (poles of `1 + L` with a first-order Pade delay) and margins of at least
//! [`MIN_PHASE_MARGIN_DEG`] (in size: the loop crosses 0 dB on both sides of each resonance) and
//! [`MIN_GAIN_MARGIN`] (emt-control's loop analysis), else the case is refused with the numbers.

use super::design::LcPlant;
use super::params::ControllerSection;
use crate::Error;
use emt_control::analysis::{Margins, Response};
use emt_control::blocks::TfBlock;
use emt_control::signal::dq0_to_abc;
use emt_control::tf::{Discretisation, Tf};
use emt_control::{Block, ControlError};
use std::f64::consts::PI;

/// The smallest phase margin a design may have, degrees.
pub const MIN_PHASE_MARGIN_DEG: f64 = 30.0;
/// The smallest gain margin a design may have (ratio; 6 dB).
pub const MIN_GAIN_MARGIN: f64 = 2.0;
/// The highest harmonic frequency as a fraction of the sample rate.
pub const MAX_FRACTION_OF_FS: f64 = 0.1;
/// The compensation's output is clamped to this, pu of the nominal phase peak.
pub const LIMIT_PU: f64 = 0.3;

/// A checked design.
#[derive(Debug, Clone)]
pub struct HarmonicDesign {
    /// Harmonic orders.
    pub orders: Vec<u32>,
    /// The resonant terms `R_h(s)` (physical units, s in rad/s), one per order.
    pub terms: Vec<Tf>,
    /// The loop's margins (crossover frequencies in rad/s).
    pub margins: Margins,
    /// The delay assumed in the loop, s (one control sample).
    pub delay: f64,
    /// Fundamental, rad/s.
    pub w0: f64,
}

fn parallel(a: &Tf, b: &Tf) -> Tf {
    Tf {
        num: a.num.mul(&b.den).add(&b.num.mul(&a.den)),
        den: a.den.mul(&b.den),
    }
}

/// The resonant term at `wh` (rad/s) with lead `phi`, in frequency units of `scale` rad/s.
fn term(k: f64, wc: f64, wh: f64, phi: f64, scale: f64) -> Result<Tf, ControlError> {
    let (wc, wh) = (wc / scale, wh / scale);
    Tf::new(
        &[k * 2.0 * wc * phi.cos(), -k * 2.0 * wc * wh * phi.sin()],
        &[1.0, 2.0 * wc, wh * wh],
    )
}

/// Design and check the resonant terms of `c.harmonics` on `plant` (the LC filter with the active
/// damping's resistance) at fundamental `f0` (Hz) and sample period `ts` (s); `None` when the list is
/// empty.
pub fn design(
    name: &str,
    c: &ControllerSection,
    plant: &LcPlant,
    f0: f64,
    ts: f64,
) -> Result<Option<HarmonicDesign>, Error> {
    if c.harmonics.is_empty() {
        return Ok(None);
    }
    let shown = format!("{:?}", c.harmonics);
    let bad = |key: &'static str, value: String, reason: String| Error::DvrParam {
        case: name.into(),
        key,
        value,
        reason,
    };
    let w0 = 2.0 * PI * f0;
    let mut seen = Vec::new();
    for &h in &c.harmonics {
        if h < 2 {
            return Err(bad(
                "controller.harmonics",
                shown,
                format!("order {h}: each order must be 2 or more (the fundamental is the main loop's)"),
            ));
        }
        if h as f64 * f0 * ts > MAX_FRACTION_OF_FS {
            return Err(bad(
                "controller.harmonics",
                shown,
                format!(
                    "order {h} ({} Hz) is above {MAX_FRACTION_OF_FS} of the control sample rate ({} Hz)",
                    h as f64 * f0,
                    1.0 / ts
                ),
            ));
        }
        if seen.contains(&h) {
            return Err(bad(
                "controller.harmonics",
                shown,
                format!("order {h} is given twice"),
            ));
        }
        seen.push(h);
    }
    for (key, v) in [
        ("controller.harmonic_gain", c.harmonic_gain),
        ("controller.harmonic_wc", c.harmonic_wc),
    ] {
        if v.is_nan() || v <= 0.0 || v.is_infinite() {
            return Err(bad(key, v.to_string(), "must be positive and finite".into()));
        }
    }
    let delay = ts;
    let gp = |w: f64| plant.freq(w);
    // the analysis in units of w0 (well-scaled polynomials for the closed-loop poles)
    let lc = plant.l * plant.c * w0 * w0;
    let rc = plant.r * plant.c * w0;
    let plant_n = Tf::new(&[1.0], &[lc, rc, 1.0]).map_err(|e| ctl(name, e))?;
    let mut terms = Vec::new();
    let mut sum_n: Option<Tf> = None;
    for &h in &c.harmonics {
        let wh = h as f64 * w0;
        let phi = -gp(wh).arg() + wh * delay;
        terms.push(term(c.harmonic_gain, c.harmonic_wc, wh, phi, 1.0).map_err(|e| ctl(name, e))?);
        let t = term(c.harmonic_gain, c.harmonic_wc, wh, phi, w0).map_err(|e| ctl(name, e))?;
        sum_n = Some(match sum_n {
            None => t,
            Some(s) => parallel(&s, &t),
        });
    }
    let l0 = plant_n.series(&sum_n.expect("orders are not empty"));
    let tau = delay * w0;
    let loop_n = Response::Loop {
        l0: l0.clone(),
        delay: tau,
    };
    let mut margins = loop_n.margins().map_err(|e| ctl(name, e))?;
    margins.gain_crossover = margins.gain_crossover.map(|w| w * w0);
    margins.phase_crossover = margins.phase_crossover.map(|w| w * w0);
    // closed-loop poles with the delay as a first-order Pade approximant
    let pade = Tf::new(&[-tau / 2.0, 1.0], &[tau / 2.0, 1.0]).map_err(|e| ctl(name, e))?;
    let stable = l0
        .series(&pade)
        .feedback_unity()
        .is_stable(0.0)
        .map_err(|e| ctl(name, e))?;
    // the loop has several gain crossovers, below and above each resonance, where its phase is on
    // either side of -180 deg: the closed-loop poles decide stability, the margin's size the robustness
    let pm_ok = margins
        .phase_margin_deg
        .is_none_or(|p| p.abs() >= MIN_PHASE_MARGIN_DEG);
    let gm_ok = margins.gain_margin.is_none_or(|g| g >= MIN_GAIN_MARGIN);
    if !(stable && pm_ok && gm_ok) {
        return Err(Error::DvrHarmonicDesign {
            case: name.into(),
            orders: shown,
            reason: format!(
                "the loop with the resonant terms (gain {}, w_c {} rad/s) is {}: phase margin {} \
                 (at least {MIN_PHASE_MARGIN_DEG} deg), gain margin {} (at least {MIN_GAIN_MARGIN}); \
                 lower controller.harmonic_gain or drop the highest orders",
                c.harmonic_gain,
                c.harmonic_wc,
                if stable {
                    "stable with too small margins"
                } else {
                    "unstable"
                },
                margins
                    .phase_margin_deg
                    .map_or("none".into(), |p| format!("{p:.1} deg")),
                margins
                    .gain_margin
                    .map_or("infinite".into(), |g| format!("{g:.2}")),
            ),
        });
    }
    Ok(Some(HarmonicDesign {
        orders: c.harmonics.clone(),
        terms,
        margins,
        delay,
        w0,
    }))
}

fn ctl(name: &str, source: ControlError) -> Error {
    Error::DvrController {
        case: name.into(),
        source,
    }
}

/// The running compensation: per order and phase a discretised resonant term, and the half-cycle
/// average of the load's dq components.
pub struct HarmonicComp {
    terms: Vec<[TfBlock; 3]>,
    ring: Vec<[f64; 2]>,
    idx: usize,
    sum: [f64; 2],
}

impl HarmonicComp {
    /// Discretise a design at sample period `ts`.
    pub fn new(d: &HarmonicDesign, ts: f64) -> Result<Self, ControlError> {
        let terms = d
            .orders
            .iter()
            .zip(&d.terms)
            .map(|(&h, tf)| {
                let m = Discretisation::TustinPrewarp {
                    prewarp_rad_s: h as f64 * d.w0,
                };
                Ok([
                    TfBlock::new(tf, ts, m)?,
                    TfBlock::new(tf, ts, m)?,
                    TfBlock::new(tf, ts, m)?,
                ])
            })
            .collect::<Result<Vec<_>, ControlError>>()?;
        let n = ((PI / d.w0 / ts).round() as usize).max(1);
        Ok(HarmonicComp {
            terms,
            ring: vec![[0.0; 2]; n],
            idx: 0,
            sum: [0.0; 2],
        })
    }

    /// Every sample: the load's dq components (pu, frame angle `th`); returns the fundamental per
    /// phase (pu), the half-cycle average rotated back.
    pub fn fundamental(&mut self, ld: f64, lq: f64, th: f64) -> [f64; 3] {
        let old = self.ring[self.idx];
        self.ring[self.idx] = [ld, lq];
        self.idx = (self.idx + 1) % self.ring.len();
        self.sum[0] += ld - old[0];
        self.sum[1] += lq - old[1];
        let n = self.ring.len() as f64;
        dq0_to_abc(self.sum[0] / n, self.sum[1] / n, 0.0, th)
    }

    /// One sample while injecting: the errors (fundamental less load voltage, pu) to the correction
    /// added to each phase's injection (pu).
    pub fn step(&mut self, e: [f64; 3]) -> [f64; 3] {
        let mut u = [0.0; 3];
        for t in &mut self.terms {
            for k in 0..3 {
                u[k] += t[k].step(e[k]);
            }
        }
        u.map(|x| x.clamp(-LIMIT_PU, LIMIT_PU))
    }

    /// Clear the resonant terms (at the start of an injection).
    pub fn reset(&mut self) {
        for t in &mut self.terms {
            for b in t.iter_mut() {
                b.reset();
            }
        }
    }
}
