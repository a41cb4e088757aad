//! Continuous-time linear analysis of unity-feedback loops: step response and its metrics
//! (10-90 % rise, 2 % settling, overshoot, peak time), Bode data, gain and phase margins with their
//! crossover frequencies, peak sensitivity Ms and complementary sensitivity Mt, and the error indices
//! IAE, ISE, ITAE. Dead time is exact: `e^{-jωθ}` in the frequency domain, a sample-exact delay line
//! in the time domain.

use crate::tf::Tf;
use crate::ControlError;
use nalgebra::{Complex, DVector};

/// What is analysed.
#[derive(Debug, Clone)]
pub enum Response {
    /// Unity negative feedback around `L(s) = l0(s) e^{-delay s}`.
    Loop {
        /// Rational part of the loop transfer function (proper).
        l0: Tf,
        /// Loop dead time (s).
        delay: f64,
    },
    /// A known closed loop `T(s) = t(s) e^{-delay s}` (e.g. nominal IMC); the loop is `L = T/(1 - T)`.
    Closed {
        /// Rational part of the complementary sensitivity (proper).
        t: Tf,
        /// Dead time (s).
        delay: f64,
    },
}

/// Step-response metrics (times in s). `None` where undefined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepMetrics {
    /// 10-90 % rise time (s).
    pub rise_time: Option<f64>,
    /// 2 % settling time (s).
    pub settling_time: Option<f64>,
    /// Overshoot above the final value (%), 0 for monotone responses.
    pub overshoot_percent: f64,
    /// Time of the peak (s); `None` when the response never exceeds its final value.
    pub peak_time: Option<f64>,
    /// Final value (the closed loop's DC gain).
    pub final_value: f64,
}

/// Gain and phase margins (python-control conventions: the gain margin closest to 0 dB among the
/// phase crossovers, the phase margin smallest in magnitude among the gain crossovers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margins {
    /// Gain margin as a ratio; `None` when there is no phase crossover (infinite).
    pub gain_margin: Option<f64>,
    /// Phase margin (deg); `None` when there is no gain crossover.
    pub phase_margin_deg: Option<f64>,
    /// Gain crossover frequency (rad/s), where |L| = 1.
    pub gain_crossover: Option<f64>,
    /// Phase crossover frequency (rad/s), where L is real and negative.
    pub phase_crossover: Option<f64>,
}

impl Margins {
    /// Gain margin in dB.
    pub fn gain_margin_db(&self) -> Option<f64> {
        self.gain_margin.map(|g| 20.0 * g.log10())
    }
}

/// A peak of a frequency-response magnitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Peak magnitude (ratio).
    pub value: f64,
    /// Frequency of the peak (rad/s).
    pub w: f64,
}

impl Peak {
    /// Peak in dB.
    pub fn db(&self) -> f64 {
        20.0 * self.value.log10()
    }
}

/// One Bode point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodePoint {
    /// Frequency (rad/s).
    pub w: f64,
    /// Magnitude (dB).
    pub mag_db: f64,
    /// Phase (deg, unwrapped along the frequency grid).
    pub phase_deg: f64,
}

/// Error indices of `e(t)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorIndices {
    /// ∫|e| dt.
    pub iae: f64,
    /// ∫e² dt.
    pub ise: f64,
    /// ∫t |e| dt.
    pub itae: f64,
}

/// IAE, ISE and ITAE of samples `e` at times `t` (trapezoidal rule; `t` non-decreasing).
pub fn error_indices(t: &[f64], e: &[f64]) -> ErrorIndices {
    let mut r = ErrorIndices {
        iae: 0.0,
        ise: 0.0,
        itae: 0.0,
    };
    for i in 1..t.len().min(e.len()) {
        let h = t[i] - t[i - 1];
        r.iae += 0.5 * h * (e[i].abs() + e[i - 1].abs());
        r.ise += 0.5 * h * (e[i] * e[i] + e[i - 1] * e[i - 1]);
        r.itae += 0.5 * h * (t[i] * e[i].abs() + t[i - 1] * e[i - 1].abs());
    }
    r
}

fn cexp_delay(w: f64, delay: f64) -> Complex<f64> {
    if delay == 0.0 {
        Complex::new(1.0, 0.0)
    } else {
        Complex::new(0.0, -w * delay).exp()
    }
}

/// Most points of the analysis frequency grid that the dead time's phase refinement (0.1 rad per step
/// up to 1000 times the highest corner) may need; each point is evaluated several times.
pub const MAX_FREQ_GRID_POINTS: f64 = 2e6;

impl Response {
    fn check(&self) -> Result<(), ControlError> {
        let (tf, delay, what) = match self {
            Response::Loop { l0, delay } => (l0, *delay, "loop"),
            Response::Closed { t, delay } => (t, *delay, "closed loop"),
        };
        if !tf.is_proper() {
            return Err(ControlError::tf(what, "must be proper for analysis"));
        }
        crate::error::check_nonneg("delay", delay)?;
        if delay > 0.0 {
            let hi = self.corner_freqs()?.iter().copied().fold(0.0, f64::max) * 1e3;
            let points = hi * delay * 10.0;
            if points.is_nan() || points > MAX_FREQ_GRID_POINTS {
                return Err(ControlError::Numerical {
                    what: "frequency grid".into(),
                    reason: format!(
                        "the dead time {delay} s needs {points:.3e} points (at most \
                         {MAX_FREQ_GRID_POINTS:e}): dead time too long for the plant's bandwidth"
                    ),
                });
            }
        }
        Ok(())
    }

    /// Loop transfer `L(jω)`.
    pub fn loop_freq(&self, w: f64) -> Complex<f64> {
        match self {
            Response::Loop { l0, delay } => l0.freq(w) * cexp_delay(w, *delay),
            Response::Closed { t, delay } => {
                let tt = t.freq(w) * cexp_delay(w, *delay);
                tt / (Complex::new(1.0, 0.0) - tt)
            }
        }
    }

    /// Complementary sensitivity `T(jω)`.
    pub fn t_freq(&self, w: f64) -> Complex<f64> {
        match self {
            Response::Loop { .. } => {
                let l = self.loop_freq(w);
                l / (l + 1.0)
            }
            Response::Closed { t, delay } => t.freq(w) * cexp_delay(w, *delay),
        }
    }

    /// Sensitivity `S(jω) = 1 - T(jω)`.
    pub fn s_freq(&self, w: f64) -> Complex<f64> {
        match self {
            Response::Loop { .. } => 1.0 / (self.loop_freq(w) + 1.0),
            Response::Closed { .. } => Complex::new(1.0, 0.0) - self.t_freq(w),
        }
    }

    fn delay(&self) -> f64 {
        match self {
            Response::Loop { delay, .. } | Response::Closed { delay, .. } => *delay,
        }
    }

    fn rational(&self) -> &Tf {
        match self {
            Response::Loop { l0, .. } => l0,
            Response::Closed { t, .. } => t,
        }
    }

    /// Characteristic frequencies (rad/s): magnitudes of the non-zero poles and zeros and 1/delay.
    fn corner_freqs(&self) -> Result<Vec<f64>, ControlError> {
        let tf = self.rational();
        let mut v: Vec<f64> = tf
            .poles()?
            .iter()
            .chain(tf.zeros()?.iter())
            .map(|z| z.norm())
            .filter(|&m| m > 0.0 && m.is_finite())
            .collect();
        if self.delay() > 0.0 {
            v.push(1.0 / self.delay());
        }
        if v.is_empty() {
            v.push(1.0);
        }
        Ok(v)
    }

    /// A frequency grid (rad/s) covering three decades beyond the corner frequencies, log-spaced
    /// (400 points per decade) and refined so that the delay phase changes by < 0.1 rad per step.
    pub fn freq_grid(&self) -> Result<Vec<f64>, ControlError> {
        let c = self.corner_freqs()?;
        let lo = c.iter().copied().fold(f64::INFINITY, f64::min) * 1e-3;
        let hi = c.iter().copied().fold(0.0, f64::max) * 1e3;
        let decades = (hi / lo).log10();
        let n = (decades * 400.0).ceil() as usize + 1;
        let mut g = Vec::with_capacity(n);
        let d = self.delay();
        let mut w = lo;
        let ratio = 10f64.powf(decades / (n - 1) as f64);
        while w <= hi * (1.0 + 1e-12) {
            g.push(w);
            let mut next = w * ratio;
            if d > 0.0 && (next - w) * d > 0.1 {
                next = w + 0.1 / d;
            }
            w = next;
        }
        Ok(g)
    }

    /// Bode data of `L` on `ws` (phase unwrapped along the grid).
    pub fn bode(&self, ws: &[f64]) -> Vec<BodePoint> {
        bode_of(|w| self.loop_freq(w), ws)
    }

    /// Gain and phase margins of `L` (see [`Margins`]).
    pub fn margins(&self) -> Result<Margins, ControlError> {
        self.check()?;
        let ws = self.freq_grid()?;
        let l = |w: f64| self.loop_freq(w);
        let mag1 = |w: f64| l(w).norm().ln();
        let im = |w: f64| l(w).im;
        let mut gcs: Vec<f64> = Vec::new();
        let mut pcs: Vec<f64> = Vec::new();
        let (mut m_prev, mut i_prev) = (mag1(ws[0]), im(ws[0]));
        for k in 1..ws.len() {
            let (m, i) = (mag1(ws[k]), im(ws[k]));
            if m_prev.signum() != m.signum() && m_prev.is_finite() && m.is_finite() {
                gcs.push(bisect(&mag1, ws[k - 1], ws[k]));
            }
            if i_prev.signum() != i.signum() && i_prev.is_finite() && i.is_finite() {
                let wc = bisect(&im, ws[k - 1], ws[k]);
                if l(wc).re < 0.0 {
                    pcs.push(wc);
                }
            }
            m_prev = m;
            i_prev = i;
        }
        let mut out = Margins {
            gain_margin: None,
            phase_margin_deg: None,
            gain_crossover: None,
            phase_crossover: None,
        };
        for &w in &pcs {
            let gm = 1.0 / l(w).norm();
            let better = match out.gain_margin {
                None => true,
                Some(g) => gm.ln().abs() < g.ln().abs(),
            };
            if better {
                out.gain_margin = Some(gm);
                out.phase_crossover = Some(w);
            }
        }
        for &w in &gcs {
            let ang = l(w).arg().to_degrees();
            let pm = ang.rem_euclid(360.0) - 180.0;
            let better = match out.phase_margin_deg {
                None => true,
                Some(p) => pm.abs() < p.abs(),
            };
            if better {
                out.phase_margin_deg = Some(pm);
                out.gain_crossover = Some(w);
            }
        }
        Ok(out)
    }

    /// Peak of `|S(jω)|` (Ms) over ω >= 0 (ω = 0 is the DC limit `|1 - T(0)|`).
    pub fn ms(&self) -> Result<Peak, ControlError> {
        self.check()?;
        let p = peak_of(|w| self.s_freq(w).norm(), &self.freq_grid()?);
        Ok(with_dc(p, (1.0 - self.final_value()).abs()))
    }

    /// Peak of `|T(jω)|` (Mt) over ω >= 0 (ω = 0 is the DC limit `|T(0)|`).
    pub fn mt(&self) -> Result<Peak, ControlError> {
        self.check()?;
        let p = peak_of(|w| self.t_freq(w).norm(), &self.freq_grid()?);
        Ok(with_dc(p, self.final_value().abs()))
    }

    /// Closed-loop DC gain (the step's final value).
    pub fn final_value(&self) -> f64 {
        match self {
            Response::Closed { t, .. } => t.dc_gain(),
            Response::Loop { l0, .. } => {
                let n0 = l0.num.at_zero();
                let d0 = l0.den.at_zero();
                n0 / (n0 + d0)
            }
        }
    }

    /// Closed-loop step response on `[0, t_end]` with about `n` samples. A time that carries a jump
    /// (feed-through across the dead time) appears twice, with the left then the right limit.
    pub fn step(&self, t_end: f64, n: usize) -> Result<(Vec<f64>, Vec<f64>), ControlError> {
        self.check()?;
        crate::error::check_pos("t_end", t_end)?;
        let n = n.max(10);
        match self {
            Response::Closed { t, delay } => rational_step(t, *delay, t_end, n),
            Response::Loop { l0, delay } if *delay == 0.0 => {
                rational_step(&l0.feedback_unity(), 0.0, t_end, n)
            }
            Response::Loop { l0, delay } => delay_loop_step(l0, *delay, t_end, n),
        }
    }

    /// Step response over an automatic horizon (long enough to settle) and its metrics.
    pub fn step_metrics(&self) -> Result<(StepMetrics, Vec<f64>, Vec<f64>), ControlError> {
        self.check()?;
        let yf = self.final_value();
        if !yf.is_finite() || yf == 0.0 {
            return Err(ControlError::Numerical {
                what: "step response".into(),
                reason: format!(
                    "closed-loop DC gain is {yf}; metrics need a non-zero finite final value"
                ),
            });
        }
        let closed_rational = match self {
            Response::Closed { t, .. } => Some(t.clone()),
            Response::Loop { l0, delay } if *delay == 0.0 => Some(l0.feedback_unity()),
            _ => None,
        };
        let mut t_end = match &closed_rational {
            Some(t) => {
                let poles = t.poles()?;
                if let Some(p) = poles.iter().find(|p| p.re >= 0.0) {
                    return Err(ControlError::Numerical {
                        what: "step response".into(),
                        reason: format!(
                            "closed loop is unstable (pole {:.6} + {:.6}j)",
                            p.re, p.im
                        ),
                    });
                }
                let sigma = poles.iter().map(|p| -p.re).fold(f64::INFINITY, f64::min);
                let sigma = if sigma.is_finite() { sigma } else { 1.0 };
                15.0 / sigma + 1.5 * self.delay()
            }
            None => {
                let c = self.corner_freqs()?;
                let slow = c.iter().copied().fold(f64::INFINITY, f64::min);
                20.0 * (1.0 / slow + self.delay())
            }
        };
        for _ in 0..8 {
            let (t, y) = self.step(t_end, 20_000)?;
            let m = metrics(&t, &y, yf);
            if let Some(ts) = m.settling_time {
                if ts < 0.6 * t_end {
                    return Ok((m, t, y));
                }
            }
            t_end *= 2.0;
        }
        Err(ControlError::Numerical {
            what: "step response".into(),
            reason: format!(
                "did not settle within {t_end:.6e} s (unstable or very lightly damped loop)"
            ),
        })
    }
}

fn with_dc(p: Peak, dc: f64) -> Peak {
    if dc.is_finite() && dc >= p.value {
        Peak { value: dc, w: 0.0 }
    } else {
        p
    }
}

/// Bode data of an arbitrary frequency response.
pub fn bode_of(f: impl Fn(f64) -> Complex<f64>, ws: &[f64]) -> Vec<BodePoint> {
    let mut out = Vec::with_capacity(ws.len());
    let mut prev: Option<f64> = None;
    for &w in ws {
        let h = f(w);
        let mut ph = h.arg().to_degrees();
        if let Some(p) = prev {
            ph += 360.0 * ((p - ph) / 360.0).round();
        }
        prev = Some(ph);
        out.push(BodePoint {
            w,
            mag_db: 20.0 * h.norm().log10(),
            phase_deg: ph,
        });
    }
    out
}

/// Maximum of `f` over the grid, refined by golden-section search around the best grid point.
pub fn peak_of(f: impl Fn(f64) -> f64, ws: &[f64]) -> Peak {
    let mut best = 0;
    for (k, &w) in ws.iter().enumerate() {
        if f(w) > f(ws[best]) {
            best = k;
        }
    }
    if best == 0 || best + 1 == ws.len() {
        return Peak {
            value: f(ws[best]),
            w: ws[best],
        };
    }
    // Golden section in log-frequency.
    let (mut a, mut b) = (ws[best - 1].ln(), ws[best + 1].ln());
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let fl = |x: f64| f(x.exp());
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (fl(c), fl(d));
    for _ in 0..80 {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = fl(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = fl(d);
        }
    }
    let x = 0.5 * (a + b);
    Peak {
        value: fl(x),
        w: x.exp(),
    }
}

fn bisect(f: &impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let fa0 = f(a);
    let mut sa = fa0.signum();
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        let fm = f(m);
        if fm == 0.0 {
            return m;
        }
        if fm.signum() == sa {
            a = m;
            sa = fm.signum();
        } else {
            b = m;
        }
        if (b - a) <= 1e-15 * b.abs() {
            break;
        }
    }
    0.5 * (a + b)
}

/// Exact (ZOH, the input is a step) response of `t(s) e^{-delay s}` on a uniform grid.
fn rational_step(
    t: &Tf,
    delay: f64,
    t_end: f64,
    n: usize,
) -> Result<(Vec<f64>, Vec<f64>), ControlError> {
    let ss = t.state_space()?;
    let h = t_end / (n - 1) as f64;
    let d = ss.zoh(h)?;
    let mut x = DVector::zeros(ss.order());
    let mut scratch = DVector::zeros(ss.order());
    let mut ts = Vec::with_capacity(n + 2);
    let mut ys = Vec::with_capacity(n + 2);
    // Undelayed response samples y0[k] at k h; the delayed one is y0(t - delay), interpolated.
    let mut y0 = Vec::with_capacity(n);
    for _ in 0..n {
        y0.push(d.c.dot(&x) + d.d);
        scratch.gemv(1.0, &d.a, &x, 0.0);
        scratch.axpy(1.0, &d.b, 1.0);
        std::mem::swap(&mut x, &mut scratch);
    }
    if delay == 0.0 {
        if d.d != 0.0 {
            ts.push(0.0);
            ys.push(0.0);
        }
        for (k, y) in y0.iter().enumerate() {
            ts.push(k as f64 * h);
            ys.push(*y);
        }
        return Ok((ts, ys));
    }
    // Delayed: exact samples at delay + k h, zero before.
    ts.push(0.0);
    ys.push(0.0);
    for (k, y) in y0.iter().enumerate() {
        let tk = delay + k as f64 * h;
        if tk > t_end {
            break;
        }
        if k == 0 {
            ts.push(delay);
            ys.push(0.0);
            if d.d == 0.0 {
                continue;
            }
        }
        ts.push(tk);
        ys.push(*y);
    }
    Ok((ts, ys))
}

/// Step response of unity feedback around `l0(s) e^{-delay s}`: first-order-hold exact
/// discretisation of `l0` on a grid that divides the delay, with left and right limits kept at the
/// jumps (which occur only at multiples of the delay). Error O(h²) between jumps.
/// Most samples of a delay-loop step response (two `f64` per sample: 160 MB at the limit). The grid has
/// at least 200 samples per dead time, so this bounds the ratio of the run length to the dead time;
/// beyond it the step response is [`ControlError::Limit`] (the designs refuse the input).
pub const MAX_DELAY_STEP_SAMPLES: usize = 10_000_000;

fn delay_loop_step(
    l0: &Tf,
    delay: f64,
    t_end: f64,
    n: usize,
) -> Result<(Vec<f64>, Vec<f64>), ControlError> {
    let per_delay = ((n as f64 * delay / t_end).ceil() as usize).max(200);
    let h = delay / per_delay as f64;
    let steps_f = (t_end / h).ceil();
    if steps_f.is_nan() || steps_f > MAX_DELAY_STEP_SAMPLES as f64 {
        return Err(ControlError::Limit {
            what: "closed-loop step response".into(),
            reason: format!(
                "{t_end:.3e} s in steps of {h:.3e} s ({per_delay} per dead time) needs \
                 {steps_f:.3e} samples, limit MAX_DELAY_STEP_SAMPLES = {MAX_DELAY_STEP_SAMPLES} \
                 (time constant / dead time ratio too large)"
            ),
        });
    }
    let steps = steps_f as usize;
    let ss = l0.state_space()?;
    let (phi, g0, g1) = ss.foh(h)?;
    let c = ss.c.row(0).transpose();
    let dd = ss.d;
    let nd = per_delay;
    // w = l0 * e: left and right limits at each grid point.
    let mut w_minus = vec![0.0; steps + 1];
    let mut w_plus = vec![0.0; steps + 1];
    let mut x = DVector::zeros(ss.order());
    let mut scratch = DVector::zeros(ss.order());
    let y_plus = |j: usize, wp: &Vec<f64>| if j >= nd { wp[j - nd] } else { 0.0 };
    let y_minus = |j: usize, wm: &Vec<f64>| if j >= nd { wm[j - nd] } else { 0.0 };
    w_minus[0] = 0.0;
    w_plus[0] = dd * (1.0 - y_plus(0, &w_plus));
    for j in 0..steps {
        let ea = 1.0 - y_plus(j, &w_plus);
        let eb = 1.0 - y_minus(j + 1, &w_minus);
        scratch.gemv(1.0, &phi, &x, 0.0);
        scratch.axpy(ea, &g0, 1.0);
        scratch.axpy(eb - ea, &g1, 1.0);
        std::mem::swap(&mut x, &mut scratch);
        let cx = c.dot(&x);
        w_minus[j + 1] = cx + dd * eb;
        let e_plus = 1.0 - y_plus(j + 1, &w_plus);
        w_plus[j + 1] = cx + dd * e_plus;
    }
    let mut ts = Vec::with_capacity(steps + 64);
    let mut ys = Vec::with_capacity(steps + 64);
    for j in 0..=steps {
        let t = j as f64 * h;
        let (ym, yp) = (y_minus(j, &w_minus), y_plus(j, &w_plus));
        if ym != yp {
            ts.push(t);
            ys.push(ym);
        }
        ts.push(t);
        ys.push(yp);
    }
    Ok((ts, ys))
}

/// Metrics of a sampled step response with final value `yf` (linear interpolation between samples,
/// a parabola through the three samples around the peak).
pub fn metrics(t: &[f64], y: &[f64], yf: f64) -> StepMetrics {
    let r: Vec<f64> = y.iter().map(|v| v / yf).collect();
    let cross = |level: f64| -> Option<f64> {
        if r.first().is_some_and(|&v| v >= level) {
            return Some(t[0]);
        }
        (1..r.len()).find(|&i| r[i] >= level).map(|i| {
            let (a, b) = (r[i - 1], r[i]);
            if b == a {
                t[i]
            } else {
                t[i - 1] + (level - a) / (b - a) * (t[i] - t[i - 1])
            }
        })
    };
    let rise_time = match (cross(0.1), cross(0.9)) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    let band = 0.02;
    let outside = |v: f64| (v - 1.0).abs() > band;
    let settling_time = match (0..r.len()).rev().find(|&i| outside(r[i])) {
        None => Some(t[0]),
        Some(i) if i + 1 == r.len() => None,
        Some(i) => {
            let (a, b) = (r[i], r[i + 1]);
            let edge = if a > 1.0 { 1.0 + band } else { 1.0 - band };
            Some(if b == a {
                t[i + 1]
            } else {
                t[i] + (edge - a) / (b - a) * (t[i + 1] - t[i])
            })
        }
    };
    let (imax, &rmax) = r
        .iter()
        .enumerate()
        .fold((0, &f64::NEG_INFINITY), |acc, (i, v)| {
            if *v > *acc.1 {
                (i, v)
            } else {
                acc
            }
        });
    let (overshoot_percent, peak_time) = if rmax > 1.0 + 1e-9 {
        let mut tp = t[imax];
        let mut rp = rmax;
        if imax > 0 && imax + 1 < r.len() && t[imax - 1] < t[imax] && t[imax] < t[imax + 1] {
            let (x0, x1, x2) = (t[imax - 1], t[imax], t[imax + 1]);
            let (y0, y1, y2) = (r[imax - 1], r[imax], r[imax + 1]);
            let denom = (x0 - x1) * (x0 - x2) * (x1 - x2);
            let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / denom;
            let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / denom;
            if a < 0.0 {
                let xv = -b / (2.0 * a);
                if xv > x0 && xv < x2 {
                    tp = xv;
                    let c = y0 - a * x0 * x0 - b * x0;
                    rp = a * xv * xv + b * xv + c;
                }
            }
        }
        (100.0 * (rp - 1.0), Some(tp))
    } else {
        (0.0, None)
    };
    StepMetrics {
        rise_time,
        settling_time,
        overshoot_percent,
        peak_time,
        final_value: yf,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_order_metrics_match_closed_form() {
        // T = wn^2/(s^2 + 2 z wn s + wn^2): overshoot = exp(-pi z / sqrt(1-z^2)), tp = pi/wd.
        let (wn, z) = (10.0f64, 0.3f64);
        let t = Tf::new(&[wn * wn], &[1.0, 2.0 * z * wn, wn * wn]).unwrap();
        let r = Response::Closed { t, delay: 0.0 };
        let (m, _, _) = r.step_metrics().unwrap();
        let os = 100.0 * (-std::f64::consts::PI * z / (1.0 - z * z).sqrt()).exp();
        let tp = std::f64::consts::PI / (wn * (1.0 - z * z).sqrt());
        assert!(
            (m.overshoot_percent - os).abs() < 1e-4,
            "{} vs {os}",
            m.overshoot_percent
        );
        assert!((m.peak_time.unwrap() - tp).abs() < 1e-5);
    }

    #[test]
    fn imc_filter_rise_and_settling_are_3_36_and_5_83_lambda() {
        let lam = 1e-4;
        let t = Tf::new(&[1.0], &[lam * lam, 2.0 * lam, 1.0]).unwrap();
        let (m, _, _) = Response::Closed { t, delay: 0.0 }.step_metrics().unwrap();
        // (1 + x) e^{-x} = 0.9 -> x = 0.531812; = 0.1 -> x = 3.889720; = 0.02 -> x = 5.833922.
        assert!((m.rise_time.unwrap() / lam - (3.889720 - 0.531812)).abs() < 1e-4);
        assert!((m.settling_time.unwrap() / lam - 5.833922).abs() < 1e-4);
        assert_eq!(m.overshoot_percent, 0.0);
        assert_eq!(m.peak_time, None);
    }

    #[test]
    fn margins_of_the_nominal_imc_loop() {
        // L = 1/(λ s (λ s + 2)): wc λ = sqrt(sqrt(5) - 2), PM = 90 - atan(wc λ / 2), no phase crossover.
        let lam = 1e-3;
        let l0 = Tf::new(&[1.0], &[lam * lam, 2.0 * lam, 0.0]).unwrap();
        let m = Response::Loop { l0, delay: 0.0 }.margins().unwrap();
        let x = (5f64.sqrt() - 2.0).sqrt();
        assert!((m.gain_crossover.unwrap() * lam - x).abs() < 1e-9);
        assert!(
            (m.phase_margin_deg.unwrap() - (90.0 - (x / 2.0).atan().to_degrees())).abs() < 1e-7
        );
        assert_eq!(m.gain_margin, None);
        // Ms: |S|^2 = u(u+4)/(u+1)^2 with u = (w λ)^2 peaks at u = 2: Ms = sqrt(4/3).
        let t = Tf::new(&[1.0], &[lam * lam, 2.0 * lam, 1.0]).unwrap();
        let ms = Response::Closed { t, delay: 0.0 }.ms().unwrap();
        assert!((ms.value - (4.0f64 / 3.0).sqrt()).abs() < 1e-9, "{ms:?}");
        assert!((ms.w * lam - 2f64.sqrt()).abs() < 1e-4);
    }

    #[test]
    fn delay_loop_matches_closed_form_before_the_second_delay() {
        // L = k e^{-θ s}/s: y = 0 for t < θ, y = k (t - θ) for θ <= t < 2θ.
        let (k, th) = (0.5, 1.0);
        let l0 = Tf::new(&[k], &[1.0, 0.0]).unwrap();
        let r = Response::Loop { l0, delay: th };
        let (t, y) = r.step(10.0, 5000).unwrap();
        for (ti, yi) in t.iter().zip(&y) {
            if *ti < th {
                assert_eq!(*yi, 0.0);
            } else if *ti < 2.0 * th {
                assert!((yi - k * (ti - th)).abs() < 1e-12, "t {ti}: {yi}");
            }
        }
        // Gain margin of k e^{-θs}/s: phase crossover at θ w = π/2, GM = (π/2)/(k θ).
        let m = r.margins().unwrap();
        assert!((m.phase_crossover.unwrap() - std::f64::consts::FRAC_PI_2 / th).abs() < 1e-9);
        assert!((m.gain_margin.unwrap() - std::f64::consts::FRAC_PI_2 / (k * th)).abs() < 1e-9);
        assert!((m.phase_margin_deg.unwrap() - (90.0 - (k * th).to_degrees())).abs() < 1e-7);
    }

    #[test]
    fn error_indices_of_an_exponential() {
        let t: Vec<f64> = (0..100_001).map(|k| k as f64 * 1e-4).collect();
        let e: Vec<f64> = t.iter().map(|t| (-t).exp()).collect();
        let r = error_indices(&t, &e);
        assert!((r.iae - (1.0 - (-10f64).exp())).abs() < 1e-6);
        assert!((r.ise - 0.5 * (1.0 - (-20f64).exp())).abs() < 1e-6);
        assert!((r.itae - (1.0 - 11.0 * (-10f64).exp())).abs() < 1e-6);
    }
}
