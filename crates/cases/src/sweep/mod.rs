//! Parameter sweeps: `KEY=SPEC` parsing (grid and random specs), the runs of a sweep in a fixed order
//! (the full grid of the grid parameters, first parameter slowest, times the samples of the random
//! ones), interleaved shards, the result table (CSV/JSON text, parsed back for `--resume` and
//! `merge`) and the statistics of random sweeps. Running the cases or netlists is the caller's.
//!
//! Grid SPECs: `start:stop:count` (linear, both ends included), `log:start:stop:count` (logarithmic)
//! or a list `a,b,c` (numbers or strings). Random SPECs (with `--samples N --seed S`):
//! `uniform:LOW:HIGH`, `normal:MEAN:SD`, `normal:MEAN:SD:LOW:HIGH` (truncated to [LOW, HIGH]),
//! `choice:a,b,c`. Run `g * N + i` is sample `i` at grid point `g`; sample `i` depends only on the
//! seed and `i` (`random`), so every grid point sees the same N random draws, and run `k` of a sweep is
//! the same run whatever the shard, job count or completion order.

mod random;
pub mod runner;
mod spec;
mod stats;
mod table;

pub use random::{sample, uniforms, Dist, Sampling};
pub use spec::{grid, parse_param, Param, Spec, MAX_GRID_RUNS};
pub use stats::{quantile, summarise, Group, Summary, QUANTILE_DEFINITION};
pub use table::{
    from_csv, split_layout, to_csv, to_json, Cell, Columns, Layout, Row, LAYOUT_MARK, TAIL_COLUMNS,
};

use crate::Error;
use std::fmt;

/// Format a swept number so that it reads back to the same `f64`: the shortest round-trip text of
/// the waveform CSV files (`emt_analysis::format_number`; `nan`, `inf`, `-inf`).
pub fn format_number(v: f64) -> String {
    emt_analysis::format_number(v)
}

/// The name of the sample-index column of a random sweep (its first column).
pub const SAMPLE_COLUMN: &str = "sample";

/// The runs of a sweep: the parameter columns, each run's values in column order, and the layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Runs {
    /// Parameter columns: `sample` (random sweeps), then the parameters in the order given.
    pub columns: Vec<String>,
    /// Each run's parameter values, in column order; run order is table order.
    pub points: Vec<Vec<String>>,
    /// The layout line of the tables.
    pub layout: Layout,
}

impl Runs {
    /// Run `k` as (key, value) pairs of the parameters (the `sample` index left out).
    pub fn point(&self, k: usize) -> Vec<(String, String)> {
        let skip = usize::from(self.layout.sampling.is_some());
        self.columns
            .iter()
            .zip(&self.points[k])
            .skip(skip)
            .map(|(c, v)| (c.clone(), v.clone()))
            .collect()
    }
}

fn samples_err(message: impl Into<String>) -> Error {
    Error::SweepSamples {
        message: message.into(),
    }
}

/// The runs of a sweep over `params` (grid and random) with `sampling` (`--samples`, `--seed`;
/// needed exactly when a parameter is random): the full grid of the grid parameters (first slowest),
/// and at each grid point the samples 0..N of the random ones.
pub fn runs(params: &[Param], sampling: Option<Sampling>) -> Result<Runs, Error> {
    let random: Vec<&Param> = params.iter().filter(|p| p.is_random()).collect();
    let sampling = match (sampling, random.first()) {
        (None, Some(p)) => {
            return Err(spec::param_err(
                &p.arg,
                "a random SPEC needs --samples N (and --seed S)",
            ))
        }
        (Some(_), None) => {
            return Err(samples_err(
                "no random parameter (uniform:, normal: or choice:) to sample",
            ))
        }
        (Some(s), Some(_)) if s.samples == 0 => return Err(samples_err("need at least 1 sample")),
        (s, _) => s,
    };
    if let (Some(_), Some(p)) = (sampling, params.iter().find(|p| p.key == SAMPLE_COLUMN)) {
        return Err(spec::param_err(
            &p.arg,
            "`sample` is the sample-index column of a random sweep: rename the parameter",
        ));
    }
    let limit = match sampling {
        Some(s) => MAX_GRID_RUNS / s.samples.max(1),
        None => MAX_GRID_RUNS,
    };
    if limit == 0 {
        return Err(samples_err(format!("more than {MAX_GRID_RUNS} runs")));
    }
    let grid = spec::grid_limited(params, limit)?;
    let Some(s) = sampling else {
        return Ok(Runs {
            columns: params.iter().map(|p| p.key.clone()).collect(),
            points: grid
                .into_iter()
                .map(|g| g.into_iter().map(|(_, v)| v).collect())
                .collect(),
            layout: Layout {
                params: params.len(),
                sampling: None,
            },
        });
    };
    let dists: Vec<&Dist> = random
        .iter()
        .filter_map(|p| match &p.spec {
            Spec::Random(d) => Some(d),
            Spec::Grid(_) => None,
        })
        .collect();
    let samples: Vec<Vec<String>> = (0..s.samples)
        .map(|i| random::sample(&dists, s.seed, i))
        .collect();
    let mut points = Vec::with_capacity(grid.len() * s.samples);
    for g in &grid {
        for (i, drawn) in samples.iter().enumerate() {
            let (mut gv, mut rv) = (g.iter(), drawn.iter());
            let mut row = vec![i.to_string()];
            for p in params {
                let v = if p.is_random() {
                    rv.next()
                } else {
                    gv.next().map(|x| &x.1)
                };
                row.push(v.cloned().unwrap_or_default());
            }
            points.push(row);
        }
    }
    let mut columns = vec![SAMPLE_COLUMN.to_string()];
    columns.extend(params.iter().map(|p| p.key.clone()));
    let grid_keys = params
        .iter()
        .filter(|p| !p.is_random())
        .map(|p| p.key.clone())
        .collect();
    Ok(Runs {
        layout: Layout {
            params: columns.len(),
            sampling: Some((s, grid_keys)),
        },
        columns,
        points,
    })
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

    #[test]
    fn random_runs_are_the_outer_product_and_reproducible() {
        let p: Vec<Param> = ["rf=1,2", "ta=uniform:0:0.02", "k=choice:a,b"]
            .iter()
            .map(|a| parse_param(a).unwrap())
            .collect();
        let s = Sampling {
            samples: 3,
            seed: 5,
        };
        let r = runs(&p, Some(s)).unwrap();
        assert_eq!(r.columns, ["sample", "rf", "ta", "k"]);
        assert_eq!(r.points.len(), 6);
        assert_eq!(r.layout.text(), "params=4 samples=3 seed=5 grid=rf");
        assert_eq!(Layout::parse("t", &r.layout.text()).unwrap(), r.layout);
        for i in 0..3 {
            // the same draws at each grid point
            assert_eq!(r.points[i][2..], r.points[3 + i][2..]);
            assert_eq!((&r.points[i][1][..], &r.points[3 + i][1][..]), ("1", "2"));
            assert_eq!(r.points[i][0], i.to_string());
        }
        assert_eq!(r.point(4)[0], ("rf".to_string(), "2".to_string()));
        assert_eq!(r, runs(&p, Some(s)).unwrap());
        assert_ne!(
            r,
            runs(
                &p,
                Some(Sampling {
                    samples: 3,
                    seed: 6
                })
            )
            .unwrap()
        );
        // more samples: the first ones do not change
        let more = runs(
            &p,
            Some(Sampling {
                samples: 4,
                seed: 5,
            }),
        )
        .unwrap();
        assert_eq!(more.points[..3], r.points[..3]);
        assert!(runs(&p, None)
            .unwrap_err()
            .to_string()
            .contains("--samples"));
        let g = [parse_param("rf=1,2").unwrap()];
        assert!(runs(&g, Some(s)).is_err());
        assert_eq!(runs(&g, None).unwrap().layout.text(), "params=1");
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

/// The value columns of a DVR sweep table, after the parameter columns, in this order.
pub const METRIC_COLUMNS: [&str; 7] = [
    "thd_percent",
    "fundamental_pu",
    "load_voltage_pu",
    "pcc_voltage_pu",
    "response_time_ms",
    "itic_margin_pu",
    "passed",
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

impl RunMetrics {
    /// The table cells, in [`METRIC_COLUMNS`] order.
    pub fn cells(&self) -> Vec<Cell> {
        vec![
            Cell::Num(self.thd_percent),
            Cell::Num(self.fundamental_pu),
            Cell::Num(self.load_voltage_pu),
            Cell::Num(self.pcc_voltage_pu),
            self.response_time_ms.map_or(Cell::Empty, Cell::Num),
            self.itic_margin_pu.map_or(Cell::Empty, Cell::Num),
            Cell::Bool(self.passed),
        ]
    }

    /// The cells of a failed DVR run: no values, not passed.
    pub fn failed_cells() -> Vec<Cell> {
        let mut c = vec![Cell::Empty; METRIC_COLUMNS.len() - 1];
        c.push(Cell::Bool(false));
        c
    }
}

/// One DVR case run of a sweep at `point` (its `--set` values on `base`): its metrics, or its
/// error as a message. `go` is polled during the run; its `false` stops the run (an error).
pub fn run_case(
    base: &crate::case::CaseFile,
    point: &[(String, String)],
    go: &dyn Fn() -> bool,
) -> Result<RunMetrics, String> {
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
}

/// Run `f` in isolation: a panic becomes the error `internal error (panic): <message>` (one run of
/// a sweep never takes the others with it).
pub fn isolated<T>(f: impl FnOnce() -> Result<T, String>) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|p| {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
        Err(format!(
            "internal error (panic): {}",
            msg.unwrap_or_default()
        ))
    })
}

#[cfg(test)]
mod table_tests {
    use super::*;

    fn cols() -> Columns {
        Columns {
            params: vec!["fault.resistance".into(), "controller.kind".into()],
            values: METRIC_COLUMNS.iter().map(|c| c.to_string()).collect(),
        }
    }

    fn rows() -> Vec<Row> {
        vec![
            Row {
                params: vec!["0.66".into(), "imc".into()],
                values: RunMetrics {
                    thd_percent: 1.2345678901234,
                    fundamental_pu: 0.99,
                    load_voltage_pu: 0.99,
                    pcc_voltage_pu: 0.51,
                    response_time_ms: Some(2.5),
                    itic_margin_pu: Some(-0.125),
                    passed: true,
                }
                .cells(),
                ok: true,
                error: String::new(),
                wall_time_s: 1.5,
            },
            Row {
                params: vec!["0.001".into(), "pi".into()],
                values: RunMetrics::failed_cells(),
                ok: false,
                error: "singular matrix, \"node x\"".into(),
                wall_time_s: 0.1,
            },
        ]
    }

    #[test]
    fn csv_round_trip_is_exact() {
        let text = to_csv(&cols(), &rows());
        assert!(text.starts_with("fault.resistance,controller.kind,thd_percent,fundamental_pu,load_voltage_pu,pcc_voltage_pu,response_time_ms,itic_margin_pu,passed,status,error,wall_time_s\n"), "{text}");
        assert!(text.contains("\n0.001,pi,,,,,,,false,error,"), "{text}");
        let (c, back) = from_csv("sweep.csv", 2, &text).unwrap();
        assert_eq!((c, &back), (cols(), &rows()));
        assert_eq!(to_csv(&cols(), &back), text);
        let e = from_csv("sweep.csv", 12, &text).unwrap_err().to_string();
        assert!(e.starts_with("sweep.csv: header"), "{e}");
    }

    #[test]
    fn json_has_the_fields() {
        let grid = Layout {
            params: 2,
            sampling: None,
        };
        let v: serde_json::Value = serde_json::from_str(&to_json(&cols(), &grid, &rows())).unwrap();
        assert_eq!(v[0]["fault.resistance"], 0.66);
        assert_eq!(v[0]["controller.kind"], "imc");
        assert_eq!(v[0]["error"], serde_json::Value::Null);
        assert_eq!(v[1]["status"], "error");
        assert_eq!(v[1]["passed"], false);
        assert_eq!(v[1]["thd_percent"], serde_json::Value::Null);
        let random = Layout {
            params: 2,
            sampling: Some((
                Sampling {
                    samples: 2,
                    seed: 1,
                },
                vec![],
            )),
        };
        let v: serde_json::Value =
            serde_json::from_str(&to_json(&cols(), &random, &rows())).unwrap();
        assert_eq!(v["rows"][0]["thd_percent"], 1.2345678901234);
        let st = &v["statistics"][0];
        assert_eq!(
            (st["measurement"].as_str(), st["n"].as_u64()),
            (Some("thd_percent"), Some(1))
        );
        assert_eq!(st["missing"], 1);
        assert_eq!(st["q98"], 1.2345678901234);
    }
}
