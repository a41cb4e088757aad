//! Linear resampling of a waveform with non-uniform time steps onto a uniform grid.

/// The median of the time steps between samples `i0` and `i1` (inclusive indices), s.
/// Returns 0 when fewer than two samples are given.
pub fn median_step(time: &[f64], i0: usize, i1: usize) -> f64 {
    if i1 <= i0 || i1 >= time.len() {
        return 0.0;
    }
    let mut steps: Vec<f64> = time[i0..=i1].windows(2).map(|w| w[1] - w[0]).collect();
    let mid = steps.len() / 2;
    let (_, m, _) = steps.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// True when the steps between samples `i0..=i1` are uniform to a relative spread of `rel`.
pub fn is_uniform(time: &[f64], i0: usize, i1: usize, rel: f64) -> bool {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for w in time[i0..=i1.min(time.len() - 1)].windows(2) {
        let h = w[1] - w[0];
        lo = lo.min(h);
        hi = hi.max(h);
    }
    hi > 0.0 && hi - lo <= rel * hi
}

/// Index of the last sample at or before `t` (with a relative tolerance of 1e-12 on `t`, so that
/// a start time printed in decimal still finds "its" sample), or `None` if `t` precedes the data.
pub fn last_at_or_before(time: &[f64], t: f64) -> Option<usize> {
    let tol = 1e-12 * t.abs();
    let k = time.partition_point(|&x| x <= t + tol);
    k.checked_sub(1)
}

/// Sample `values(time)` (piecewise linear between samples) at `n` uniform times `t0 + j * dt`.
/// Times outside the data are clamped to the end values. `time` must be strictly increasing.
pub fn resample_uniform(time: &[f64], values: &[f64], t0: f64, dt: f64, n: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(n);
    let last = time.len() - 1;
    let mut k = last_at_or_before(time, t0).unwrap_or(0);
    for j in 0..n {
        let t = t0 + j as f64 * dt;
        while k < last && time[k + 1] <= t {
            k += 1;
        }
        let v = if k >= last || t <= time[k] {
            values[k]
        } else {
            let (ta, tb) = (time[k], time[k + 1]);
            let s = (t - ta) / (tb - ta);
            values[k] + s * (values[k + 1] - values[k])
        };
        out.push(v);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_data_is_reproduced_exactly() {
        let time: Vec<f64> = (0..50).map(|k| (k as f64).powf(1.3) * 1e-3).collect();
        let vals: Vec<f64> = time.iter().map(|t| 3.0 * t - 1.0).collect();
        let r = resample_uniform(&time, &vals, 0.0, 1e-3, 100);
        for (j, v) in r.iter().enumerate() {
            let t = j as f64 * 1e-3;
            assert!((v - (3.0 * t - 1.0)).abs() < 1e-12, "{j}: {v}");
        }
    }

    #[test]
    fn start_sample_search() {
        let time = [0.0, 0.1, 0.2, 0.30000000000000004];
        assert_eq!(last_at_or_before(&time, 0.3), Some(3));
        assert_eq!(last_at_or_before(&time, 0.25), Some(2));
        assert_eq!(last_at_or_before(&time, -0.1), None);
        assert!((median_step(&time, 0, 3) - 0.1).abs() < 1e-12);
        assert!(is_uniform(&time, 0, 3, 1e-6));
    }
}
