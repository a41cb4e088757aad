//! What one run of a sweep is: a DVR case with `--set` overrides, or a netlist with top-level
//! `.param` overrides and its `.meas tran` results (`emt sweep` and the Python package's
//! `emt.sweep` both run these). Every run is isolated (its own network, controllers and buffers; a
//! panic is caught and recorded as the run's error).

use super::{isolated, Cell, Row, RunMetrics, METRIC_COLUMNS};
use crate::case::CaseFile;
use crate::Error;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The thing swept.
pub enum Runner {
    /// A DVR case file, its fixed `--set` overrides applied.
    Case(CaseFile),
    /// A netlist.
    Netlist(NetlistSweep),
}

/// A netlist sweep: the file, the fixed `--set` parameter values, the measurement names (the
/// value columns) and the step limit.
pub struct NetlistSweep {
    /// The netlist file.
    pub path: PathBuf,
    /// `--set NAME=VALUE` values, applied to every run.
    pub fixed: Vec<(String, f64)>,
    /// The `.meas` names in netlist order (the first run's; a run measuring others fails).
    pub names: Vec<String>,
    /// Refuse runs of more steps than this.
    pub max_steps: f64,
    /// The first run's `.tran` stop time and step (s), for a check of the step count up front.
    pub tran: (f64, f64),
    /// The netlist's warnings (diagnostics) with the first run's values.
    pub diagnostics: Vec<emt_netlist::Diagnostic>,
}

/// A netlist parameter value: a SPICE number (`1k`, `2.5m`, `1e-3`).
fn spice_number(s: &str) -> Option<f64> {
    emt_netlist::parse_number(s.trim()).filter(|v| v.is_finite())
}

/// Parse the netlist sweep's `--set NAME=VALUE` arguments.
fn fixed_params(set: &[String]) -> Result<Vec<(String, f64)>, Error> {
    let bad = |arg: &str, message: String| Error::CaseOverride {
        arg: arg.to_string(),
        message,
    };
    set.iter()
        .map(|a| {
            let (k, v) = a
                .split_once('=')
                .ok_or_else(|| bad(a, "expected NAME=VALUE".into()))?;
            let v = spice_number(v).ok_or_else(|| bad(a, format!("`{v}` is not a number")))?;
            Ok((k.trim().to_string(), v))
        })
        .collect()
}

impl NetlistSweep {
    /// Check the netlist with the first run's values (unknown parameter names, bad values, no
    /// `.meas`, no `.tran`: an error naming them) and take its measurement names.
    pub fn new(
        path: &Path,
        set: &[String],
        first: &[(String, String)],
        max_steps: f64,
    ) -> Result<NetlistSweep, Error> {
        let mut s = NetlistSweep {
            path: path.to_path_buf(),
            fixed: fixed_params(set)?,
            names: Vec::new(),
            max_steps,
            tran: (0.0, 0.0),
            diagnostics: Vec::new(),
        };
        let over = s.overrides(first)?;
        let refs: Vec<(&str, f64)> = over.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        let loaded = crate::measure::load(path, &refs)?;
        let nl = &loaded.netlist;
        let fail = |message: &str| Error::SweepNetlist {
            path: path.to_path_buf(),
            message: message.into(),
        };
        if nl.meas.is_empty() {
            return Err(fail(
                "no `.meas tran` in the netlist: a netlist sweep keeps only the measurements",
            ));
        }
        let Some(t) = &nl.tran else {
            return Err(fail("no `.tran` in the netlist"));
        };
        s.tran = (t.tstop, t.dt());
        s.names = nl.meas.iter().map(|m| m.name.clone()).collect();
        s.diagnostics = loaded.diagnostics;
        Ok(s)
    }

    /// The overrides of one run: the fixed values, then the point's.
    fn overrides(&self, point: &[(String, String)]) -> Result<Vec<(String, f64)>, Error> {
        let mut over = self.fixed.clone();
        for (k, v) in point {
            let x = spice_number(v).ok_or_else(|| Error::SweepParam {
                arg: k.clone(),
                message: format!("`{v}` is not a number"),
            })?;
            over.push((k.clone(), x));
        }
        Ok(over)
    }

    fn run(&self, point: &[(String, String)]) -> Result<(Vec<Cell>, String), String> {
        let over = self.overrides(point).map_err(|e| e.to_string())?;
        let refs: Vec<(&str, f64)> = over.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        let loaded = crate::measure::load(&self.path, &refs).map_err(|e| one_line(&e))?;
        let res = crate::measure::run(&self.path, &loaded.netlist, self.max_steps)
            .map_err(|e| one_line(&e))?;
        let names: Vec<&String> = res.iter().map(|r| &r.0).collect();
        if names.iter().copied().ne(self.names.iter()) {
            return Err(format!(
                "this run measures {names:?}, the sweep's first run {:?}",
                self.names
            ));
        }
        let mut notes = Vec::new();
        let cells = res
            .into_iter()
            .map(|(name, r)| match r {
                Ok(v) => Cell::Num(v),
                Err(why) => {
                    notes.push(format!("{name}: {why}"));
                    Cell::Empty
                }
            })
            .collect();
        Ok((cells, notes.join("; ")))
    }
}

/// An error as one line (a table cell).
fn one_line(e: &dyn std::fmt::Display) -> String {
    e.to_string()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

impl Runner {
    /// The value columns of the table.
    pub fn value_columns(&self) -> Vec<String> {
        match self {
            Runner::Case(_) => METRIC_COLUMNS.iter().map(|c| c.to_string()).collect(),
            Runner::Netlist(n) => n.names.clone(),
        }
    }

    /// One isolated run at `point` (the parameters' values; `params`: the row's parameter cells);
    /// `go` is polled during a case run, its `false` stops the run (an error row).
    pub fn run(
        &self,
        point: &[(String, String)],
        params: Vec<String>,
        go: &dyn Fn() -> bool,
    ) -> Row {
        let t0 = Instant::now();
        let outcome = isolated(|| match self {
            Runner::Case(base) => {
                super::run_case(base, point, go).map(|m| (m.cells(), String::new()))
            }
            Runner::Netlist(n) => n.run(point),
        });
        let (ok, values, error) = match outcome {
            Ok((cells, notes)) => (true, cells, notes),
            Err(e) => {
                let cells = match self {
                    Runner::Case(_) => RunMetrics::failed_cells(),
                    Runner::Netlist(n) => vec![Cell::Empty; n.names.len()],
                };
                (false, cells, e)
            }
        };
        Row {
            params,
            values,
            ok,
            error,
            wall_time_s: t0.elapsed().as_secs_f64(),
        }
    }
}

/// The thing to sweep at `path`: a DVR case (`.toml`, its `set` overrides applied, checked with
/// the first point `first`) or a netlist (its `set` `NAME=VALUE` parameters, checked with `first`),
/// and the sweep's name (the case's name or the netlist's file stem).
pub fn runner(
    path: &Path,
    set: &[String],
    first: &[(String, String)],
    max_steps: f64,
) -> Result<(Runner, String), Error> {
    if !is_case(path) {
        let stem = path
            .file_stem()
            .map_or("netlist".into(), |s| s.to_string_lossy().into_owned());
        let n = NetlistSweep::new(path, set, first, max_steps)?;
        return Ok((Runner::Netlist(n), stem));
    }
    let base = crate::case::load(path).and_then(|c| c.with_overrides(set))?;
    if base.study != "dvr" {
        return Err(Error::SweepStudy {
            path: path.to_path_buf(),
            study: base.study,
        });
    }
    // A key or value that no run can accept is bad input: check the first point before starting.
    let first = super::with_point(&base, first)?;
    crate::dvr::load(&first)?;
    let name = base.name.clone();
    Ok((Runner::Case(base), name))
}

/// Whether a sweep of `path` is a case sweep (a `.toml` file) rather than a netlist sweep.
pub fn is_case(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"))
}

/// The parameters of a sweep of `path` from their `KEY=SPEC` texts: a netlist's are numbers (SPICE
/// suffixes allowed in lists).
pub fn params(path: &Path, specs: &[String]) -> Result<Vec<super::Param>, Error> {
    let case = is_case(path);
    specs
        .iter()
        .map(|p| {
            let p = super::parse_param(p)?;
            if case {
                Ok(p)
            } else {
                p.numeric(|s| emt_netlist::parse_number(s.trim()))
            }
        })
        .collect()
}
