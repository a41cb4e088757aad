//! `run_case`, `check` and `sweep`: DVR case files through `emt_cases` (the runners `emt run`,
//! `emt check` and `emt sweep` use). Runs go with the GIL released; parallel runs go to a rayon
//! pool while the calling thread polls Python for Ctrl-C (then no new run starts and the running
//! ones stop at their next progress report).

use crate::errors::{from_case, from_panic};
use crate::poll::Poll;
use emt_analysis::{write_waveform, ComtradeOptions};
use emt_cases::case::CaseFile;
use emt_cases::dvr::{self, DvrOutcome};
use emt_cases::sweep as sweeps;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// A case file with its `set` overrides; only DVR cases.
fn case_file(path: &str, set: &[String], what: &str) -> PyResult<CaseFile> {
    Python::attach(|py| {
        let c = emt_cases::case::load(Path::new(path))
            .and_then(|c| c.with_overrides(set))
            .map_err(|e| from_case(py, &e))?;
        if c.study != "dvr" {
            return Err(crate::errors::CaseError::new_err(format!(
                "{path}: {what} runs `study = \"dvr\"` cases, this one is `{}` (use `emt run`)",
                c.study
            )));
        }
        Ok(c)
    })
}

/// Run one DVR case; with `outdir`, write `summary.json` and the waveforms (`waveforms.csv`,
/// COMTRADE `waveforms.cfg`/`.dat`) to `outdir/<case>/` as `emt run` does (no figures). Returns a
/// dict: `summary` (the `summary.json` text), `names`, `time`, `columns` (every decimated row).
#[pyfunction]
#[pyo3(signature = (case_file, set, outdir, progress))]
pub fn run_case<'py>(
    py: Python<'py>,
    case_file: &str,
    set: Vec<String>,
    outdir: Option<String>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let file = self::case_file(case_file, &set, "run_case")?;
    let case = dvr::load(&file).map_err(|e| from_case(py, &e))?;
    let mut poll = Poll::new(progress, case.sim.t_stop);
    let result = py.detach(|| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            dvr::run_with(
                &file.name,
                &case,
                dvr::RunOptions {
                    progress: &mut |t| poll.tick(t),
                    stream: &mut [],
                    keep_rows: usize::MAX,
                    profile: false,
                },
            )
        }))
    });
    let out: DvrOutcome = match result {
        Err(panic) => return Err(from_panic(py, panic)),
        Ok(r) => r.map_err(|e| from_case(py, &e))?,
    };
    poll.finish(case.sim.t_stop)?;
    let summary = serde_json::to_string_pretty(&out.summary)
        .map_err(|e| crate::errors::bad_arg(e.to_string()))?
        + "\n";
    if let Some(dir) = outdir {
        write_files(&Path::new(&dir).join(&file.name), &out, &summary)?;
    }
    let d = PyDict::new(py);
    d.set_item("summary", summary)?;
    let w = out.waveforms;
    let names: Vec<&str> = w.channels.iter().map(|c| c.name.as_str()).collect();
    d.set_item("names", names)?;
    let cols: Vec<_> = w
        .channels
        .iter()
        .map(|c| PyArray1::from_slice(py, &c.values))
        .collect();
    d.set_item("columns", cols)?;
    d.set_item("time", PyArray1::from_vec(py, w.time))?;
    Ok(d)
}

/// `summary.json` and the waveform files in `dir` (each written atomically).
fn write_files(dir: &Path, out: &DvrOutcome, summary: &str) -> PyResult<()> {
    let io = |p: &Path, e: &dyn std::fmt::Display| {
        pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", p.display()))
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, &e))?;
    let p = dir.join("summary.json");
    emt_analysis::atomic::write_atomic(&p, summary.as_bytes()).map_err(|e| io(&p, &e))?;
    let opts = ComtradeOptions {
        station: format!("emt {}", out.summary.case),
        ..ComtradeOptions::default()
    };
    for name in ["waveforms.csv", "waveforms.cfg"] {
        let p = dir.join(name);
        write_waveform(&p, &out.waveforms, &opts).map_err(|e| io(&p, &e))?;
    }
    Ok(())
}

/// Run `work(i, stop)` for `i` in `0..n` on a pool of `jobs` threads (default: every core) while
/// this thread polls Python for signals; a run not started when `stop` is set returns `None`.
/// A signal's exception (`KeyboardInterrupt`) is raised once the workers have stopped.
fn in_pool<T: Send>(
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
        .map(|c| case_file(c, &set, "check"))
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

/// A full-grid sweep of a DVR case (`params`: `KEY=SPEC` as `emt sweep --param`); returns the
/// `sweep.json` text of `emt sweep` (rows in grid order).
#[pyfunction]
#[pyo3(signature = (case_file, params, set, jobs))]
pub fn sweep(
    py: Python<'_>,
    case_file: &str,
    params: Vec<String>,
    set: Vec<String>,
    jobs: Option<usize>,
) -> PyResult<String> {
    let params: Vec<sweeps::Param> = params
        .iter()
        .map(|p| sweeps::parse_param(p))
        .collect::<Result<_, _>>()
        .map_err(|e| from_case(py, &e))?;
    let runs = sweeps::runs(&params, None).map_err(|e| from_case(py, &e))?;
    let base = self::case_file(case_file, &set, "sweep")?;
    // a key or value that no run can accept is bad input: check the first run first
    let first = sweeps::with_point(&base, &runs.point(0)).map_err(|e| from_case(py, &e))?;
    dvr::load(&first).map_err(|e| from_case(py, &e))?;
    let work = |i: usize, stop: &AtomicBool| {
        let point = runs.point(i);
        sweeps::case_row(&base, &point, runs.points[i].clone(), &|| {
            !stop.load(Ordering::Relaxed)
        })
    };
    let rows: Vec<sweeps::Row> = in_pool(py, jobs, runs.points.len(), &work)?
        .into_iter()
        .flatten()
        .collect();
    let cols = sweeps::Columns {
        params: runs.columns.clone(),
        values: sweeps::METRIC_COLUMNS
            .iter()
            .map(|c| c.to_string())
            .collect(),
    };
    Ok(sweeps::to_json(&cols, &runs.layout, &rows))
}
