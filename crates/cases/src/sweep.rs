//! Parameter sweeps: `KEY=SPEC` parsing, full-grid expansion in a fixed order, interleaved shards, and the
//! result table (CSV/JSON text, parsed back for `--resume` and `merge`). Running the cases is the caller's.
//!
//! SPEC is `start:stop:count` (linear, both ends included), `log:start:stop:count` (logarithmic) or a
//! list `a,b,c` (numbers or strings). Several parameters form a full grid in which the first parameter
//! varies slowest; run `i` of the grid is the same run whatever the shard, job count or completion order.

use std::fmt;

/// What can be wrong with a sweep argument or a result table.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// A `--param KEY=SPEC` that cannot be parsed.
    #[error("--param {arg}: {message}")]
    Param {
        /// The argument as given.
        arg: String,
        /// What is wrong.
        message: String,
    },
    /// A `--shard K/N` that cannot be parsed.
    #[error("--shard {arg}: {message}")]
    Shard {
        /// The argument as given.
        arg: String,
        /// What is wrong.
        message: String,
    },
    /// A result table that does not fit the sweep (resume, merge).
    #[error("{file}: {message}")]
    Table {
        /// The table's file name.
        file: String,
        /// What is wrong.
        message: String,
    },
}

/// One swept parameter: its dotted key and its values, as the text given to `--set KEY=VALUE`.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// The dotted case key, e.g. `fault.resistance`.
    pub key: String,
    /// The values in sweep order, as TOML value text (`0.66`, `"imc"` is written `imc`).
    pub values: Vec<String>,
}

fn param_err(arg: &str, message: impl Into<String>) -> SweepError {
    SweepError::Param {
        arg: arg.to_string(),
        message: message.into(),
    }
}

fn number(arg: &str, what: &str, text: &str) -> Result<f64, SweepError> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| param_err(arg, format!("{what} `{text}` is not a number")))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(param_err(arg, format!("{what} `{text}` is not finite")))
    }
}

fn count(arg: &str, text: &str) -> Result<usize, SweepError> {
    let n: usize = text
        .trim()
        .parse()
        .map_err(|_| param_err(arg, format!("count `{text}` is not a whole number")))?;
    if n == 0 {
        return Err(param_err(arg, "count must be at least 1"));
    }
    if n > 100_000 {
        return Err(param_err(
            arg,
            format!("count {n} is more than 100000 runs"),
        ));
    }
    Ok(n)
}

/// Format a swept number so that it reads back to the same `f64` (shortest round-trip form).
pub fn format_number(v: f64) -> String {
    let s = format!("{v}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

/// Parse `KEY=SPEC`.
pub fn parse_param(arg: &str) -> Result<Param, SweepError> {
    let (key, spec) = arg
        .split_once('=')
        .ok_or_else(|| param_err(arg, "expected KEY=SPEC"))?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
        return Err(param_err(arg, format!("bad key `{key}`")));
    }
    let spec = spec.trim();
    if spec.is_empty() {
        return Err(param_err(
            arg,
            "empty SPEC (expected start:stop:count, log:start:stop:count or a,b,c)",
        ));
    }
    let parts: Vec<&str> = spec.split(':').collect();
    let values = match parts.as_slice() {
        [start, stop, n] => {
            let (a, b, n) = (number(arg, "start", start)?, number(arg, "stop", stop)?, count(arg, n)?);
            if n == 1 {
                if a != b {
                    return Err(param_err(arg, "a count of 1 needs start = stop"));
                }
                vec![format_number(a)]
            } else {
                (0..n).map(|i| format_number(a + (b - a) * i as f64 / (n - 1) as f64)).collect()
            }
        }
        ["log", start, stop, n] => {
            let (a, b, n) = (number(arg, "start", start)?, number(arg, "stop", stop)?, count(arg, n)?);
            if a <= 0.0 || b <= 0.0 {
                return Err(param_err(arg, "a log sweep needs start and stop > 0"));
            }
            if n == 1 {
                if a != b {
                    return Err(param_err(arg, "a count of 1 needs start = stop"));
                }
                vec![format_number(a)]
            } else {
                let (la, lb) = (a.log10(), b.log10());
                (0..n)
                    .map(|i| match i {
                        0 => format_number(a),
                        i if i == n - 1 => format_number(b),
                        i => format_number(10f64.powf(la + (lb - la) * i as f64 / (n - 1) as f64)),
                    })
                    .collect()
            }
        }
        [_] => {
            let items: Vec<String> = spec.split(',').map(|s| s.trim().to_string()).collect();
            if items.iter().any(String::is_empty) {
                return Err(param_err(arg, "empty item in list"));
            }
            items
        }
        _ => {
            return Err(param_err(
                arg,
                format!("cannot read SPEC `{spec}` (expected start:stop:count, log:start:stop:count or a,b,c)"),
            ))
        }
    };
    Ok(Param {
        key: key.to_string(),
        values,
    })
}

/// The full grid: one entry per run, each a list of (key, value) in parameter order; the first parameter
/// varies slowest. Duplicate keys are an error.
pub fn grid(params: &[Param]) -> Result<Vec<Vec<(String, String)>>, SweepError> {
    for (i, p) in params.iter().enumerate() {
        if params[..i].iter().any(|q| q.key == p.key) {
            return Err(param_err(&p.key, "this key is swept twice"));
        }
    }
    let total: usize = params.iter().map(|p| p.values.len()).product();
    if total > 1_000_000 {
        return Err(param_err(
            &params[0].key,
            format!("the grid has {total} runs, more than 1000000"),
        ));
    }
    let mut runs = Vec::with_capacity(total);
    for mut i in 0..total {
        let mut row = vec![(String::new(), String::new()); params.len()];
        for (j, p) in params.iter().enumerate().rev() {
            let n = p.values.len();
            row[j] = (p.key.clone(), p.values[i % n].clone());
            i /= n;
        }
        runs.push(row);
    }
    Ok(runs)
}

/// The K-th of N interleaved slices of a sweep (K is 1-based): run `i` belongs to shard `i % N + 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based index of this shard.
    pub k: usize,
    /// Number of shards.
    pub n: usize,
}

impl Shard {
    /// Parse `K/N` with 1 <= K <= N.
    pub fn parse(arg: &str) -> Result<Shard, SweepError> {
        let err = |m: &str| SweepError::Shard {
            arg: arg.to_string(),
            message: m.to_string(),
        };
        let (k, n) = arg
            .split_once('/')
            .ok_or_else(|| err("expected K/N, e.g. 1/4"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| err("K is not a whole number"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| err("N is not a whole number"))?;
        if n == 0 || k == 0 || k > n {
            return Err(err("need 1 <= K <= N"));
        }
        Ok(Shard { k, n })
    }

    /// Whether grid run `index` belongs to this shard.
    pub fn contains(&self, index: usize) -> bool {
        index % self.n == self.k - 1
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_log_and_list_specs() {
        let p = parse_param("fault.resistance=0:1:5").unwrap();
        assert_eq!(p.key, "fault.resistance");
        assert_eq!(p.values, ["0.0", "0.25", "0.5", "0.75", "1.0"]);
        let p = parse_param("controller.lambda=log:1e-4:1e-2:3").unwrap();
        assert_eq!(p.values, ["0.0001", "0.001", "0.01"]);
        let p = parse_param("controller.kind=pi, imc").unwrap();
        assert_eq!(p.values, ["pi", "imc"]);
        let p = parse_param("dvr.vdc=1800").unwrap();
        assert_eq!(p.values, ["1800"]);
    }

    #[test]
    fn bad_specs_name_the_argument() {
        for bad in [
            "fault.resistance",
            "=1:2:3",
            "a..b=1",
            "x=1:2:0",
            "x=a:2:3",
            "x=log:0:1:3",
            "x=1:2:3:4",
            "x=1,,2",
            "x=",
            "x=1:2:1",
            "x=1:inf:2",
        ] {
            let e = parse_param(bad).unwrap_err().to_string();
            assert!(e.starts_with(&format!("--param {bad}:")), "{bad}: {e}");
        }
    }

    #[test]
    fn grid_order_is_row_major_first_slowest() {
        let a = parse_param("a=1,2").unwrap();
        let b = parse_param("b=x,y,z").unwrap();
        let g = grid(&[a.clone(), b]).unwrap();
        let flat: Vec<String> = g.iter().map(|r| format!("{}{}", r[0].1, r[1].1)).collect();
        assert_eq!(flat, ["1x", "1y", "1z", "2x", "2y", "2z"]);
        assert_eq!(
            grid(&[a.clone(), a]).unwrap_err().to_string(),
            "--param a: this key is swept twice"
        );
    }

    #[test]
    fn shards_partition_the_grid() {
        let shards: Vec<Shard> = (1..=3)
            .map(|k| Shard::parse(&format!("{k}/3")).unwrap())
            .collect();
        for i in 0..10 {
            assert_eq!(shards.iter().filter(|s| s.contains(i)).count(), 1);
        }
        for bad in ["0/3", "4/3", "1", "a/b", "1/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }
}
