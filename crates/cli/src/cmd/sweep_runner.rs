//! What one run of `emt sweep` is: a DVR case with `--set` overrides, or a netlist with top-level
//! `.param` overrides and its `.meas tran` results. Every run is isolated (its own network,
//! controllers and buffers; a panic is caught and recorded as the run's error).

use crate::exit::Exit;
use emt_cases::case::CaseFile;
use emt_cases::sweep::{self, Cell, Row, RunMetrics};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The thing swept.
pub(crate) enum Runner {
    /// A DVR case file, its fixed `--set` overrides applied.
    Case(CaseFile),
    /// A netlist.
    Netlist(NetlistSweep),
}

/// A netlist sweep: the file, the fixed `--set` parameter values, the measurement names (the
/// value columns) and the step limit.
pub(crate) struct NetlistSweep {
    /// The netlist file.
    pub path: PathBuf,
    /// `--set NAME=VALUE` values, applied to every run.
    pub fixed: Vec<(String, f64)>,
    /// The `.meas` names in netlist order (the first run's; a run measuring others fails).
    pub names: Vec<String>,
    /// Refuse runs of more steps than this.
    pub max_steps: f64,
}

/// A netlist parameter value: a SPICE number (`1k`, `2.5m`, `1e-3`).
fn spice_number(s: &str) -> Option<f64> {
    emt_netlist::parse_number(s.trim()).filter(|v| v.is_finite())
}

/// Parse the netlist sweep's `--set NAME=VALUE` arguments.
fn fixed_params(set: &[String]) -> Result<Vec<(String, f64)>, Exit> {
    set.iter()
        .map(|a| {
            let (k, v) = a
                .split_once('=')
                .ok_or_else(|| Exit::bad_input(format!("--set {a}: expected NAME=VALUE")))?;
            let v = spice_number(v)
                .ok_or_else(|| Exit::bad_input(format!("--set {a}: `{v}` is not a number")))?;
            Ok((k.trim().to_string(), v))
        })
        .collect()
}

impl NetlistSweep {
    /// Check the netlist with the first run's values (unknown parameter names, bad values, no
    /// `.meas`: bad input naming them) and take its measurement names.
    pub(crate) fn new(
        path: &Path,
        set: &[String],
        first: &[(String, String)],
        max_steps: f64,
    ) -> Result<NetlistSweep, Exit> {
        let mut s = NetlistSweep {
            path: path.to_path_buf(),
            fixed: fixed_params(set)?,
            names: Vec::new(),
            max_steps,
        };
        let over = s.overrides(first).map_err(Exit::bad_input)?;
        let loaded = load(path, &over)?;
        let nl = &loaded.netlist;
        if nl.meas.is_empty() {
            return Err(Exit::bad_input(format!(
                "{}: no `.meas tran` in the netlist: a netlist sweep keeps only the measurements",
                path.display()
            )));
        }
        match &nl.tran {
            None => {
                return Err(Exit::bad_input(format!(
                    "{}: no `.tran` in the netlist",
                    path.display()
                )))
            }
            Some(t) => {
                crate::exit::check_steps(&path.display().to_string(), t.tstop, t.dt(), max_steps)?
            }
        }
        s.names = nl.meas.iter().map(|m| m.name.clone()).collect();
        Ok(s)
    }

    /// The overrides of one run: the fixed values, then the point's.
    fn overrides(&self, point: &[(String, String)]) -> Result<Vec<(String, f64)>, String> {
        let mut over = self.fixed.clone();
        for (k, v) in point {
            let x = spice_number(v).ok_or_else(|| format!("--param {k}: `{v}` is not a number"))?;
            over.push((k.clone(), x));
        }
        Ok(over)
    }

    fn run(&self, point: &[(String, String)]) -> Result<(Vec<Cell>, String), String> {
        let over = self.overrides(point)?;
        let refs: Vec<(&str, f64)> = over.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        let loaded = emt_cases::measure::load(&self.path, &refs).map_err(|e| one_line(&e))?;
        let res = emt_cases::measure::run(&self.path, &loaded.netlist, self.max_steps)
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

/// Load a netlist with overrides for the pre-run check: its diagnostics printed, an error exit 2.
fn load(path: &Path, over: &[(String, f64)]) -> Result<emt_netlist::Loaded, Exit> {
    let refs: Vec<(&str, f64)> = over.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    match emt_cases::measure::load(path, &refs) {
        Ok(l) => {
            for d in &l.diagnostics {
                eprintln!("{d}");
            }
            Ok(l)
        }
        Err(e) => Err(Exit::bad_input(e)),
    }
}

impl Runner {
    /// The value columns of the table.
    pub(crate) fn value_columns(&self) -> Vec<String> {
        match self {
            Runner::Case(_) => sweep::METRIC_COLUMNS
                .iter()
                .map(|c| c.to_string())
                .collect(),
            Runner::Netlist(n) => n.names.clone(),
        }
    }

    /// One isolated run at `point` (the parameters' values; `params`: the row's parameter cells).
    pub(crate) fn run(&self, point: &[(String, String)], params: Vec<String>) -> Row {
        let t0 = Instant::now();
        let outcome = sweep::isolated(|| match self {
            Runner::Case(base) => {
                sweep::run_case(base, point, &|| true).map(|m| (m.cells(), String::new()))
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
