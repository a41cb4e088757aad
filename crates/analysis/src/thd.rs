//! FFT harmonic analysis and THD, computed the way MATLAB's powergui FFT tool does (the default)
//! or over integer harmonics only (the IEEE 519 way).
//!
//! The window is `cycles` whole cycles of `f0` starting at the last sample at or before `start`.
//! Data with uniform steps and an integer number of samples per cycle are used as they are; any
//! other data are first resampled linearly to `M` samples per cycle, `M = ceil(T / median step)`.
//! The window (length `L = cycles * M`, rectangular) is transformed with rustfft; the single-sided
//! amplitude spectrum (peak values) has bin spacing `f0 / cycles`, so the fundamental is bin
//! `cycles`, harmonic `h` is bin `h * cycles`, and the bins in between are interharmonics.

use crate::error::{Error, Result};
use crate::resample::{is_uniform, last_at_or_before, median_step, resample_uniform};
use rustfft::{num_complex::Complex, FftPlanner};

/// A fundamental at most this fraction of the largest spectral component (DC included) is taken as
/// absent: the THD and the harmonics' percentages are then NaN (undefined).
pub const NEGLIGIBLE_FUNDAMENTAL: f64 = 1e-9;

/// Fewest samples per fundamental cycle accepted.
pub const MIN_SAMPLES_PER_CYCLE: usize = 8;
/// Most resampled points per original sample of the window (see [`analyse`]).
pub const RESAMPLE_DENSITY: usize = 16;

/// Most samples accepted in one (resampled) window, 2^25 (the FFT buffer is 16 bytes a sample).
pub const MAX_WINDOW_SAMPLES: usize = 1 << 25;

/// Which bins enter the THD sum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ThdMode {
    /// MATLAB powergui: every bin above the fundamental up to `max_freq` (default Nyquist),
    /// interharmonics included; DC and bins below the fundamental excluded.
    #[default]
    Powergui,
    /// Integer harmonics 2..=`max_order` only (IEEE 519).
    Harmonic,
}

/// Settings of one THD analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct ThdConfig {
    /// Fundamental frequency, Hz (> 0).
    pub f0: f64,
    /// Requested window start, s (the window starts at the last sample at or before it).
    pub start: f64,
    /// Window length in whole cycles of `f0` (>= 1).
    pub cycles: usize,
    /// Which bins count.
    pub mode: ThdMode,
    /// Highest frequency included in the THD sum, Hz (`None`: Nyquist).
    pub max_freq: Option<f64>,
    /// Highest harmonic order in the table and, in `Harmonic` mode, in the THD sum.
    pub max_order: usize,
}

impl Default for ThdConfig {
    fn default() -> Self {
        ThdConfig {
            f0: 50.0,
            start: 0.0,
            cycles: 1,
            mode: ThdMode::Powergui,
            max_freq: None,
            max_order: 50,
        }
    }
}

/// One integer harmonic of the result table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    /// Harmonic order (1 = fundamental).
    pub order: usize,
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// Peak amplitude, in the signal's unit.
    pub magnitude: f64,
    /// Magnitude in % of the fundamental.
    pub percent: f64,
}

/// One bin of the single-sided amplitude spectrum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectrumBin {
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// Peak amplitude (DC bin: the signed mean), in the signal's unit.
    pub magnitude: f64,
}

/// The result of one analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct ThdResult {
    /// Peak amplitude of the fundamental, in the signal's unit.
    pub fundamental: f64,
    /// Phase of the fundamental, degrees, as `x = A cos(2 pi f0 (t - window_start) + phase)`.
    pub fundamental_phase_deg: f64,
    /// Total harmonic distortion, % of the fundamental; NaN when the fundamental is zero or
    /// negligible ([`NEGLIGIBLE_FUNDAMENTAL`]): a THD is then undefined.
    pub thd_percent: f64,
    /// Mean value over the window, in the signal's unit.
    pub dc: f64,
    /// Integer harmonics 1..=max_order (up to Nyquist).
    pub harmonics: Vec<Harmonic>,
    /// All bins 0..=Nyquist (spacing f0 / cycles).
    pub spectrum: Vec<SpectrumBin>,
    /// Window start actually used, s.
    pub window_start: f64,
    /// Window end, s (`window_start + cycles / f0`).
    pub window_end: f64,
    /// Samples per cycle in the analysed (possibly resampled) window.
    pub samples_per_cycle: usize,
    /// Whether the data were resampled.
    pub resampled: bool,
}

/// Analyse `values(time)` over the window set by `cfg`.
pub fn analyse(time: &[f64], values: &[f64], cfg: &ThdConfig) -> Result<ThdResult> {
    let invalid = |name: &'static str, message: String| Error::InvalidParameter { name, message };
    if !(cfg.f0 > 0.0 && cfg.f0.is_finite()) {
        return Err(invalid(
            "f0",
            format!("{} Hz; the fundamental frequency must be positive", cfg.f0),
        ));
    }
    if cfg.cycles == 0 {
        return Err(invalid(
            "cycles",
            "the window needs at least one cycle".into(),
        ));
    }
    if cfg.mode == ThdMode::Harmonic && cfg.max_order < 2 {
        return Err(invalid(
            "max_order",
            format!("{}; harmonic mode needs at least order 2", cfg.max_order),
        ));
    }
    if let Some(f) = cfg.max_freq {
        if f.is_nan() || f <= cfg.f0 {
            return Err(invalid(
                "max_freq",
                format!("{f} Hz must be above f0 = {} Hz", cfg.f0),
            ));
        }
    }
    if time.len() != values.len() {
        return Err(invalid(
            "values",
            format!("{} samples for {} times", values.len(), time.len()),
        ));
    }
    if time.len() < 2 {
        return Err(invalid("time", "fewer than two samples".into()));
    }
    let period = 1.0 / cfg.f0;
    let (data_start, data_end) = (time[0], time[time.len() - 1]);
    let span = cfg.cycles as f64 * period;
    let outside = |s: f64| Error::WindowOutsideData {
        start: s,
        end: s + span,
        data_start,
        data_end,
    };
    let k0 = last_at_or_before(time, cfg.start).ok_or_else(|| outside(cfg.start))?;
    let t_s = time[k0];
    let t_e = t_s + span;
    if t_e > data_end + 1e-9 * period {
        return Err(outside(t_s));
    }
    let k1 = last_at_or_before(time, t_e)
        .unwrap_or(k0)
        .max(k0 + 1)
        .min(time.len() - 1);
    if let Some(j) = (k0..k1).find(|&j| time[j + 1].is_nan() || time[j + 1] <= time[j]) {
        return Err(Error::BadSample {
            row: j + 2,
            message: format!("time {} s is not after {} s", time[j + 1], time[j]),
        });
    }
    let h = median_step(time, k0, k1);
    let ratio = period / h;
    let uniform = is_uniform(time, k0, k1, 1e-6);
    let m_round = ratio.round();
    // the samples as they are: uniform steps, a whole number per cycle, and all of them in the data
    let direct = uniform
        && (ratio - m_round).abs() <= 1e-6 * ratio
        && (k0 as f64 + m_round * cfg.cycles as f64) <= values.len() as f64;
    // Resampled data get at most RESAMPLE_DENSITY points per sample that shapes the window (those
    // inside it and the one after it, which the interpolation reaches): more points of a piecewise
    // linear interpolant add no information, only time (a few very short steps among long ones would
    // otherwise make the median step, and the resampled window, arbitrarily fine).
    let shaping = (k1 + 2).min(time.len()) - k0;
    let m_cap = (RESAMPLE_DENSITY * shaping)
        .div_ceil(cfg.cycles)
        .max(MIN_SAMPLES_PER_CYCLE) as f64;
    let m_f = if direct {
        m_round
    } else {
        (ratio - 1e-6 * ratio).ceil().min(m_cap)
    };
    if m_f * cfg.cycles as f64 > MAX_WINDOW_SAMPLES as f64 {
        return Err(invalid(
            "cycles",
            format!(
                "the window would need {:.3e} samples at the median step {h:e} s (at most {MAX_WINDOW_SAMPLES}); use fewer cycles",
                m_f * cfg.cycles as f64
            ),
        ));
    }
    let m = m_f as usize;
    if m < MIN_SAMPLES_PER_CYCLE {
        return Err(Error::TooFewSamples {
            per_cycle: m,
            min: MIN_SAMPLES_PER_CYCLE,
        });
    }
    let l = cfg.cycles * m;
    let window: Vec<f64> = if direct {
        values[k0..k0 + l].to_vec()
    } else {
        resample_uniform(time, values, t_s, period / m as f64, l)
    };
    if let Some(j) = window.iter().position(|v| !v.is_finite()) {
        return Err(Error::BadSample {
            row: k0 + j + 1,
            message: "non-finite value in the FFT window".into(),
        });
    }
    let mut buf: Vec<Complex<f64>> = window.iter().map(|&v| Complex::new(v, 0.0)).collect();
    FftPlanner::new().plan_fft_forward(l).process(&mut buf);
    let nyq = l / 2;
    let lf = l as f64;
    let df = cfg.f0 / cfg.cycles as f64;
    let amp = |k: usize| -> f64 {
        if k == 0 {
            buf[0].re / lf
        } else if 2 * k == l {
            buf[k].norm() / lf
        } else {
            2.0 * buf[k].norm() / lf
        }
    };
    let n = cfg.cycles;
    let fund = amp(n);
    let phase = buf[n].im.atan2(buf[n].re).to_degrees();
    let kmax_f = cfg
        .max_freq
        .map_or(nyq, |f| ((f / df) * (1.0 + 1e-12)).floor() as usize)
        .min(nyq);
    // A fundamental that is zero or negligible against the largest component (an all-zero or a DC
    // signal, a wrong f0) leaves the THD undefined: NaN, never an infinite or a meaningless ratio.
    let largest = (0..=nyq).map(amp).fold(0.0, f64::max);
    if !largest.is_finite() || !(0..=nyq).all(|k| amp(k).is_finite()) {
        let max_abs = window.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        return Err(Error::Overflow { max_abs });
    }
    let defined = fund > 0.0 && fund > NEGLIGIBLE_FUNDAMENTAL * largest;
    let thd = if defined {
        thd_of(cfg, kmax_f, fund, largest, amp)
    } else {
        f64::NAN
    };
    let pct = |x: f64| {
        if defined {
            100.0 * x / fund
        } else {
            f64::NAN
        }
    };
    let harmonics = (1..=cfg.max_order)
        .take_while(|hh| hh * n <= nyq)
        .map(|hh| {
            let mag = amp(hh * n);
            Harmonic {
                order: hh,
                frequency_hz: hh as f64 * cfg.f0,
                magnitude: mag,
                percent: pct(mag),
            }
        })
        .collect();
    let spectrum = (0..=nyq)
        .map(|k| SpectrumBin {
            frequency_hz: k as f64 * df,
            magnitude: amp(k),
        })
        .collect();
    Ok(ThdResult {
        fundamental: fund,
        fundamental_phase_deg: phase,
        thd_percent: thd,
        dc: amp(0),
        harmonics,
        spectrum,
        window_start: t_s,
        window_end: t_e,
        samples_per_cycle: m,
        resampled: !direct,
    })
}

/// THD in % of the fundamental `fund` (bin `cfg.cycles`) over the bins `cfg.mode` counts up to bin
/// `kmax`, from the bin amplitudes `amp`; when the squares overflow, the same sum scaled by the
/// largest bin `largest`.
fn thd_of(
    cfg: &ThdConfig,
    kmax: usize,
    fund: f64,
    largest: f64,
    amp: impl Fn(usize) -> f64,
) -> f64 {
    let n = cfg.cycles;
    let sum = |scale: f64| -> f64 {
        match cfg.mode {
            ThdMode::Powergui => (n + 1..=kmax).map(|k| (amp(k) / scale).powi(2)).sum(),
            ThdMode::Harmonic => (2..=cfg.max_order)
                .map(|hh| hh * n)
                .take_while(|&k| k <= kmax)
                .map(|k| (amp(k) / scale).powi(2))
                .sum(),
        }
    };
    let sum_sq = sum(1.0);
    if sum_sq.is_finite() {
        100.0 * sum_sq.sqrt() / fund
    } else {
        100.0 * (sum(largest).sqrt() * largest) / fund
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn thd_of_a_signal_without_fundamental_is_undefined() {
        let cfg = ThdConfig {
            cycles: 5,
            ..ThdConfig::default()
        };
        let t: Vec<f64> = (0..=2000).map(|k| k as f64 * 1e-4).collect();
        // all zero, a DC level, and a 100 Hz tone with no 50 Hz content
        let zero = vec![0.0; t.len()];
        let dc = vec![3.0; t.len()];
        let h2: Vec<f64> = t.iter().map(|&x| (2.0 * PI * 100.0 * x).sin()).collect();
        for (name, x) in [("zero", &zero), ("dc", &dc), ("100 Hz", &h2)] {
            let r = analyse(&t, x, &cfg).unwrap();
            assert!(r.thd_percent.is_nan(), "{name}: THD {}", r.thd_percent);
            assert!(r.harmonics.iter().all(|h| h.percent.is_nan()), "{name}");
        }
        // a fundamental of 1e-6 of the DC level is small but defined
        let small: Vec<f64> = t
            .iter()
            .map(|&x| 3.0 + 3e-6 * (2.0 * PI * 50.0 * x).sin())
            .collect();
        let r = analyse(&t, &small, &cfg).unwrap();
        assert!(
            r.thd_percent.is_finite() && r.thd_percent < 1e-3,
            "{}",
            r.thd_percent
        );
        // 1e300: the squares overflow, the THD does not (a pure sine: ~0)
        let big: Vec<f64> = t
            .iter()
            .map(|&x| 1e300 * (2.0 * PI * 50.0 * x).sin())
            .collect();
        let r = analyse(&t, &big, &cfg).unwrap();
        assert!(
            r.thd_percent.is_finite() && r.thd_percent < 1e-6,
            "{}",
            r.thd_percent
        );
        // a signal near f64::MAX overflows the FFT: an error, not an infinite fundamental
        let huge: Vec<f64> = t
            .iter()
            .map(|&x| 1e308 * (2.0 * PI * 50.0 * x).sin())
            .collect();
        assert!(matches!(
            analyse(&t, &huge, &cfg),
            Err(Error::Overflow { max_abs }) if max_abs > 9e307
        ));
    }

    /// DC 0.3, fundamental 1.0 at 50 Hz, 5th 0.04, 7th 0.03, interharmonic 125 Hz 0.02,
    /// subharmonic 25 Hz 0.05 (below the fundamental: never counted).
    fn signal(t: f64) -> f64 {
        let w = 2.0 * PI * 50.0;
        0.3 + (w * t + 0.2).sin()
            + 0.04 * (5.0 * w * t - 0.7).sin()
            + 0.03 * (7.0 * w * t + 1.1).cos()
            + 0.02 * (2.5 * w * t + 0.4).sin()
            + 0.05 * (0.5 * w * t).sin()
    }
    fn exact_powergui() -> f64 {
        100.0 * (0.04f64.powi(2) + 0.03f64.powi(2) + 0.02f64.powi(2)).sqrt()
    }
    fn exact_harmonic() -> f64 {
        100.0 * (0.04f64.powi(2) + 0.03f64.powi(2)).sqrt()
    }

    fn cfg(mode: ThdMode) -> ThdConfig {
        ThdConfig {
            f0: 50.0,
            start: 0.1,
            cycles: 4,
            mode,
            max_freq: None,
            max_order: 50,
        }
    }

    #[test]
    fn uniform_steps_exact() {
        let dt = 1.0 / 50.0 / 400.0;
        let time: Vec<f64> = (0..40_000).map(|k| k as f64 * dt).collect();
        let v: Vec<f64> = time.iter().map(|&t| signal(t)).collect();
        for (mode, exact) in [
            (ThdMode::Powergui, exact_powergui()),
            (ThdMode::Harmonic, exact_harmonic()),
        ] {
            let r = analyse(&time, &v, &cfg(mode)).unwrap();
            assert!(!r.resampled);
            assert_eq!(r.samples_per_cycle, 400);
            assert!(
                ((r.thd_percent - exact) / exact).abs() < 1e-9,
                "{mode:?} {} vs {exact}",
                r.thd_percent
            );
            assert!((r.fundamental - 1.0).abs() < 1e-9);
            assert!((r.dc - 0.3).abs() < 1e-9);
            // sin(w t + 0.2) = cos(w (t - ts) + w ts + 0.2 - 90deg), ts = 0.1 s (5 whole cycles)
            assert!((r.fundamental_phase_deg - (0.2f64.to_degrees() - 90.0)).abs() < 1e-6);
            assert!((r.harmonics[4].percent - 4.0).abs() < 1e-7);
            assert!((r.harmonics[6].percent - 3.0).abs() < 1e-7);
        }
    }

    #[test]
    fn non_uniform_steps_within_1e_4() {
        // Steps varying pseudo-randomly between 2.5 us and 7.5 us.
        let mut time = vec![0.0];
        let mut s: u64 = 12345;
        while *time.last().unwrap() < 0.25 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (s >> 11) as f64 / (1u64 << 53) as f64;
            time.push(time.last().unwrap() + 5e-6 * (0.5 + u));
        }
        let v: Vec<f64> = time.iter().map(|&t| signal(t)).collect();
        for (mode, exact) in [
            (ThdMode::Powergui, exact_powergui()),
            (ThdMode::Harmonic, exact_harmonic()),
        ] {
            let r = analyse(&time, &v, &cfg(mode)).unwrap();
            assert!(r.resampled);
            let rel = ((r.thd_percent - exact) / exact).abs();
            assert!(
                rel < 1e-4,
                "{mode:?}: THD {} vs {exact}, rel {rel:e}",
                r.thd_percent
            );
            assert!((r.fundamental - 1.0).abs() < 1e-4);
            assert!((r.dc - 0.3).abs() < 1e-4);
        }
    }

    #[test]
    fn a_few_tiny_steps_do_not_make_the_resampled_grid_fine() {
        // 50 us steps (400 per cycle) with 1 700 steps of 1 ns at the start of the window: the median
        // step alone would ask for 2e7 samples per cycle (8e7 in the window, over the 2^25 bound); the
        // bound keeps 16 per original sample, and the THD is that of the 50 us samples
        let mut time: Vec<f64> = (0..=2000).map(|k| k as f64 * 50e-6).collect();
        let t0 = time[2000];
        time.extend((1..=1700).map(|j| t0 + j as f64 * 1e-9));
        time.extend((2001..=5000).map(|k| k as f64 * 50e-6));
        let v: Vec<f64> = time.iter().map(|&t| signal(t)).collect();
        let c = cfg(ThdMode::Harmonic);
        let r = analyse(&time, &v, &c).unwrap();
        assert!(r.resampled);
        let k0 = last_at_or_before(&time, c.start).unwrap();
        let k1 = last_at_or_before(&time, time[k0] + 4.0 / 50.0).unwrap();
        let shaping = k1 + 2 - k0;
        assert_eq!(
            r.samples_per_cycle,
            (RESAMPLE_DENSITY * shaping).div_ceil(4)
        );
        let rel = ((r.thd_percent - exact_harmonic()) / exact_harmonic()).abs();
        assert!(rel < 1e-3, "THD {} vs {}", r.thd_percent, exact_harmonic());
        assert!((r.fundamental - 1.0).abs() < 1e-3);
    }

    #[test]
    fn max_freq_and_max_order_limit_the_sum() {
        let dt = 1.0 / 50.0 / 200.0;
        let time: Vec<f64> = (0..20_000).map(|k| k as f64 * dt).collect();
        let v: Vec<f64> = time.iter().map(|&t| signal(t)).collect();
        let mut c = cfg(ThdMode::Powergui);
        c.max_freq = Some(300.0); // 5th and the interharmonic, not the 7th
        let r = analyse(&time, &v, &c).unwrap();
        let exact = 100.0 * (0.04f64.powi(2) + 0.02f64.powi(2)).sqrt();
        assert!(((r.thd_percent - exact) / exact).abs() < 1e-9);
        let mut c = cfg(ThdMode::Harmonic);
        c.max_order = 6;
        let r = analyse(&time, &v, &c).unwrap();
        assert!(((r.thd_percent - 4.0) / 4.0).abs() < 1e-9);
        assert_eq!(r.harmonics.len(), 6);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let time: Vec<f64> = (0..1000).map(|k| k as f64 * 1e-4).collect();
        let v = vec![0.0; 1000];
        let mut c = ThdConfig {
            cycles: 10,
            ..ThdConfig::default()
        };
        assert!(matches!(
            analyse(&time, &v, &c),
            Err(Error::WindowOutsideData { .. })
        ));
        c.cycles = 2;
        c.f0 = 0.0;
        assert!(matches!(
            analyse(&time, &v, &c),
            Err(Error::InvalidParameter { name: "f0", .. })
        ));
        c.f0 = 2000.0;
        assert!(matches!(
            analyse(&time, &v, &c),
            Err(Error::TooFewSamples { per_cycle: 5, .. })
        ));
        c.f0 = 50.0;
        c.start = -1.0;
        assert!(matches!(
            analyse(&time, &v, &c),
            Err(Error::WindowOutsideData { .. })
        ));
        c.start = 0.0;
        let mut bad = time.clone();
        bad[100] = bad[99];
        assert!(matches!(
            analyse(&bad, &v, &c),
            Err(Error::BadSample { row: 101, .. })
        ));
        // 1000 samples 1 ps apart, then one at 1 s: the median step asks for 1e12 samples in the 1 s
        // window; resampling is bounded by the samples that shape it (16 per sample)
        let mut sparse: Vec<f64> = (0..1000).map(|k| k as f64 * 1e-12).collect();
        sparse.push(1.0);
        c.f0 = 1.0;
        c.cycles = 1;
        let r = analyse(&sparse, &[0.0; 1001], &c).unwrap();
        assert_eq!(r.samples_per_cycle, RESAMPLE_DENSITY * 1001);
        // with 2.2 million such samples even that bound is over MAX_WINDOW_SAMPLES: an error
        let n = 2_200_000;
        let mut dense: Vec<f64> = (0..n).map(|k| k as f64 * 1e-12).collect();
        dense.push(1.0);
        let r = analyse(&dense, &vec![0.0; n + 1], &c);
        assert!(
            matches!(r, Err(Error::InvalidParameter { name: "cycles", .. })),
            "{r:?}"
        );
    }
}
