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
                format!(
                    "order {h}: each order must be 2 or more (the fundamental is the main loop's)"
                ),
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
            return Err(bad(
                key,
                v.to_string(),
                "must be positive and finite".into(),
            ));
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
    /// Samples since the start of the injection ([`Self::reset`]): the error is faded in over the
    /// second averaging window after it (see [`Self::step`]).
    since: usize,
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
            since: 0,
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
    ///
    /// The errors are faded in: zero over the first averaging window (half a cycle) after the start
    /// of the injection, while the fundamental estimate still holds the voltage before it and the
    /// start transient, then weighted linearly from 0 to 1 over the second. Without this the terms take
    /// the estimate's error at the start as a disturbance to cancel, and undo it as the transient
    /// leaves the window (measured: a 1.13 pu swell 10 ms after the start, case 3, which set the
    /// response time to 10.5 ms).
    pub fn step(&mut self, e: [f64; 3]) -> [f64; 3] {
        let n = self.ring.len();
        let w = (self.since.saturating_sub(n) as f64 / n as f64).min(1.0);
        self.since = self.since.saturating_add(1);
        let e = e.map(|x| w * x);
        let mut u = [0.0; 3];
        for t in &mut self.terms {
            for k in 0..3 {
                u[k] += t[k].step(e[k]);
            }
        }
        u.map(|x| x.clamp(-LIMIT_PU, LIMIT_PU))
    }

    /// [`Self::step`] on the errors `fund - vl` (pu), its output added to `corr` (pu).
    pub fn correct(&mut self, fund: [f64; 3], vl: &[f64; 3], corr: &mut [f64; 3]) {
        let u = self.step([fund[0] - vl[0], fund[1] - vl[1], fund[2] - vl[2]]);
        for k in 0..3 {
            corr[k] += u[k];
        }
    }

    /// Clear the resonant terms (at the start of an injection) and start the fade-in of the errors.
    pub fn reset(&mut self) {
        self.since = 0;
        for t in &mut self.terms {
            for b in t.iter_mut() {
                b.reset();
            }
        }
    }
}

impl emt_control::state::Stateful for HarmonicComp {
    fn save_state(&self, out: &mut Vec<f64>) {
        for t in &self.terms {
            for b in t {
                b.save_state(out);
            }
        }
        out.extend(self.ring.iter().flatten());
        out.extend([self.idx as f64, self.since as f64]);
        out.extend(self.sum);
    }

    fn load_state(
        &mut self,
        r: &mut emt_control::state::StateReader<'_>,
    ) -> Result<(), emt_control::state::StateError> {
        for t in &mut self.terms {
            for b in t.iter_mut() {
                b.load_state(r)?;
            }
        }
        for x in self.ring.iter_mut() {
            r.fill(x)?;
        }
        self.idx = r.count(self.ring.len() - 1)?;
        self.since = r.count(usize::MAX >> 12)?;
        r.fill(&mut self.sum)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use emt_control::signal::abc_to_dq0;

    const PLANT: LcPlant = LcPlant {
        l: 3e-3,
        r: 12.0,
        c: 20e-6,
    };

    fn section(orders: &[u32]) -> ControllerSection {
        ControllerSection {
            harmonics: orders.to_vec(),
            ..ControllerSection::default()
        }
    }

    /// Closed loop of the discretised terms around the discretised LC plant with a balanced
    /// fundamental and a 5th and 7th harmonic added at the output: returns the largest harmonic
    /// amplitude (pu) over the last cycle of phase a's output before and after `t_on` s of compensation.
    fn closed_loop(orders: &[u32], t_on: f64) -> (f64, f64) {
        let ts = 1e-5;
        let w0 = 2.0 * PI * 50.0;
        let d = design("t", &section(orders), &PLANT, 50.0, ts)
            .unwrap()
            .unwrap();
        let mut comp = HarmonicComp::new(&d, ts).unwrap();
        let gp = Tf::new(&[1.0], &[PLANT.l * PLANT.c, PLANT.r * PLANT.c, 1.0]).unwrap();
        let mut plant: Vec<TfBlock> = (0..3)
            .map(|_| TfBlock::new(&gp, ts, Discretisation::Tustin).unwrap())
            .collect();
        let n_cycle = (0.02 / ts).round() as usize;
        let n = ((0.1 + t_on) / ts) as usize;
        let mut u = [0.0; 3];
        let mut last = vec![0.0; n];
        for j in 0..n {
            let t = j as f64 * ts;
            let mut y = [0.0; 3];
            for k in 0..3 {
                let ph = -(k as f64) * 2.0 * PI / 3.0;
                let dist = (w0 * t + ph).sin()
                    + 0.03 * (5.0 * (w0 * t + ph)).sin()
                    + 0.02 * (7.0 * (w0 * t + ph)).sin();
                y[k] = plant[k].step(u[k]) + dist;
            }
            last[j] = y[0];
            // the sine-referenced fundamental at angle w0 t is the cosine-referenced frame at w0 t - pi/2
            let th = w0 * t - PI / 2.0;
            let [ld, lq, _] = abc_to_dq0(y[0], y[1], y[2], th);
            let f = comp.fundamental(ld, lq, th);
            u = if t >= 0.1 {
                comp.step([f[0] - y[0], f[1] - y[1], f[2] - y[2]])
            } else {
                [0.0; 3]
            };
        }
        let amp = |from: usize| {
            let x = &last[from..from + n_cycle];
            [5.0, 7.0]
                .iter()
                .map(|&h| {
                    let (mut s, mut c) = (0.0, 0.0);
                    for (i, v) in x.iter().enumerate() {
                        let a = h * w0 * (from + i) as f64 * ts;
                        s += v * a.sin();
                        c += v * a.cos();
                    }
                    2.0 * s.hypot(c) / n_cycle as f64
                })
                .fold(0.0, f64::max)
        };
        (
            amp(0.1f64.div_euclid(ts) as usize - n_cycle),
            amp(n - n_cycle),
        )
    }

    #[test]
    fn resonant_terms_remove_the_harmonics_in_closed_loop() {
        let (before, after) = closed_loop(&[5, 7, 11, 13], 0.1);
        assert!((before - 0.03).abs() < 1e-3, "{before}");
        // the continuous analysis: the 5th (the larger disturbance) is reduced by |1 / (1 + L)| at 5 w0
        // (about 1 / (1 + k |Gp|) = 0.1 with the default gain); the discretised loop after 0.1 s (about
        // 7 time constants of the resonators' envelope) must agree within 30 %
        let w5 = 5.0 * 2.0 * PI * 50.0;
        let d = design("t", &section(&[5, 7, 11, 13]), &PLANT, 50.0, 1e-5)
            .unwrap()
            .unwrap();
        let l: nalgebra::Complex<f64> = d
            .terms
            .iter()
            .map(|t| t.freq(w5))
            .sum::<nalgebra::Complex<f64>>()
            * PLANT.freq(w5)
            * nalgebra::Complex::from_polar(1.0, -w5 * d.delay);
        let s5 = (1.0 / (1.0 + l)).norm();
        assert!(s5 < 0.15, "{s5}");
        let ratio = after / before;
        assert!(
            (ratio / s5 - 1.0).abs() < 0.3,
            "simulated {ratio}, analysis {s5}"
        );
    }

    #[test]
    fn the_error_is_faded_in_after_a_start() {
        let d = design("t", &section(&[5, 7]), &PLANT, 50.0, 1e-5)
            .unwrap()
            .unwrap();
        let mut comp = HarmonicComp::new(&d, 1e-5).unwrap();
        let n = comp.ring.len();
        assert_eq!(n, 1000); // half a cycle at 50 Hz in 10 us samples
        let e = [0.1, -0.05, -0.05];
        for _ in 0..2 {
            // the first window (and the first sample of the second, weight 0): no output at all
            for _ in 0..=n {
                assert_eq!(comp.step(e), [0.0; 3]);
            }
            let mut last = [0.0; 3];
            for _ in 0..n {
                last = comp.step(e);
            }
            assert!(last[0].abs() > 1e-6, "{last:?}");
            comp.reset();
        }
    }

    #[test]
    fn the_design_is_checked() {
        let d = design("t", &section(&[5, 7, 11, 13]), &PLANT, 50.0, 1e-5)
            .unwrap()
            .unwrap();
        let gm = d.margins.gain_margin.unwrap();
        assert!(gm >= MIN_GAIN_MARGIN, "{:?}", d.margins);
        let mut c = section(&[5, 7, 11, 13]);
        c.harmonic_gain = 500.0;
        let e = design("t", &c, &PLANT, 50.0, 1e-5).unwrap_err().to_string();
        assert!(e.contains("gain margin"), "{e}");
        assert!(design("t", &section(&[1]), &PLANT, 50.0, 1e-5).is_err());
        assert!(design("t", &section(&[5, 5]), &PLANT, 50.0, 1e-5).is_err());
        assert!(design("t", &section(&[]), &PLANT, 50.0, 1e-5)
            .unwrap()
            .is_none());
    }
}
