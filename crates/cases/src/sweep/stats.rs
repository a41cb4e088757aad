//! Statistics of a random sweep's value columns, per grid point: count, mean, sample standard
//! deviation, the 2 % and 98 % quantiles, minimum and maximum.

use super::table::{Cell, Columns, Row};

/// How the quantiles are defined (written into `sweep.json`).
pub const QUANTILE_DEFINITION: &str = "linear interpolation between order statistics (Hyndman-Fan \
     type 7, numpy's default): sorted x[0..n-1], h = (n-1)p, q = x[floor h] + (h - floor h)(x[floor h + 1] - x[floor h])";

/// The quantile `p` (0..=1) of sorted finite values `x` by [`QUANTILE_DEFINITION`]; NaN when empty.
pub fn quantile(x: &[f64], p: f64) -> f64 {
    match x.len() {
        0 => f64::NAN,
        1 => x[0],
        n => {
            let h = (n - 1) as f64 * p;
            let lo = (h.floor() as usize).min(n - 1);
            let hi = (lo + 1).min(n - 1);
            x[lo] + (h - lo as f64) * (x[hi] - x[lo])
        }
    }
}

/// The statistics of one value column at one grid point.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Runs with a finite value.
    pub n: usize,
    /// Runs without one (failed runs, measurements without a value).
    pub missing: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n - 1 in the denominator; NaN for n < 2).
    pub sd: f64,
    /// 2 % quantile.
    pub q02: f64,
    /// 98 % quantile (the "2 % value" exceeded with 2 % probability, IEC 60071's statistical
    /// overvoltage when the column is a per-run maximum).
    pub q98: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
}

impl Summary {
    /// The statistics of `values` (NaN where undefined).
    pub fn of(values: &[f64], missing: usize) -> Summary {
        let mut x: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let missing = missing + values.len() - x.len();
        x.sort_by(f64::total_cmp);
        let n = x.len();
        let mean = if n == 0 {
            f64::NAN
        } else {
            x.iter().sum::<f64>() / n as f64
        };
        let sd = if n < 2 {
            f64::NAN
        } else {
            (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        };
        Summary {
            n,
            missing,
            mean,
            sd,
            q02: quantile(&x, 0.02),
            q98: quantile(&x, 0.98),
            min: x.first().copied().unwrap_or(f64::NAN),
            max: x.last().copied().unwrap_or(f64::NAN),
        }
    }
}

/// One value column's statistics at one grid point.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// The grid point: (grid parameter, value); empty without grid parameters.
    pub point: Vec<(String, String)>,
    /// The value column.
    pub column: String,
    /// The values (finite ones; in row order), for the figures.
    pub values: Vec<f64>,
    /// Their statistics.
    pub summary: Summary,
}

/// The statistics of every numeric value column (flags are skipped) per grid point, grid points in
/// order of first appearance; `grid` names the grid parameters among `cols.params`.
pub fn summarise(cols: &Columns, grid: &[String], rows: &[Row]) -> Vec<Group> {
    let gi: Vec<usize> = grid
        .iter()
        .filter_map(|g| cols.params.iter().position(|p| p == g))
        .collect();
    let mut points: Vec<Vec<&str>> = Vec::new();
    for r in rows {
        let p: Vec<&str> = gi.iter().map(|&i| r.params[i].as_str()).collect();
        if !points.contains(&p) {
            points.push(p);
        }
    }
    let mut out = Vec::new();
    for p in &points {
        let here: Vec<&Row> = rows
            .iter()
            .filter(|r| gi.iter().zip(p).all(|(&i, v)| r.params[i] == *v))
            .collect();
        for (j, name) in cols.values.iter().enumerate() {
            if here
                .iter()
                .any(|r| matches!(r.values.get(j), Some(Cell::Bool(_))))
            {
                continue;
            }
            let mut values = Vec::new();
            let mut missing = 0;
            for r in &here {
                match r.values.get(j) {
                    Some(Cell::Num(v)) if r.ok && v.is_finite() => values.push(*v),
                    _ => missing += 1,
                }
            }
            out.push(Group {
                point: gi
                    .iter()
                    .zip(p)
                    .map(|(&i, v)| (cols.params[i].clone(), v.to_string()))
                    .collect(),
                column: name.clone(),
                summary: Summary::of(&values, missing),
                values,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_type_7() {
        // numpy.quantile([1, 2, 3, 4, 10], [0.02, 0.98]) = [1.08, 9.52]
        let x = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert!((quantile(&x, 0.02) - 1.08).abs() < 1e-12);
        assert!((quantile(&x, 0.98) - 9.52).abs() < 1e-12);
        assert_eq!(quantile(&x, 0.0), 1.0);
        assert_eq!(quantile(&x, 1.0), 10.0);
        let s = Summary::of(&[4.0, 1.0, 3.0, 2.0, 10.0, f64::NAN], 1);
        assert_eq!((s.n, s.missing), (5, 2));
        assert_eq!(s.mean, 4.0);
        // numpy.std([1, 2, 3, 4, 10], ddof=1) = 3.5355339059327378
        assert!((s.sd - 3.5355339059327378).abs() < 1e-12);
        assert_eq!((s.min, s.max), (1.0, 10.0));
    }
}
