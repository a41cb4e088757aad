//! Random sampling of sweep parameters: the distributions (`uniform`, truncated or plain `normal`,
//! `choice`) and the seeded generator. Sample `i` depends only on the seed and `i`: its generator is
//! ChaCha8 (`rand_chacha`, a fixed algorithm) keyed by the seed (its 8 little-endian bytes, zero-padded
//! to 32) on stream `i`; each random parameter, in the order given, takes the next 64-bit word `x`,
//! turned into `u = (floor(x / 2^11) + 1/2) / 2^53` in (0, 1) and mapped by its inverse CDF. So the
//! table is the same on any job count or shard split, and another seed gives other samples.

use super::spec::param_err;
use crate::Error;
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use statrs::function::erf::{erfc, erfc_inv};

/// A distribution of a random sweep parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// Uniform on [low, high).
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound (> low).
        high: f64,
    },
    /// Normal of `mean` and standard deviation `sd`, optionally truncated to [low, high].
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (> 0).
        sd: f64,
        /// Truncation bounds (low < high), sampled exactly by the inverse CDF on the interval.
        bounds: Option<(f64, f64)>,
    },
    /// One of the items, each with probability 1/n.
    Choice(Vec<String>),
}

/// Probability below which a truncation interval is refused (the normal has almost no mass there).
const MIN_MASS: f64 = 1e-12;

/// The standard normal CDF.
fn phi(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

/// The standard normal quantile, `p` in (0, 1).
fn phi_inv(p: f64) -> f64 {
    -std::f64::consts::SQRT_2 * erfc_inv(2.0 * p)
}

impl Dist {
    /// A uniform distribution, checked (`arg` names it in errors).
    pub fn uniform(arg: &str, low: f64, high: f64) -> Result<Dist, Error> {
        if low >= high {
            return Err(param_err(arg, "uniform needs LOW < HIGH"));
        }
        Ok(Dist::Uniform { low, high })
    }

    /// A normal distribution, checked (`arg` names it in errors).
    pub fn normal(
        arg: &str,
        mean: f64,
        sd: f64,
        bounds: Option<(f64, f64)>,
    ) -> Result<Dist, Error> {
        if sd <= 0.0 {
            return Err(param_err(arg, "normal needs SD > 0"));
        }
        if let Some((lo, hi)) = bounds {
            if lo >= hi {
                return Err(param_err(arg, "a truncated normal needs LOW < HIGH"));
            }
            let mass = phi((hi - mean) / sd) - phi((lo - mean) / sd);
            if mass.is_nan() || mass < MIN_MASS {
                return Err(param_err(
                    arg,
                    format!("[{lo}, {hi}] holds a probability of {mass:e} of the normal: nothing to sample"),
                ));
            }
        }
        Ok(Dist::Normal { mean, sd, bounds })
    }

    /// The value for `u` in (0, 1) (the inverse CDF), as text: numbers in shortest round-trip form.
    pub fn at(&self, u: f64) -> String {
        match self {
            Dist::Uniform { low, high } => {
                // u < 1 but the product can round up to `high`: keep the sample below it
                let x = low + (high - low) * u;
                super::format_number(if x < *high { x } else { *low })
            }
            Dist::Normal { mean, sd, bounds } => {
                let z = match bounds {
                    None => phi_inv(u),
                    Some((lo, hi)) => {
                        let (za, zb) = ((lo - mean) / sd, (hi - mean) / sd);
                        if za > 0.0 {
                            // right tail: work with the upper tail probabilities (the precision of
                            // 1 - p), u still increasing with the value
                            let (qa, qb) = (phi(-za), phi(-zb));
                            -phi_inv(qa - u * (qa - qb))
                        } else {
                            let (pa, pb) = (phi(za), phi(zb));
                            phi_inv(pa + u * (pb - pa))
                        }
                    }
                };
                let mut x = mean + sd * z;
                if let Some((lo, hi)) = bounds {
                    // rounding in the quantile may step just outside: the bounds hold exactly
                    x = x.clamp(*lo, *hi);
                }
                super::format_number(x)
            }
            Dist::Choice(items) => {
                let k = ((u * items.len() as f64) as usize).min(items.len() - 1);
                items[k].clone()
            }
        }
    }
}

/// `--samples N --seed S`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sampling {
    /// Samples per grid point.
    pub samples: usize,
    /// The seed.
    pub seed: u64,
}

/// The uniform numbers of sample `i` under `seed`, one per random parameter (`count` of them).
pub fn uniforms(seed: u64, i: usize, count: usize) -> Vec<f64> {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    let mut rng = ChaCha8Rng::from_seed(key);
    rng.set_stream(i as u64);
    (0..count)
        .map(|_| ((rng.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64))
        .collect()
}

/// Sample `i` of the random distributions under `seed`, in order.
pub fn sample(dists: &[&Dist], seed: u64, i: usize) -> Vec<String> {
    let u = uniforms(seed, i, dists.len());
    dists.iter().zip(u).map(|(d, u)| d.at(u)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_depend_on_seed_and_index_only() {
        let a = uniforms(7, 3, 4);
        assert_eq!(a, uniforms(7, 3, 4));
        // the first words of a stream do not depend on how many are taken
        assert_eq!(a[..2], uniforms(7, 3, 2)[..]);
        assert_ne!(a, uniforms(8, 3, 4));
        assert_ne!(a, uniforms(7, 4, 4));
        assert!(a.iter().all(|u| *u > 0.0 && *u < 1.0));
    }

    #[test]
    fn normal_quantiles_and_truncation() {
        let n = Dist::normal("x", 10.0, 2.0, None).unwrap();
        let v: f64 = n.at(0.975).parse().unwrap();
        assert!((v - (10.0 + 2.0 * 1.959963984540054)).abs() < 1e-12, "{v}");
        assert_eq!(n.at(0.5), "10.0");
        let t = Dist::normal("x", 0.0, 1.0, Some((1.0, 2.0))).unwrap();
        // the median of the truncated normal on [1, 2]: Phi^-1((Phi(1) + Phi(2)) / 2) = 1.33644
        // (scipy.stats.truncnorm.median(1, 2) = 1.336440347745247)
        let m: f64 = t.at(0.5).parse().unwrap();
        let want = phi_inv((phi(1.0) + phi(2.0)) / 2.0);
        assert!(
            (m - want).abs() < 1e-12 && (m - 1.336440347745247).abs() < 1e-9,
            "{m}"
        );
        for k in 1..1000 {
            let u = k as f64 / 1000.0;
            let x: f64 = t.at(u).parse().unwrap();
            assert!((1.0..=2.0).contains(&x), "{u}: {x}");
        }
        // far right tail: mirrored, still inside
        let r = Dist::normal("x", 0.0, 1.0, Some((6.0, 7.0))).unwrap();
        let x: f64 = r.at(0.25).parse().unwrap();
        // scipy.stats.truncnorm.ppf(0.25, 6, 7) = 6.046471793973996
        assert!((x - 6.046471793973996).abs() < 1e-9, "{x}");
    }

    #[test]
    fn uniform_and_choice() {
        let u = Dist::uniform("x", 2.0, 4.0).unwrap();
        assert_eq!(u.at(0.25), "2.5");
        let c = Dist::Choice(vec!["a".into(), "b".into(), "c".into()]);
        assert_eq!([c.at(0.1), c.at(0.5), c.at(0.99)], ["a", "b", "c"]);
    }
}
