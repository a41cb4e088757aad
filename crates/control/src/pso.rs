//! Particle-swarm optimisation (global-best topology, Clerc-Kennedy constriction defaults) over a
//! bounded box, for any scalar objective, including one that runs a whole simulation.
//!
//! Deterministic: the random numbers come from a seeded SplitMix64 stream drawn in a fixed order on
//! one thread; the objective values of a swarm may be evaluated in parallel (rayon), which changes
//! nothing because each particle's value is stored at its own index. Same seed, same result, on any
//! thread count.
//!
//! Update (per dimension): `v = χ (v + c1 r1 (p - x) + c2 r2 (g - x))`, `x = x + v`, with χ = 0.7298,
//! c1 = c2 = 2.05 χ = 1.49618 written as `w = χ` and `c = χ c'`; positions are clamped to the bounds
//! (the velocity component is zeroed at a bound) and `|v| <= v_max_fraction (upper - lower)`.

use crate::ControlError;
use rayon::prelude::*;

/// PSO settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PsoOptions {
    /// Swarm size.
    pub particles: usize,
    /// Number of iterations (swarm updates) after the initial evaluation.
    pub iterations: usize,
    /// Inertia (constriction) weight χ.
    pub w: f64,
    /// Cognitive coefficient (χ c1').
    pub c1: f64,
    /// Social coefficient (χ c2').
    pub c2: f64,
    /// Maximum speed as a fraction of each dimension's range.
    pub v_max_fraction: f64,
    /// Seed of the random stream.
    pub seed: u64,
    /// Evaluate a swarm's particles in parallel (results are identical either way).
    pub parallel: bool,
    /// Stop early once the best value is <= this.
    pub target: Option<f64>,
}

impl Default for PsoOptions {
    fn default() -> Self {
        PsoOptions {
            particles: 30,
            iterations: 100,
            w: 0.7298,
            c1: 1.49618,
            c2: 1.49618,
            v_max_fraction: 0.5,
            seed: 1,
            parallel: true,
            target: None,
        }
    }
}

/// PSO outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct PsoResult {
    /// Best position found.
    pub best: Vec<f64>,
    /// Objective at `best`.
    pub best_value: f64,
    /// Best value after the initial evaluation and after each iteration.
    pub history: Vec<f64>,
    /// Number of objective evaluations.
    pub evaluations: usize,
}

/// SplitMix64 (Steele, Lea, Flood 2014): a small, well-tested, value-stable generator.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// Seeded generator.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Minimise `f` over the box `[lower, upper]`. A NaN objective value counts as +inf (a failed run).
pub fn minimize<F>(
    f: F,
    lower: &[f64],
    upper: &[f64],
    opt: &PsoOptions,
) -> Result<PsoResult, ControlError>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let dim = lower.len();
    if dim == 0 || upper.len() != dim {
        return Err(ControlError::param(
            "bounds",
            dim as f64,
            "lower and upper must have the same non-zero length",
        ));
    }
    for i in 0..dim {
        if !(lower[i].is_finite() && upper[i].is_finite() && lower[i] < upper[i]) {
            return Err(ControlError::param(
                "lower",
                lower[i],
                format!("dimension {i}: need finite lower < upper ({})", upper[i]),
            ));
        }
    }
    if opt.particles == 0 {
        return Err(ControlError::param(
            "particles",
            0.0,
            "need at least one particle",
        ));
    }
    let np = opt.particles;
    let mut rng = SplitMix64::new(opt.seed);
    let range: Vec<f64> = (0..dim).map(|i| upper[i] - lower[i]).collect();
    let vmax: Vec<f64> = range.iter().map(|r| r * opt.v_max_fraction).collect();
    let mut x = vec![0.0; np * dim];
    let mut v = vec![0.0; np * dim];
    for p in 0..np {
        for i in 0..dim {
            x[p * dim + i] = lower[i] + rng.next_f64() * range[i];
        }
        for i in 0..dim {
            v[p * dim + i] = (2.0 * rng.next_f64() - 1.0) * vmax[i];
        }
    }
    let eval = |x: &[f64]| -> Vec<f64> {
        let one = |c: &[f64]| {
            let y = f(c);
            if y.is_nan() {
                f64::INFINITY
            } else {
                y
            }
        };
        if opt.parallel {
            x.par_chunks(dim).map(one).collect()
        } else {
            x.chunks(dim).map(one).collect()
        }
    };
    let mut fx = eval(&x);
    let mut evaluations = np;
    let mut pbest = x.clone();
    let mut pval = fx.clone();
    let argmin =
        |vals: &[f64]| (0..vals.len()).fold(0, |b, k| if vals[k] < vals[b] { k } else { b });
    let mut g = argmin(&pval);
    let mut gbest = pbest[g * dim..(g + 1) * dim].to_vec();
    let mut gval = pval[g];
    let mut history = vec![gval];
    for _ in 0..opt.iterations {
        if opt.target.is_some_and(|t| gval <= t) {
            break;
        }
        for p in 0..np {
            for i in 0..dim {
                let k = p * dim + i;
                let (r1, r2) = (rng.next_f64(), rng.next_f64());
                let mut vi = opt.w * v[k]
                    + opt.c1 * r1 * (pbest[k] - x[k])
                    + opt.c2 * r2 * (gbest[i] - x[k]);
                vi = vi.clamp(-vmax[i], vmax[i]);
                let mut xi = x[k] + vi;
                if xi < lower[i] {
                    xi = lower[i];
                    vi = 0.0;
                } else if xi > upper[i] {
                    xi = upper[i];
                    vi = 0.0;
                }
                v[k] = vi;
                x[k] = xi;
            }
        }
        fx = eval(&x);
        evaluations += np;
        for p in 0..np {
            if fx[p] < pval[p] {
                pval[p] = fx[p];
                pbest[p * dim..(p + 1) * dim].copy_from_slice(&x[p * dim..(p + 1) * dim]);
            }
        }
        g = argmin(&pval);
        if pval[g] < gval {
            gval = pval[g];
            gbest.copy_from_slice(&pbest[g * dim..(g + 1) * dim]);
        }
        history.push(gval);
    }
    let _ = fx;
    Ok(PsoResult {
        best: gbest,
        best_value: gval,
        history,
        evaluations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rosenbrock(x: &[f64]) -> f64 {
        (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2)
    }

    #[test]
    fn finds_known_minima_and_respects_bounds() {
        let opt = PsoOptions {
            iterations: 300,
            ..Default::default()
        };
        let r = minimize(rosenbrock, &[-2.0, -1.0], &[2.0, 3.0], &opt).unwrap();
        assert!(
            (r.best[0] - 1.0).abs() < 1e-3 && (r.best[1] - 1.0).abs() < 2e-3,
            "{:?}",
            r.best
        );
        // Minimum on the boundary: f = (x - 5)^2 on [0, 2] -> x = 2.
        let r = minimize(
            |x| (x[0] - 5.0).powi(2),
            &[0.0],
            &[2.0],
            &PsoOptions::default(),
        )
        .unwrap();
        assert_eq!(r.best[0], 2.0);
        assert!(r.history.windows(2).all(|w| w[1] <= w[0]));
        assert!(minimize(rosenbrock, &[1.0, 0.0], &[0.0, 1.0], &opt).is_err());
    }

    #[test]
    fn deterministic_serial_equals_parallel_and_seed_matters() {
        let a = PsoOptions {
            seed: 7,
            parallel: true,
            ..Default::default()
        };
        let b = PsoOptions {
            parallel: false,
            ..a
        };
        let ra = minimize(rosenbrock, &[-2.0, -1.0], &[2.0, 3.0], &a).unwrap();
        let rb = minimize(rosenbrock, &[-2.0, -1.0], &[2.0, 3.0], &b).unwrap();
        let bits = |r: &PsoResult| r.best.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&ra), bits(&rb));
        assert_eq!(ra.best_value.to_bits(), rb.best_value.to_bits());
        // A pool with one thread gives the same bits too.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let rc = pool.install(|| minimize(rosenbrock, &[-2.0, -1.0], &[2.0, 3.0], &a).unwrap());
        assert_eq!(bits(&ra), bits(&rc));
        let rd = minimize(
            rosenbrock,
            &[-2.0, -1.0],
            &[2.0, 3.0],
            &PsoOptions { seed: 8, ..a },
        )
        .unwrap();
        assert_ne!(bits(&ra), bits(&rd));
    }

    #[test]
    fn tunes_imc_lambda_against_a_simulated_objective() {
        // Objective that runs a closed-loop simulation: ITAE of the nominal IMC loop plus a noise
        // penalty ~ 1/lambda: a trade-off with an interior optimum.
        use crate::analysis::{error_indices, Response};
        use crate::tf::Tf;
        let obj = |x: &[f64]| {
            let lam = x[0];
            let t = Tf::new(&[1.0], &[lam * lam, 2.0 * lam, 1.0]).unwrap();
            let (tt, y) = Response::Closed { t, delay: 0.0 }.step(0.05, 2000).unwrap();
            let e: Vec<f64> = y.iter().map(|v| 1.0 - v).collect();
            error_indices(&tt, &e).itae * 1e6 + 1e-4 / lam
        };
        let r = minimize(
            obj,
            &[1e-5],
            &[5e-3],
            &PsoOptions {
                particles: 12,
                iterations: 40,
                ..Default::default()
            },
        )
        .unwrap();
        // ITAE of 1/(λs+1)^2 is 3 λ^2: d/dλ (3e6 λ^2 + 1e-4/λ) = 0 -> λ = (1e-4/6e6)^(1/3).
        let expect = (1e-4f64 / 6e6).powf(1.0 / 3.0);
        assert!(
            (r.best[0] - expect).abs() / expect < 0.02,
            "{} vs {expect}",
            r.best[0]
        );
    }
}
