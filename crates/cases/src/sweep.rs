//! Parameter sweeps: `KEY=SPEC` parsing, full-grid expansion in a fixed order, interleaved shards, and the
//! result table (CSV/JSON text, parsed back for `--resume` and `merge`). Running the cases is the caller's.
//!
//! SPEC is `start:stop:count` (linear, both ends included), `log:start:stop:count` (logarithmic) or a
//! list `a,b,c` (numbers or strings). Several parameters form a full grid in which the first parameter
//! varies slowest; run `i` of the grid is the same run whatever the shard, job count or completion order.

use crate::Error;
use std::fmt;

/// One swept parameter: its dotted key and its values, as the text given to `--set KEY=VALUE`.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// The dotted case key, e.g. `fault.resistance`.
    pub key: String,
    /// The values in sweep order, as TOML value text (`0.66`, `"imc"` is written `imc`).
    pub values: Vec<String>,
}

fn param_err(arg: &str, message: impl Into<String>) -> Error {
    Error::SweepParam {
        arg: arg.to_string(),
        message: message.into(),
    }
}

fn number(arg: &str, what: &str, text: &str) -> Result<f64, Error> {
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

/// Format a swept number so that it reads back to the same `f64`: the shortest round-trip text of
/// the waveform CSV files (`emt_analysis::format_number`; `nan`, `inf`, `-inf`).
pub fn format_number(v: f64) -> String {
    emt_analysis::format_number(v)
}

/// Parse `KEY=SPEC`.
pub fn parse_param(arg: &str) -> Result<Param, Error> {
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

/// Most runs of a sweep grid (the product of the parameters' value counts).
pub const MAX_GRID_RUNS: usize = 1_000_000;

/// The full grid: one entry per run, each a list of (key, value) in parameter order; the first parameter
/// varies slowest. Duplicate keys are an error.
pub fn grid(params: &[Param]) -> Result<Vec<Vec<(String, String)>>, Error> {
    for (i, p) in params.iter().enumerate() {
        if params[..i].iter().any(|q| q.key == p.key) {
            return Err(param_err(&p.key, "this key is swept twice"));
        }
    }
    // Checked product, refused as soon as it passes the limit (so it can neither wrap nor overflow).
    let mut total: usize = 1;
    for p in params {
        total = match total.checked_mul(p.values.len()) {
            Some(t) if t <= MAX_GRID_RUNS => t,
            _ => {
                return Err(param_err(
                    &p.key,
                    format!("the grid has more than {MAX_GRID_RUNS} runs"),
                ))
            }
        };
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
    pub fn parse(arg: &str) -> Result<Shard, Error> {
        let err = |m: &str| Error::SweepShard {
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

/// The case with one grid point's values applied as `--set` overrides.
pub fn with_point(
    base: &crate::case::CaseFile,
    point: &[(String, String)],
) -> Result<crate::case::CaseFile, crate::Error> {
    let sets: Vec<String> = point.iter().map(|(k, v)| format!("{k}={v}")).collect();
    base.clone().with_overrides(&sets)
}

/// One isolated run of the grid point `point` of a sweep of `base`: its metrics, or its error (a
/// panic included) as a message. A sweep keeps metrics, never waveforms. `go` is polled during the
/// run (about every 10 ms of simulated time); its `false` stops the run there (the metrics are then
/// those of a partial run, `passed` false: for a caller that drops the row, e.g. on Ctrl-C).
pub fn run_point(
    base: &crate::case::CaseFile,
    point: &[(String, String)],
    go: &dyn Fn() -> bool,
) -> RunRow {
    let params: Vec<String> = point.iter().map(|(_, v)| v.clone()).collect();
    let t0 = std::time::Instant::now();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(
        || -> Result<RunMetrics, String> {
            let file = with_point(base, point).map_err(|e| e.to_string())?;
            let case = crate::dvr::load(&file).map_err(|e| e.to_string())?;
            // a sweep keeps metrics, never waveforms: hold at most a couple of rows in memory
            let opts = crate::dvr::RunOptions {
                progress: &mut |_| go(),
                stream: &mut [],
                keep_rows: 2,
                profile: false,
            };
            let out = crate::dvr::run_with(&file.name, &case, opts).map_err(|e| e.to_string())?;
            let s = out.summary;
            Ok(RunMetrics {
                thd_percent: s.thd_percent,
                fundamental_pu: s.fundamental_pu,
                load_voltage_pu: s.load_voltage_pu,
                pcc_voltage_pu: s.pcc_voltage_pu,
                response_time_ms: s.response_time_ms,
                itic_margin_pu: crate::dvr::itic::worst(&s.itic_events)
                    .map(|e| e.margin_pu)
                    .filter(|m| m.is_finite()),
                passed: s.passed,
            })
        },
    ))
    .unwrap_or_else(|p| {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
        Err(format!(
            "internal error (panic): {}",
            msg.unwrap_or_default()
        ))
    });
    RunRow {
        params,
        outcome,
        wall_time_s: t0.elapsed().as_secs_f64(),
    }
}

/// The metric columns of a sweep table, after the parameter columns, in this order.
pub const METRIC_COLUMNS: [&str; 10] = [
    "thd_percent",
    "fundamental_pu",
    "load_voltage_pu",
    "pcc_voltage_pu",
    "response_time_ms",
    "itic_margin_pu",
    "passed",
    "status",
    "error",
    "wall_time_s",
];

/// The metrics of one finished run (what a sweep keeps; never the waveforms).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunMetrics {
    /// Largest load-voltage THD of the three phases, %.
    pub thd_percent: f64,
    /// Fundamental of the load voltage in the THD window, pu of nominal.
    pub fundamental_pu: f64,
    /// Load voltage (fundamental during the window), pu.
    pub load_voltage_pu: f64,
    /// PCC voltage (fundamental during the window), pu.
    pub pcc_voltage_pu: f64,
    /// Response time, ms (`None` when the voltage never recovers).
    pub response_time_ms: Option<f64>,
    /// The worst ITI (CBEMA) margin of the load voltage's excursions after the start-up, pu (negative:
    /// outside the curve); `None` when no excursion is one the curve limits (none, or only sags
    /// shorter than 20 ms).
    pub itic_margin_pu: Option<f64>,
    /// Whether every acceptance criterion passed.
    pub passed: bool,
}

/// One row of a sweep table.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRow {
    /// Parameter values in parameter order (as given to `--set`).
    pub params: Vec<String>,
    /// The metrics, or the error message of a failed run.
    pub outcome: Result<RunMetrics, String>,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
}

fn opt_num(v: Option<f64>) -> String {
    v.map(format_number).unwrap_or_default()
}

/// The CSV header for these parameter keys.
pub fn csv_header(keys: &[String]) -> Vec<String> {
    keys.iter()
        .cloned()
        .chain(METRIC_COLUMNS.iter().map(|c| c.to_string()))
        .collect()
}

/// The CSV text of a sweep table (header, then one line per row in the order given). Numbers are written
/// in shortest round-trip form, so a table read back and written again is byte-identical.
pub fn to_csv(keys: &[String], rows: &[RunRow]) -> String {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    // Writing to a Vec cannot fail.
    let _ = w.write_record(csv_header(keys));
    for r in rows {
        let mut rec: Vec<String> = r.params.clone();
        match &r.outcome {
            Ok(m) => rec.extend([
                format_number(m.thd_percent),
                format_number(m.fundamental_pu),
                format_number(m.load_voltage_pu),
                format_number(m.pcc_voltage_pu),
                opt_num(m.response_time_ms),
                opt_num(m.itic_margin_pu),
                m.passed.to_string(),
                "ok".into(),
                String::new(),
            ]),
            Err(e) => rec.extend(
                ["", "", "", "", "", "", "false", "error"]
                    .map(String::from)
                    .into_iter()
                    .chain([e.clone()]),
            ),
        }
        rec.push(format_number(r.wall_time_s));
        let _ = w.write_record(&rec);
    }
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

/// The JSON text of a sweep table: a list of objects with the same fields as the CSV columns.
pub fn to_json(keys: &[String], rows: &[RunRow]) -> String {
    let list: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            let mut o = serde_json::Map::new();
            for (k, v) in keys.iter().zip(&r.params) {
                let val = v
                    .parse::<f64>()
                    .ok()
                    .and_then(serde_json::Number::from_f64)
                    .map_or_else(
                        || serde_json::Value::String(v.clone()),
                        serde_json::Value::Number,
                    );
                o.insert(k.clone(), val);
            }
            let num = |x: f64| {
                serde_json::Number::from_f64(x)
                    .map_or(serde_json::Value::Null, serde_json::Value::Number)
            };
            match &r.outcome {
                Ok(m) => {
                    o.insert("thd_percent".into(), num(m.thd_percent));
                    o.insert("fundamental_pu".into(), num(m.fundamental_pu));
                    o.insert("load_voltage_pu".into(), num(m.load_voltage_pu));
                    o.insert("pcc_voltage_pu".into(), num(m.pcc_voltage_pu));
                    o.insert(
                        "response_time_ms".into(),
                        m.response_time_ms.map_or(serde_json::Value::Null, num),
                    );
                    o.insert(
                        "itic_margin_pu".into(),
                        m.itic_margin_pu.map_or(serde_json::Value::Null, num),
                    );
                    o.insert("passed".into(), m.passed.into());
                    o.insert("status".into(), "ok".into());
                    o.insert("error".into(), serde_json::Value::Null);
                }
                Err(e) => {
                    for k in [
                        "thd_percent",
                        "fundamental_pu",
                        "load_voltage_pu",
                        "pcc_voltage_pu",
                        "response_time_ms",
                        "itic_margin_pu",
                    ] {
                        o.insert(k.into(), serde_json::Value::Null);
                    }
                    o.insert("passed".into(), false.into());
                    o.insert("status".into(), "error".into());
                    o.insert("error".into(), e.clone().into());
                }
            }
            o.insert("wall_time_s".into(), num(r.wall_time_s));
            serde_json::Value::Object(o)
        })
        .collect();
    let mut s = serde_json::to_string_pretty(&list).unwrap_or_else(|_| "[]".into());
    s.push('\n');
    s
}

/// Parse a sweep table written by [`to_csv`] with these parameter keys (for `--resume` and `merge`).
pub fn from_csv(file: &str, keys: &[String], text: &str) -> Result<Vec<RunRow>, Error> {
    let err = |m: String| Error::SweepTable {
        file: file.to_string(),
        message: m,
    };
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let header: Vec<String> = r
        .headers()
        .map_err(|e| err(e.to_string()))?
        .iter()
        .map(String::from)
        .collect();
    let want = csv_header(keys);
    if header != want {
        return Err(err(format!(
            "header `{}` does not match this sweep's `{}`",
            header.join(","),
            want.join(",")
        )));
    }
    let np = keys.len();
    let mut rows = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| err(e.to_string()))?;
        let line = i + 2;
        let f = |j: usize| rec.get(np + j).unwrap_or("");
        let num = |j: usize| -> Result<f64, Error> {
            f(j).parse().map_err(|_| {
                err(format!(
                    "line {line}: `{}` in column {} is not a number",
                    f(j),
                    want[np + j]
                ))
            })
        };
        let opt = |j: usize| -> Result<Option<f64>, Error> {
            if f(j).is_empty() {
                Ok(None)
            } else {
                num(j).map(Some)
            }
        };
        let outcome = match f(7) {
            "ok" => Ok(RunMetrics {
                thd_percent: num(0)?,
                fundamental_pu: num(1)?,
                load_voltage_pu: num(2)?,
                pcc_voltage_pu: num(3)?,
                response_time_ms: opt(4)?,
                itic_margin_pu: opt(5)?,
                passed: f(6) == "true",
            }),
            "error" => Err(f(8).to_string()),
            other => return Err(err(format!("line {line}: unknown status `{other}`"))),
        };
        rows.push(RunRow {
            params: (0..np)
                .map(|j| rec.get(j).unwrap_or("").to_string())
                .collect(),
            outcome,
            wall_time_s: num(9)?,
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod table_tests {
    use super::*;

    fn rows() -> Vec<RunRow> {
        vec![
            RunRow {
                params: vec!["0.66".into(), "imc".into()],
                outcome: Ok(RunMetrics {
                    thd_percent: 1.2345678901234,
                    fundamental_pu: 0.99,
                    load_voltage_pu: 0.99,
                    pcc_voltage_pu: 0.51,
                    response_time_ms: Some(2.5),
                    itic_margin_pu: Some(-0.125),
                    passed: true,
                }),
                wall_time_s: 1.5,
            },
            RunRow {
                params: vec!["0.001".into(), "pi".into()],
                outcome: Err("singular matrix, \"node x\"".into()),
                wall_time_s: 0.1,
            },
        ]
    }

    #[test]
    fn csv_round_trip_is_exact() {
        let keys = vec![
            "fault.resistance".to_string(),
            "controller.kind".to_string(),
        ];
        let text = to_csv(&keys, &rows());
        assert!(text.starts_with("fault.resistance,controller.kind,thd_percent,fundamental_pu,load_voltage_pu,pcc_voltage_pu,response_time_ms,itic_margin_pu,passed,status,error,wall_time_s\n"), "{text}");
        let back = from_csv("sweep.csv", &keys, &text).unwrap();
        assert_eq!(back, rows());
        assert_eq!(to_csv(&keys, &back), text);
        let e = from_csv("sweep.csv", &keys[..1], &text)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("sweep.csv: header"), "{e}");
    }

    #[test]
    fn json_has_the_fields() {
        let keys = vec![
            "fault.resistance".to_string(),
            "controller.kind".to_string(),
        ];
        let v: serde_json::Value = serde_json::from_str(&to_json(&keys, &rows())).unwrap();
        assert_eq!(v[0]["fault.resistance"], 0.66);
        assert_eq!(v[0]["controller.kind"], "imc");
        assert_eq!(v[1]["status"], "error");
        assert_eq!(v[1]["thd_percent"], serde_json::Value::Null);
    }
}
