//! `KEY=SPEC` parsing: grid specs (`start:stop:count`, `log:start:stop:count`, `a,b,c`) and random
//! specs (`uniform:LOW:HIGH`, `normal:MEAN:SD[:LOW:HIGH]`, `choice:a,b,c`), and the full grid of the
//! grid parameters (first parameter slowest).

use super::random::Dist;
use crate::Error;

/// What a swept parameter takes: a list of grid values, or a distribution to draw samples from.
#[derive(Debug, Clone, PartialEq)]
pub enum Spec {
    /// Grid values in sweep order, as text (`0.66`, `imc`).
    Grid(Vec<String>),
    /// A distribution (needs `--samples`).
    Random(Dist),
}

/// One swept parameter: its key and what it takes.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// The key: a dotted case key (`fault.resistance`) or a netlist's top-level `.param` name.
    pub key: String,
    /// Grid values or distribution.
    pub spec: Spec,
    /// The argument as given (for messages).
    pub arg: String,
}

impl Param {
    /// Whether the parameter is drawn at random.
    pub fn is_random(&self) -> bool {
        matches!(self.spec, Spec::Random(_))
    }

    /// Rewrite every value (grid values, choice items) as the shortest round-trip text of the number
    /// `parse` reads from it (netlist parameters are numbers); a value it cannot read is an error.
    pub fn numeric(mut self, parse: impl Fn(&str) -> Option<f64>) -> Result<Param, Error> {
        let arg = self.arg.clone();
        let fix = |items: &mut Vec<String>| -> Result<(), Error> {
            for v in items.iter_mut() {
                match parse(v).filter(|x| x.is_finite()) {
                    Some(x) => *v = super::format_number(x),
                    None => {
                        return Err(param_err(
                            &arg,
                            format!("`{v}` is not a number (netlist parameters are numbers)"),
                        ))
                    }
                }
            }
            Ok(())
        };
        match &mut self.spec {
            Spec::Grid(v) => fix(v)?,
            Spec::Random(Dist::Choice(v)) => fix(v)?,
            Spec::Random(_) => {}
        }
        Ok(self)
    }
}

pub(crate) fn param_err(arg: &str, message: impl Into<String>) -> Error {
    Error::SweepParam {
        arg: arg.to_string(),
        message: message.into(),
    }
}

pub(crate) fn number(arg: &str, what: &str, text: &str) -> Result<f64, Error> {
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

fn count(arg: &str, text: &str) -> Result<usize, Error> {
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

fn list(arg: &str, text: &str) -> Result<Vec<String>, Error> {
    let items: Vec<String> = text.split(',').map(|s| s.trim().to_string()).collect();
    if items.iter().any(String::is_empty) {
        return Err(param_err(arg, "empty item in list"));
    }
    Ok(items)
}

const EXPECTED: &str = "expected start:stop:count, log:start:stop:count, a,b,c, uniform:LOW:HIGH, \
                        normal:MEAN:SD, normal:MEAN:SD:LOW:HIGH or choice:a,b,c";

/// Parse `KEY=SPEC`.
pub fn parse_param(arg: &str) -> Result<Param, Error> {
    use super::format_number;
    let (key, spec) = arg
        .split_once('=')
        .ok_or_else(|| param_err(arg, "expected KEY=SPEC"))?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
        return Err(param_err(arg, format!("bad key `{key}`")));
    }
    let spec = spec.trim();
    if spec.is_empty() {
        return Err(param_err(arg, format!("empty SPEC ({EXPECTED})")));
    }
    let parts: Vec<&str> = spec.split(':').collect();
    let lin = |a: f64, b: f64, n: usize| -> Result<Vec<String>, Error> {
        if n == 1 {
            if a != b {
                return Err(param_err(arg, "a count of 1 needs start = stop"));
            }
            return Ok(vec![format_number(a)]);
        }
        Ok((0..n)
            .map(|i| format_number(a + (b - a) * i as f64 / (n - 1) as f64))
            .collect())
    };
    let spec = match parts.as_slice() {
        ["uniform", lo, hi] => {
            let (low, high) = (number(arg, "LOW", lo)?, number(arg, "HIGH", hi)?);
            Spec::Random(Dist::uniform(arg, low, high)?)
        }
        ["normal", m, sd] => Spec::Random(Dist::normal(
            arg,
            number(arg, "MEAN", m)?,
            number(arg, "SD", sd)?,
            None,
        )?),
        ["normal", m, sd, lo, hi] => Spec::Random(Dist::normal(
            arg,
            number(arg, "MEAN", m)?,
            number(arg, "SD", sd)?,
            Some((number(arg, "LOW", lo)?, number(arg, "HIGH", hi)?)),
        )?),
        ["choice", items] => Spec::Random(Dist::Choice(list(arg, items)?)),
        ["uniform" | "normal" | "choice", ..] => {
            return Err(param_err(
                arg,
                format!("cannot read SPEC `{spec}` ({EXPECTED})"),
            ))
        }
        [start, stop, n] => {
            let (a, b, n) = (
                number(arg, "start", start)?,
                number(arg, "stop", stop)?,
                count(arg, n)?,
            );
            Spec::Grid(lin(a, b, n)?)
        }
        ["log", start, stop, n] => {
            let (a, b, n) = (
                number(arg, "start", start)?,
                number(arg, "stop", stop)?,
                count(arg, n)?,
            );
            if a <= 0.0 || b <= 0.0 {
                return Err(param_err(arg, "a log sweep needs start and stop > 0"));
            }
            if n == 1 {
                Spec::Grid(lin(a, b, 1)?)
            } else {
                let (la, lb) = (a.log10(), b.log10());
                Spec::Grid(
                    (0..n)
                        .map(|i| match i {
                            0 => format_number(a),
                            i if i == n - 1 => format_number(b),
                            i => format_number(
                                10f64.powf(la + (lb - la) * i as f64 / (n - 1) as f64),
                            ),
                        })
                        .collect(),
                )
            }
        }
        [_] => Spec::Grid(list(arg, spec)?),
        _ => {
            return Err(param_err(
                arg,
                format!("cannot read SPEC `{spec}` ({EXPECTED})"),
            ))
        }
    };
    Ok(Param {
        key: key.to_string(),
        spec,
        arg: arg.to_string(),
    })
}

/// Most runs of a sweep (the product of the grid parameters' value counts and the samples).
pub const MAX_GRID_RUNS: usize = 1_000_000;

/// Refuse a key swept twice.
pub(crate) fn unique(params: &[Param]) -> Result<(), Error> {
    for (i, p) in params.iter().enumerate() {
        if params[..i].iter().any(|q| q.key == p.key) {
            return Err(param_err(&p.key, "this key is swept twice"));
        }
    }
    Ok(())
}

/// The full grid of the grid parameters (random ones are skipped): one entry per grid point, each a
/// list of (key, value) in parameter order; the first parameter varies slowest. Duplicate keys are
/// an error, and so is a grid of more than `limit` points.
pub fn grid(params: &[Param]) -> Result<Vec<Vec<(String, String)>>, Error> {
    grid_limited(params, MAX_GRID_RUNS)
}

pub(crate) fn grid_limited(
    params: &[Param],
    limit: usize,
) -> Result<Vec<Vec<(String, String)>>, Error> {
    unique(params)?;
    let grid: Vec<(&str, &[String])> = params
        .iter()
        .filter_map(|p| match &p.spec {
            Spec::Grid(v) => Some((p.key.as_str(), v.as_slice())),
            Spec::Random(_) => None,
        })
        .collect();
    // Checked product, refused as soon as it passes the limit (so it can neither wrap nor overflow).
    let mut total: usize = 1;
    for (key, values) in &grid {
        total = match total.checked_mul(values.len()) {
            Some(t) if t <= limit => t,
            _ => {
                let what = if limit == MAX_GRID_RUNS {
                    "the grid"
                } else {
                    "the grid times --samples"
                };
                return Err(param_err(
                    key,
                    format!("{what} has more than {MAX_GRID_RUNS} runs"),
                ));
            }
        };
    }
    let mut runs = Vec::with_capacity(total);
    for mut i in 0..total {
        let mut row = vec![(String::new(), String::new()); grid.len()];
        for (j, (key, values)) in grid.iter().enumerate().rev() {
            let n = values.len();
            row[j] = (key.to_string(), values[i % n].clone());
            i /= n;
        }
        runs.push(row);
    }
    Ok(runs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(p: &Param) -> &[String] {
        match &p.spec {
            Spec::Grid(v) => v,
            Spec::Random(_) => panic!("random"),
        }
    }

    #[test]
    fn linear_log_and_list_specs() {
        let p = parse_param("fault.resistance=0:1:5").unwrap();
        assert_eq!(p.key, "fault.resistance");
        assert_eq!(values(&p), ["0.0", "0.25", "0.5", "0.75", "1.0"]);
        let p = parse_param("controller.lambda=log:1e-4:1e-2:3").unwrap();
        assert_eq!(values(&p), ["0.0001", "0.001", "0.01"]);
        let p = parse_param("controller.kind=pi, imc").unwrap();
        assert_eq!(values(&p), ["pi", "imc"]);
        let p = parse_param("dvr.vdc=1800").unwrap();
        assert_eq!(values(&p), ["1800"]);
    }

    #[test]
    fn random_specs() {
        let p = parse_param("ta=uniform:0.005:0.025").unwrap();
        assert_eq!(
            p.spec,
            Spec::Random(Dist::Uniform {
                low: 0.005,
                high: 0.025
            })
        );
        assert!(parse_param("d=normal:0:1e-3").unwrap().is_random());
        assert!(parse_param("d=normal:0:1e-3:-3e-3:3e-3")
            .unwrap()
            .is_random());
        let p = parse_param("k=choice:pi,imc").unwrap();
        assert_eq!(
            p.spec,
            Spec::Random(Dist::Choice(vec!["pi".into(), "imc".into()]))
        );
        let n = parse_param("r=1k,2.5")
            .unwrap()
            .numeric(emt_netlist::parse_number);
        assert_eq!(values(&n.unwrap()), ["1000.0", "2.5"]);
        let e = parse_param("r=1,x")
            .unwrap()
            .numeric(emt_netlist::parse_number);
        assert!(e.unwrap_err().to_string().contains("`x` is not a number"));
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
            "x=uniform:1",
            "x=uniform:2:1",
            "x=uniform:a:1",
            "x=normal:0:0",
            "x=normal:0:-1",
            "x=normal:0:1:1:1",
            "x=normal:0:1:2",
            "x=normal:0:1:40:50",
            "x=choice:",
            "x=choice:a,,b",
        ] {
            let e = parse_param(bad).unwrap_err().to_string();
            assert!(e.starts_with(&format!("--param {bad}:")), "{bad}: {e}");
        }
    }

    #[test]
    fn grid_order_is_row_major_first_slowest() {
        let a = parse_param("a=1,2").unwrap();
        let b = parse_param("b=x,y,z").unwrap();
        let r = parse_param("r=uniform:0:1").unwrap();
        let g = grid(&[a.clone(), r, b]).unwrap();
        let flat: Vec<String> = g.iter().map(|r| format!("{}{}", r[0].1, r[1].1)).collect();
        assert_eq!(flat, ["1x", "1y", "1z", "2x", "2y", "2z"]);
        assert_eq!(
            grid(&[a.clone(), a]).unwrap_err().to_string(),
            "--param a: this key is swept twice"
        );
    }
}
