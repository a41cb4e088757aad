//! `run_case` and `check`: case files through `emt_cases` (the runners `emt run` and `emt check`
//! use) and their result files through `emt_report` (the files `emt run` writes). Runs go with the
//! GIL released; parallel runs go to a rayon pool while the calling thread polls Python for Ctrl-C
//! (then no new run starts and the running ones stop at their next progress report).

use crate::errors::{from_case, from_panic};
use crate::poll::Poll;
use emt_analysis::RowSink;
use emt_cases::case::CaseFile;
use emt_cases::dvr::{self, DvrOutcome};
use emt_cases::tank::{self, TankCase};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// A case file with its `set` overrides.
pub(crate) fn case_file(path: &str, set: &[String]) -> PyResult<CaseFile> {
    Python::attach(|py| {
        emt_cases::case::load(Path::new(path))
            .and_then(|c| c.with_overrides(set))
            .map_err(|e| from_case(py, &e))
    })
}

/// A case file with its `set` overrides; only DVR cases (`what` names the function).
fn dvr_file(path: &str, set: &[String], what: &str) -> PyResult<CaseFile> {
    let c = case_file(path, set)?;
    if c.study != "dvr" {
        return Err(crate::errors::CaseError::new_err(format!(
            "{path}: {what} runs `study = \"dvr\"` cases, this one is `{}` (use `run_case`)",
            c.study
        )));
    }
    Ok(c)
}

/// A result file that cannot be written: `OSError`; the run's own error as [`from_case`].
fn from_report(py: Python<'_>, e: &emt_report::Error) -> PyErr {
    match e {
        emt_report::Error::Case(e) => from_case(py, e),
        e => pyo3::exceptions::PyOSError::new_err(e.to_string()),
    }
}

/// Every decimated row of a run, in memory (the waveforms returned when the files get the rows).
struct Collect {
    time: Vec<f64>,
    columns: Vec<Vec<f64>>,
}

impl RowSink for Collect {
    fn write_row(&mut self, t: f64, values: &[f64]) -> emt_analysis::Result<()> {
        self.time.push(t);
        for (c, v) in self.columns.iter_mut().zip(values) {
            c.push(*v);
        }
        Ok(())
    }
    fn finish(&mut self) -> emt_analysis::Result<()> {
        Ok(())
    }
    fn finish_partial(&mut self, _: &Path, _: &str) -> emt_analysis::Result<()> {
        Ok(())
    }
}

/// The dict of a run: `summary` (the `summary.json` text), `names`, `time`, `columns`.
fn result_dict<'py>(
    py: Python<'py>,
    summary: String,
    names: Vec<String>,
    time: Vec<f64>,
    columns: Vec<Vec<f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("summary", summary)?;
    d.set_item("names", names)?;
    let cols: Vec<_> = columns
        .into_iter()
        .map(|c| PyArray1::from_vec(py, c))
        .collect();
    d.set_item("columns", cols)?;
    d.set_item("time", PyArray1::from_vec(py, time))?;
    Ok(d)
}

/// Run one case (`study = "dvr"` or `"tank"`); with `outdir`, write the files `emt run` writes to
/// `outdir/<case>/` (`emt_report`: summary, waveforms or traces, figures). Returns a dict:
/// `summary` (the `summary.json` text), `names`, `time`, `columns` (every decimated row of a DVR
/// case; the levels and valve positions on the integration grid of a tank case).
#[pyfunction]
#[pyo3(signature = (case_file, set, outdir, progress))]
pub fn run_case<'py>(
    py: Python<'py>,
    case_file: &str,
    set: Vec<String>,
    outdir: Option<String>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let file = self::case_file(case_file, &set)?;
    let dir = outdir.map(|d| Path::new(&d).join(&file.name));
    match file.study.as_str() {
        "dvr" => run_dvr(py, &file, dir.as_deref(), progress),
        "tank" => run_tank(py, &file, dir.as_deref()),
        other => Err(crate::errors::CaseError::new_err(format!(
            "{case_file}: unknown study `{other}` (expected `dvr` or `tank`)"
        ))),
    }
}

fn run_dvr<'py>(
    py: Python<'py>,
    file: &CaseFile,
    dir: Option<&Path>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let case = dvr::load(file).map_err(|e| from_case(py, &e))?;
    let mut poll = Poll::new(progress, case.sim.t_stop);
    let specs = dvr::channels(&case);
    let mut all = Collect {
        time: Vec::new(),
        columns: vec![Vec::new(); specs.len()],
    };
    let result = py.detach(|| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match dir {
            // as `emt run`: the waveform files get every row as it is made, the figures a
            // thinned copy; `all` keeps every row for the caller
            Some(dir) => emt_report::dvr::run_to_dir(
                &file.name,
                &case,
                dir,
                emt_report::dvr::DirRun {
                    progress: &mut |t| poll.tick(t),
                    extra: &mut [&mut all],
                    profile: false,
                    reason: &|| "Ctrl-C".to_string(),
                },
            )
            .and_then(|out| emt_report::dvr::write_results(&out, dir, false).map(|()| out)),
            None => dvr::run_with(
                &file.name,
                &case,
                dvr::RunOptions {
                    progress: &mut |t| poll.tick(t),
                    stream: &mut [],
                    keep_rows: usize::MAX,
                    profile: false,
                },
            )
            .map_err(emt_report::Error::from),
        }))
    });
    let out: DvrOutcome = match result {
        Err(panic) => return Err(from_panic(py, panic)),
        Ok(r) => r.map_err(|e| from_report(py, &e))?,
    };
    poll.finish(case.sim.t_stop)?;
    let summary = emt_report::dvr::summary_json(&out).map_err(|e| from_report(py, &e))?;
    let names: Vec<String> = specs.into_iter().map(|c| c.name).collect();
    if dir.is_some() {
        return result_dict(py, summary, names, all.time, all.columns);
    }
    let w = out.waveforms;
    let cols = w.channels.into_iter().map(|c| c.values).collect();
    result_dict(py, summary, names, w.time, cols)
}

fn run_tank<'py>(
    py: Python<'py>,
    file: &CaseFile,
    dir: Option<&Path>,
) -> PyResult<Bound<'py, PyDict>> {
    let c = TankCase::from_case(file).map_err(|e| from_case(py, &e))?;
    let result = py.detach(|| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let r = tank::run(&c)?;
            if let Some(dir) = dir {
                emt_report::tank::write_results(dir, file, &c, &r)?;
            }
            Ok::<_, emt_report::Error>(r)
        }))
    });
    let r = match result {
        Err(panic) => return Err(from_panic(py, panic)),
        Ok(r) => r.map_err(|e| from_report(py, &e))?,
    };
    let summary = serde_json::to_string_pretty(&emt_report::tank::summary(file, &c, &r))
        .map_err(|e| crate::errors::bad_arg(e.to_string()))?
        + "\n";
    let mut names = Vec::new();
    let mut cols = Vec::new();
    for run in &r.runs {
        names.push(format!("level_{}_cm", run.controller));
        cols.push(run.level_cm.clone());
    }
    for run in &r.runs {
        names.push(format!("valve_{}_percent", run.controller));
        cols.push(run.valve_percent.clone());
    }
    result_dict(py, summary, names, r.time, cols)
}

/// Run `work(i, stop)` for `i` in `0..n` on a pool of `jobs` threads (default: every core) while
/// this thread polls Python for signals; a run not started when `stop` is set returns `None`.
/// A signal's exception (`KeyboardInterrupt`) is raised once the workers have stopped.
pub(crate) fn in_pool<T: Send>(
    py: Python<'_>,
    jobs: Option<usize>,
    n: usize,
    work: &(dyn Fn(usize, &AtomicBool) -> T + Sync),
) -> PyResult<Vec<Option<T>>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .map_err(|e| crate::errors::bad_arg(format!("jobs={jobs:?}: {e}")))?;
    let stop = AtomicBool::new(false);
    let mut signal = None;
    let rows = py.detach(|| {
        std::thread::scope(|s| {
            let h = s.spawn(|| {
                pool.install(|| {
                    (0..n)
                        .into_par_iter()
                        .map(|i| (!stop.load(Ordering::Relaxed)).then(|| work(i, &stop)))
                        .collect::<Vec<_>>()
                })
            });
            while !h.is_finished() {
                std::thread::sleep(Duration::from_millis(20));
                if signal.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        signal = Some(e);
                        stop.store(true, Ordering::Relaxed);
                    }
                }
            }
            h.join()
        })
    });
    if let Some(e) = signal {
        return Err(e);
    }
    rows.map_err(|p| from_panic(py, p))
}

/// Run DVR cases in parallel and return each one's `summary.json` text, in the given order.
#[pyfunction]
#[pyo3(signature = (cases, set, jobs))]
pub fn check(
    py: Python<'_>,
    cases: Vec<String>,
    set: Vec<String>,
    jobs: Option<usize>,
) -> PyResult<Vec<String>> {
    let files: Vec<CaseFile> = cases
        .iter()
        .map(|c| dvr_file(c, &set, "check"))
        .collect::<PyResult<_>>()?;
    // every case is validated before any runs
    let loaded: Vec<dvr::DvrCase> = files
        .iter()
        .map(|f| dvr::load(f).map_err(|e| from_case(py, &e)))
        .collect::<PyResult<_>>()?;
    let work = |i: usize, stop: &AtomicBool| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            dvr::run_with(
                &files[i].name,
                &loaded[i],
                dvr::RunOptions {
                    progress: &mut |_| !stop.load(Ordering::Relaxed),
                    stream: &mut [],
                    keep_rows: 2,
                    profile: false,
                },
            )
            .map(|o| o.summary)
        }))
    };
    let rows = in_pool(py, jobs, files.len(), &work)?;
    let mut out = Vec::new();
    for r in rows.into_iter().flatten() {
        let summary = match r {
            Err(panic) => return Err(from_panic(py, panic)),
            Ok(r) => r.map_err(|e| from_case(py, &e))?,
        };
        out.push(
            serde_json::to_string(&summary).map_err(|e| crate::errors::bad_arg(e.to_string()))?,
        );
    }
    Ok(out)
}
