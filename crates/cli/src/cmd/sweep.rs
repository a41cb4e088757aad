//! `emt sweep CASE --param KEY=SPEC... [--jobs N] [-o DIR] [--shard K/N] [--resume]` and
//! `emt sweep merge DIR`: a full-grid parameter sweep of a DVR case on every core.
//!
//! Every run is isolated (its own network, controllers and buffers; a panic is caught and recorded), so a
//! failing run becomes a `status=error` row and the others go on. Rows are kept in grid order whatever the
//! completion order, and the table is rewritten atomically after each finished run (`sweep.partial.csv`),
//! so a killed sweep resumes with `--resume` from what it had finished. Only metrics are kept per run.

use crate::exit::{CmdResult, Exit};
use emt_cases::sweep::{self, Param, RunRow, Shard};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;

/// Start of the first line of every sweep table (partial, shard, final), which records the sweep's
/// `--set` values (space-separated) so that `--resume` and `merge` refuse rows computed with other
/// fixed values.
const SET_MARK: &str = "# emt sweep --set: ";

/// A table's `--set` record (`None`: the table has none, e.g. written by an older emt) and the CSV
/// after it.
fn split_record(text: &str) -> (Option<&str>, &str) {
    match text.strip_prefix(SET_MARK) {
        Some(rest) => {
            let (line, table) = rest.split_once('\n').unwrap_or((rest, ""));
            (Some(line), table)
        }
        None => (None, text),
    }
}

/// The table text: the `--set` record line (if any), then the CSV.
fn with_record(fixed: Option<&str>, csv: &str) -> String {
    match fixed {
        Some(f) => format!("{SET_MARK}{f}\n{csv}"),
        None => csv.to_string(),
    }
}

/// Arguments of `emt sweep`.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    sub: Option<Sub>,
    /// The case file to sweep, e.g. `cases/case1_sag_rl.toml`.
    #[arg(required = true)]
    case: Option<PathBuf>,
    /// A swept parameter: `KEY=start:stop:count`, `KEY=log:start:stop:count` or `KEY=a,b,c` (repeatable; several form a full grid).
    #[arg(long = "param", value_name = "KEY=SPEC", required = true)]
    params: Vec<String>,
    /// A fixed override applied to every run, as in `emt run --set` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Parallel runs (default: all cores).
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Output folder (default `out/<case>-sweep`).
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    out: Option<PathBuf>,
    /// Run only the K-th of N interleaved slices of the grid and write `DIR/shard-K-of-N.csv`.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Skip runs whose results are already in DIR.
    #[arg(long)]
    resume: bool,
}

#[derive(clap::Subcommand, Debug)]
enum Sub {
    /// Join `DIR/shard-K-of-N.csv` files into `DIR/sweep.csv` and `DIR/sweep.json`.
    Merge {
        /// The sweep's output folder.
        dir: PathBuf,
    },
}

/// Run `emt sweep`.
pub fn run(args: Args) -> CmdResult {
    if let Some(Sub::Merge { dir }) = args.sub {
        return merge(&dir);
    }
    let case_path = args
        .case
        .clone()
        .ok_or_else(|| Exit::bad_input("emt sweep needs a CASE"))?;
    let params: Vec<Param> = args
        .params
        .iter()
        .map(|p| sweep::parse_param(p))
        .collect::<Result<_, _>>()
        .map_err(Exit::bad_input)?;
    let grid = sweep::grid(&params).map_err(Exit::bad_input)?;
    let shard = args
        .shard
        .as_deref()
        .map(Shard::parse)
        .transpose()
        .map_err(Exit::bad_input)?;
    let (pool, jobs) = pool(args.jobs)?;
    let base = emt_cases::case::load(&case_path)
        .and_then(|c| c.with_overrides(&args.set))
        .map_err(Exit::bad_input)?;
    if base.study != "dvr" {
        return Err(Exit::bad_input(format!(
            "{}: emt sweep runs `study = \"dvr\"` cases, this one is `{}`",
            case_path.display(),
            base.study
        )));
    }
    // A key or value that no run can accept is bad input: check the first grid point before starting.
    let first = sweep::with_point(&base, &grid[0]).map_err(Exit::bad_input)?;
    emt_cases::dvr::load(&first).map_err(Exit::bad_input)?;

    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-sweep", base.name)));
    super::outdir::refuse_non_folder("-o", &dir, &dir)?;
    let keys: Vec<String> = params.iter().map(|p| p.key.clone()).collect();
    let final_name = match shard {
        Some(s) => format!("shard-{}-of-{}.csv", s.k, s.n),
        None => "sweep.csv".to_string(),
    };
    let final_path = dir.join(&final_name);
    let partial_path = dir.join(format!(
        "{}.partial.csv",
        final_name.trim_end_matches(".csv")
    ));
    // every result name, checked before the first run (a folder there would fail only at the end)
    super::outdir::refuse_folders("-o", &[&final_path, &partial_path, &dir.join("sweep.json")])?;
    std::fs::create_dir_all(&dir)
        .map_err(|e| Exit::bad_input(format!("{}: cannot create folder: {e}", dir.display())))?;

    let mine: Vec<usize> = (0..grid.len())
        .filter(|i| shard.is_none_or(|s| s.contains(*i)))
        .collect();
    let mut done: Vec<Option<RunRow>> = vec![None; grid.len()];
    // The fixed overrides, recorded on the first line of every table and checked by --resume.
    let fixed = args.set.join(" ");
    if args.resume {
        for p in [&final_path, &partial_path] {
            let text = match std::fs::read_to_string(p) {
                Ok(text) => Some(text),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
                // Not UTF-8 or unreadable: refuse rather than silently rerun everything.
                Err(e) => {
                    return Err(Exit::bad_input(format!(
                        "{}: cannot resume from this table: {e}",
                        p.display()
                    )))
                }
            };
            if let Some(text) = text {
                let table = match split_record(&text) {
                    (Some(line), table) if line == fixed => table,
                    (Some(line), _) => {
                        return Err(Exit::bad_input(format!(
                            "{}: computed with --set `{line}`, not `{fixed}`: rerun without \
                             --resume (or with the same --set values)",
                            p.display()
                        )))
                    }
                    // no record: its rows may come from other fixed values, which cannot be told
                    (None, _) => {
                        return Err(Exit::bad_input(format!(
                            "{}: has no `{}...` first line (written by an older emt), so its \
                             --set values are unknown: rerun without --resume",
                            p.display(),
                            SET_MARK.trim_end()
                        )))
                    }
                };
                let rows = sweep::from_csv(&p.display().to_string(), &keys, table)
                    .map_err(Exit::bad_input)?;
                for r in rows {
                    if let Some(i) = grid
                        .iter()
                        .position(|g| g.iter().map(|(_, v)| v).eq(r.params.iter()))
                    {
                        done[i] = Some(r);
                    }
                }
            }
        }
    }
    let todo: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|&i| done[i].is_none())
        .collect();
    eprintln!(
        "sweep {}: {} runs in the grid, {} in this {}, {} to run on {} job(s) -> {}",
        base.name,
        grid.len(),
        mine.len(),
        shard.map_or("sweep".to_string(), |s| format!("shard {s}")),
        todo.len(),
        jobs,
        dir.display()
    );

    // Ctrl-C: the points already running finish (and are recorded), no new point starts.
    if let Err(e) = crate::interrupt::install() {
        eprintln!("warning: {e}");
    }
    let bar = progress_bar(todo.len(), "runs");
    let state = Mutex::new(done);
    let write_error: Mutex<Option<String>> = Mutex::new(None);
    pool.install(|| {
        todo.par_iter().for_each(|&i| {
            if crate::interrupt::requested() {
                return;
            }
            // a running point finishes (and is recorded) after Ctrl-C
            let row = sweep::run_point(&base, &grid[i], &|| true);
            // the table is written under the lock: two workers finishing together would otherwise
            // share the temporary file (one rename then fails) or put an older table over a newer one
            let mut st = state.lock().unwrap_or_else(|p| p.into_inner());
            st[i] = Some(row);
            let rows: Vec<RunRow> = mine.iter().filter_map(|&j| st[j].clone()).collect();
            if let Err(e) = emt_analysis::atomic::write_atomic(
                &partial_path,
                with_record(Some(&fixed), &sweep::to_csv(&keys, &rows)).as_bytes(),
            ) {
                *write_error.lock().unwrap_or_else(|p| p.into_inner()) =
                    Some(format!("{}: {e}", partial_path.display()));
            }
            drop(st);
            bar.inc(1);
        });
    });
    bar.finish_and_clear();
    if let Some(e) = write_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(Exit::failed(format!("cannot write the sweep table: {e}")));
    }
    let done = state.into_inner().unwrap_or_else(|p| p.into_inner());
    let rows: Vec<RunRow> = mine.iter().filter_map(|&i| done[i].clone()).collect();
    if crate::interrupt::requested() && rows.len() < mine.len() {
        eprintln!(
            "emt sweep: interrupted ({}): {} of {} runs of this {} are done and recorded in {}; run the same command with --resume to continue",
            crate::interrupt::reason(),
            rows.len(),
            mine.len(),
            shard.map_or("sweep".to_string(), |s| format!("shard {s}")),
            partial_path.display()
        );
        return Ok(ExitCode::from(crate::interrupt::exit_code()));
    }
    finish(
        &dir,
        &final_path,
        Some(&fixed),
        &keys,
        &rows,
        shard.is_none(),
    )?;
    let _ = std::fs::remove_file(&partial_path);
    report(&final_path, &rows)
}

/// The rayon pool for `--jobs` (default: all cores) and its size; `--jobs 0` is bad input.
pub(crate) fn pool(jobs: Option<usize>) -> Result<(rayon::ThreadPool, usize), Exit> {
    let jobs = match jobs {
        Some(0) => return Err(Exit::bad_input("--jobs 0: need at least 1")),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Exit::failed(format!("cannot start {jobs} threads: {e}")))?;
    Ok((pool, jobs))
}

/// A progress bar with ETA over `len` items called `unit` (hidden when standard error is not a terminal).
pub(crate) fn progress_bar(len: usize, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} [{{elapsed_precise}}] {{bar:40}} {{pos}}/{{len}} {unit}, ETA {{eta}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// Write the final table, its first line the `--set` record `fixed` (if known), and for a whole
/// sweep the JSON and the plots.
fn finish(
    dir: &Path,
    csv_path: &Path,
    fixed: Option<&str>,
    keys: &[String],
    rows: &[RunRow],
    whole: bool,
) -> Result<(), Exit> {
    let fail =
        |p: &Path, e: std::io::Error| Exit::failed(format!("{}: cannot write: {e}", p.display()));
    let text = with_record(fixed, &sweep::to_csv(keys, rows));
    emt_analysis::atomic::write_atomic(csv_path, text.as_bytes()).map_err(|e| fail(csv_path, e))?;
    if whole {
        let json = dir.join("sweep.json");
        emt_analysis::atomic::write_atomic(&json, sweep::to_json(keys, rows).as_bytes())
            .map_err(|e| fail(&json, e))?;
        plots(dir, keys, rows);
        if keys.len() == 2 {
            heatmap(dir, keys, rows);
        }
    }
    Ok(())
}

/// With exactly two numeric swept parameters: the worst ITIC margin per grid point as a heat map
/// (`sweep_itic_margin.png`; x the first parameter, y the second; grey: no excursion the curve limits,
/// or a failed run).
fn heatmap(dir: &Path, keys: &[String], rows: &[RunRow]) {
    let mut xs: Vec<f64> = Vec::new();
    let mut ys: Vec<f64> = Vec::new();
    let mut cells = Vec::new();
    for r in rows {
        let (Ok(x), Ok(y)) = (r.params[0].parse::<f64>(), r.params[1].parse::<f64>()) else {
            return;
        };
        for (v, list) in [(x, &mut xs), (y, &mut ys)] {
            if !list.contains(&v) {
                list.push(v);
            }
        }
        let z = r
            .outcome
            .as_ref()
            .ok()
            .and_then(|m| m.itic_margin_pu)
            .unwrap_or(f64::NAN);
        cells.push((x, y, z));
    }
    if xs.is_empty() {
        return;
    }
    let mut z = vec![vec![f64::NAN; xs.len()]; ys.len()];
    for (x, y, v) in cells {
        let (Some(i), Some(j)) = (
            ys.iter().position(|&a| a == y),
            xs.iter().position(|&a| a == x),
        ) else {
            continue;
        };
        z[i][j] = v;
    }
    let path = dir.join("sweep_itic_margin.png");
    let fig = emt_plot::HeatmapFigure {
        title: "worst ITIC margin".into(),
        x: &xs,
        x_label: keys[0].clone(),
        y: &ys,
        y_label: keys[1].clone(),
        z: &z,
        z_label: "pu, load voltage; grey: no excursion the curve limits".into(),
        threshold: 0.0,
        size: (900, 700),
    };
    if let Err(e) = emt_plot::heatmap(&path, &fig) {
        eprintln!("warning: {}: plot not written: {e}", path.display());
    }
}

/// THD and voltages against each numeric swept parameter (one PNG per parameter). With several
/// parameters, each figure shows the runs in grid order against that parameter's value.
fn plots(dir: &Path, keys: &[String], rows: &[RunRow]) {
    for (j, key) in keys.iter().enumerate() {
        let mut x = Vec::new();
        let (mut thd, mut vl, mut vp) = (Vec::new(), Vec::new(), Vec::new());
        for r in rows {
            let (Ok(m), Ok(v)) = (&r.outcome, r.params[j].parse::<f64>()) else {
                continue;
            };
            x.push(v);
            thd.push(m.thd_percent);
            vl.push(m.load_voltage_pu);
            vp.push(m.pcc_voltage_pu);
        }
        if x.len() < 2 {
            continue;
        }
        let log_x = x.iter().all(|&v| v > 0.0)
            && x.iter().cloned().fold(0.0, f64::max)
                / x.iter().cloned().fold(f64::INFINITY, f64::min)
                > 100.0;
        let figs = [
            (
                "thd",
                "load-voltage THD (%)",
                vec![emt_plot::XySeries {
                    label: "THD, worst phase",
                    x: &x,
                    y: &thd,
                }],
            ),
            (
                "voltage",
                "fundamental (pu)",
                vec![
                    emt_plot::XySeries {
                        label: "load voltage",
                        x: &x,
                        y: &vl,
                    },
                    emt_plot::XySeries {
                        label: "PCC voltage",
                        x: &x,
                        y: &vp,
                    },
                ],
            ),
        ];
        for (what, y_label, series) in figs {
            let path = dir.join(format!("sweep_{what}_{}.png", key.replace('.', "_")));
            let fig = emt_plot::XyFigure {
                title: format!("{y_label} against {key}"),
                x_label: key.clone(),
                y_label: y_label.to_string(),
                series,
                log_x,
                size: (900, 600),
            };
            if let Err(e) = emt_plot::xy(&path, &fig) {
                eprintln!("warning: {}: plot not written: {e}", path.display());
            }
        }
    }
}

/// Print a short table and return exit 1 if any run failed.
fn report(path: &Path, rows: &[RunRow]) -> CmdResult {
    let failed: Vec<&RunRow> = rows.iter().filter(|r| r.outcome.is_err()).collect();
    let passed = rows
        .iter()
        .filter(|r| matches!(&r.outcome, Ok(m) if m.passed))
        .count();
    println!(
        "{} runs: {} ok ({} meeting every criterion), {} failed; table in {}",
        rows.len(),
        rows.len() - failed.len(),
        passed,
        failed.len(),
        path.display()
    );
    for r in &failed {
        if let Err(e) = &r.outcome {
            println!("  failed [{}]: {e}", r.params.join(", "));
        }
    }
    Ok(if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// `emt sweep merge DIR`.
fn merge(dir: &Path) -> CmdResult {
    let entries =
        std::fs::read_dir(dir).map_err(|e| Exit::bad_input(format!("{}: {e}", dir.display())))?;
    let mut shards: Vec<(usize, usize, PathBuf)> = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name
            .strip_prefix("shard-")
            .and_then(|r| r.strip_suffix(".csv"))
        else {
            continue;
        };
        let Some((k, n)) = rest.split_once("-of-") else {
            continue;
        };
        if let (Ok(k), Ok(n)) = (k.parse::<usize>(), n.parse::<usize>()) {
            shards.push((k, n, e.path()));
        }
    }
    let Some(&(_, n, _)) = shards.first() else {
        return Err(Exit::bad_input(format!(
            "{}: no shard-K-of-N.csv files",
            dir.display()
        )));
    };
    if shards.iter().any(|s| s.1 != n) {
        return Err(Exit::bad_input(format!(
            "{}: shard files of different N",
            dir.display()
        )));
    }
    shards.sort();
    let have: Vec<usize> = shards.iter().map(|s| s.0).collect();
    if have != (1..=n).collect::<Vec<_>>() {
        return Err(Exit::bad_input(format!(
            "{}: need shards 1..{n} of {n}, found {have:?}",
            dir.display()
        )));
    }
    let mut keys: Option<Vec<String>> = None;
    // the shards' common --set record (`Some(None)`: they have none)
    let mut fixed: Option<Option<String>> = None;
    let mut tables = Vec::new();
    for (_, _, p) in &shards {
        let whole = std::fs::read_to_string(p)
            .map_err(|e| Exit::bad_input(format!("{}: {e}", p.display())))?;
        let (record, text) = split_record(&whole);
        let record = record.map(str::to_string);
        if let Some(prev) = fixed.as_ref().filter(|prev| **prev != record) {
            let show = |r: &Option<String>| match r {
                Some(r) => format!("--set `{r}`"),
                None => "no --set record".to_string(),
            };
            return Err(Exit::bad_input(format!(
                "{}: computed with {}, the other shards with {}: shards of one sweep share \
                 their --set values",
                p.display(),
                show(&record),
                show(prev)
            )));
        }
        fixed = Some(record);
        let header: Vec<String> = text
            .lines()
            .next()
            .unwrap_or("")
            .split(',')
            .map(String::from)
            .collect();
        let np = header
            .iter()
            .position(|h| h == sweep::METRIC_COLUMNS[0])
            .ok_or_else(|| Exit::bad_input(format!("{}: not a sweep table", p.display())))?;
        let k = header[..np].to_vec();
        if keys.as_ref().is_some_and(|prev| *prev != k) {
            return Err(Exit::bad_input(format!(
                "{}: parameters differ from the other shards",
                p.display()
            )));
        }
        tables.push(sweep::from_csv(&p.display().to_string(), &k, text).map_err(Exit::bad_input)?);
        keys = Some(k);
    }
    let keys = keys.unwrap_or_default();
    // Every run of the grid is in exactly one shard: a parameter point seen twice means a shard was
    // copied under another name (its rows would be doubled and the real shard's missing).
    let mut seen = std::collections::HashSet::new();
    for ((_, _, p), t) in shards.iter().zip(&tables) {
        for r in t {
            if !seen.insert(r.params.clone()) {
                return Err(Exit::bad_input(format!(
                    "{}: the run {} = {:?} is also in another shard (the same shard twice?)",
                    p.display(),
                    keys.join(","),
                    r.params
                )));
            }
        }
    }
    let total: usize = tables.iter().map(Vec::len).sum();
    // Shard k (1-based) holds grid runs k-1, k-1+n, ...: interleave them back into grid order.
    let mut rows = Vec::with_capacity(total);
    for i in 0..total {
        let row = tables[i % n].get(i / n).ok_or_else(|| {
            Exit::bad_input(format!(
                "{}: shard sizes do not fit one grid",
                dir.display()
            ))
        })?;
        rows.push(row.clone());
    }
    let path = dir.join("sweep.csv");
    super::outdir::refuse_folders("sweep merge", &[&path, &dir.join("sweep.json")])?;
    let fixed = fixed.flatten();
    finish(dir, &path, fixed.as_deref(), &keys, &rows, true)?;
    report(&path, &rows)
}
