//! `emt sweep FILE --param KEY=SPEC... [--samples N --seed S] [--jobs N] [-o DIR] [--shard K/N]
//! [--resume]` and `emt sweep merge DIR`: a parameter sweep of a DVR case (`.toml`, over its keys) or
//! of any netlist (over its top-level `.param`s, keeping its `.meas tran` results) on every core;
//! grid parameters form a full grid, random ones (`uniform:`, `normal:`, `choice:`) are sampled
//! `--samples` times at each grid point.
//!
//! Every run is isolated (`sweep_runner`), so a failing run becomes a `status=error` row and the
//! others go on. Rows are kept in table order whatever the completion order, and the table is
//! rewritten atomically after each finished run (`sweep.partial.csv`), so a killed sweep resumes
//! with `--resume` from what it had finished. Only metrics or measurements are kept per run.

use super::sweep_runner::{NetlistSweep, Runner};
use crate::exit::{CmdResult, Exit};
use emt_cases::sweep::{self, Columns, Layout, Param, Row, Sampling, Shard};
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
/// after it (its layout line first, if any).
pub(crate) fn split_record(text: &str) -> (Option<&str>, &str) {
    match text.strip_prefix(SET_MARK) {
        Some(rest) => {
            let (line, table) = rest.split_once('\n').unwrap_or((rest, ""));
            (Some(line), table)
        }
        None => (None, text),
    }
}

/// The table text: the `--set` record line (if any), the layout line (if any), then the CSV.
pub(crate) fn with_record(fixed: Option<&str>, layout: Option<&Layout>, csv: &str) -> String {
    let mut s = String::new();
    if let Some(f) = fixed {
        s.push_str(&format!("{SET_MARK}{f}\n"));
    }
    if let Some(l) = layout {
        s.push_str(&format!("{}{}\n", sweep::LAYOUT_MARK, l.text()));
    }
    s.push_str(csv);
    s
}

/// Arguments of `emt sweep`.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    sub: Option<Sub>,
    /// What to sweep: a DVR case file (`.toml`, e.g. `cases/case1_sag_rl.toml`) or a netlist with
    /// `.meas tran` lines (any other extension).
    #[arg(required = true, value_name = "CASE|NETLIST")]
    case: Option<PathBuf>,
    /// A swept parameter (a case key or a netlist's top-level `.param`): grid `KEY=start:stop:count`,
    /// `KEY=log:start:stop:count`, `KEY=a,b,c`, or random `KEY=uniform:LOW:HIGH`,
    /// `KEY=normal:MEAN:SD[:LOW:HIGH]`, `KEY=choice:a,b,c` (repeatable; grid parameters form a full
    /// grid, random ones are sampled --samples times at each grid point).
    #[arg(long = "param", value_name = "KEY=SPEC", required = true)]
    params: Vec<String>,
    /// A fixed override applied to every run, as in `emt run --set` (a netlist: `NAME=VALUE` of a
    /// top-level `.param`; repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Random samples per grid point (needed by, and only by, random SPECs).
    #[arg(long, value_name = "N")]
    samples: Option<usize>,
    /// Seed of the random samples (default 0): sample i depends only on the seed and i.
    #[arg(long, value_name = "S", requires = "samples")]
    seed: Option<u64>,
    /// Netlist sweeps: refuse runs needing more time steps than this.
    #[arg(long, value_name = "N", default_value_t = crate::exit::DEFAULT_MAX_STEPS)]
    max_steps: f64,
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

/// The sweep's kind and name: a case (`.toml`) or a netlist.
fn runner(args: &Args, path: &Path, runs: &sweep::Runs) -> Result<(Runner, String), Exit> {
    let is_case = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    if !is_case {
        let stem = path
            .file_stem()
            .map_or("netlist".into(), |s| s.to_string_lossy().into_owned());
        let first = runs.point(0);
        let n = NetlistSweep::new(path, &args.set, &first, args.max_steps)?;
        return Ok((Runner::Netlist(n), stem));
    }
    let base = emt_cases::case::load(path)
        .and_then(|c| c.with_overrides(&args.set))
        .map_err(Exit::bad_input)?;
    if base.study != "dvr" {
        return Err(Exit::bad_input(format!(
            "{}: emt sweep runs `study = \"dvr\"` cases, this one is `{}`",
            path.display(),
            base.study
        )));
    }
    // A key or value that no run can accept is bad input: check the first point before starting.
    let first = sweep::with_point(&base, &runs.point(0)).map_err(Exit::bad_input)?;
    emt_cases::dvr::load(&first).map_err(Exit::bad_input)?;
    let name = base.name.clone();
    Ok((Runner::Case(base), name))
}

/// Run `emt sweep`.
pub fn run(args: Args) -> CmdResult {
    if let Some(Sub::Merge { dir }) = args.sub {
        return super::sweep_merge::merge(&dir);
    }
    let path = args
        .case
        .clone()
        .ok_or_else(|| Exit::bad_input("emt sweep needs a CASE or NETLIST"))?;
    let is_case = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    let params: Vec<Param> = args
        .params
        .iter()
        .map(|p| {
            let p = sweep::parse_param(p)?;
            // netlist parameters are numbers (SPICE suffixes allowed in lists)
            if is_case {
                Ok(p)
            } else {
                p.numeric(|s| emt_netlist::parse_number(s.trim()))
            }
        })
        .collect::<Result<_, _>>()
        .map_err(Exit::bad_input)?;
    let sampling = args.samples.map(|samples| Sampling {
        samples,
        seed: args.seed.unwrap_or(0),
    });
    let runs = sweep::runs(&params, sampling).map_err(Exit::bad_input)?;
    let shard = args
        .shard
        .as_deref()
        .map(Shard::parse)
        .transpose()
        .map_err(Exit::bad_input)?;
    let (pool, jobs) = pool(args.jobs)?;
    let (runner, name) = runner(&args, &path, &runs)?;
    let cols = Columns {
        params: runs.columns.clone(),
        values: runner.value_columns(),
    };
    // the layout line: written for netlist and random sweeps (a DVR grid table keeps the old form)
    let layout =
        (matches!(runner, Runner::Netlist(_)) || sampling.is_some()).then(|| runs.layout.clone());

    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{name}-sweep")));
    super::outdir::refuse_non_folder("-o", &dir, &dir)?;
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

    let total = runs.points.len();
    let mine: Vec<usize> = (0..total)
        .filter(|i| shard.is_none_or(|s| s.contains(*i)))
        .collect();
    let mut done: Vec<Option<Row>> = vec![None; total];
    // The fixed overrides, recorded on the first line of every table and checked by --resume.
    let fixed = args.set.join(" ");
    if args.resume {
        for p in [&final_path, &partial_path] {
            resume_from(p, &fixed, layout.as_ref(), &cols, &runs, &mut done)?;
        }
    }
    let todo: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|&i| done[i].is_none())
        .collect();
    eprintln!(
        "sweep {}: {} runs in the {}, {} in this {}, {} to run on {} job(s) -> {}",
        name,
        total,
        if sampling.is_some() { "sweep" } else { "grid" },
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
            let row = runner.run(&runs.point(i), runs.points[i].clone());
            // the table is written under the lock: two workers finishing together would otherwise
            // share the temporary file (one rename then fails) or put an older table over a newer one
            let mut st = state.lock().unwrap_or_else(|p| p.into_inner());
            st[i] = Some(row);
            let rows: Vec<Row> = mine.iter().filter_map(|&j| st[j].clone()).collect();
            let text = with_record(Some(&fixed), layout.as_ref(), &sweep::to_csv(&cols, &rows));
            if let Err(e) = emt_analysis::atomic::write_atomic(&partial_path, text.as_bytes()) {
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
    let rows: Vec<Row> = mine.iter().filter_map(|&i| done[i].clone()).collect();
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
    let table = Table {
        fixed: Some(&fixed),
        layout: layout.as_ref(),
        cols: &cols,
        full: &runs.layout,
    };
    finish(&dir, &final_path, &table, &rows, shard.is_none())?;
    let _ = std::fs::remove_file(&partial_path);
    report(&final_path, &cols, &rows)
}

/// Take the finished rows of the table at `p` (if there is one) into `done`; a table of another
/// sweep (other `--set` values, layout or columns) is refused.
fn resume_from(
    p: &Path,
    fixed: &str,
    layout: Option<&Layout>,
    cols: &Columns,
    runs: &sweep::Runs,
    done: &mut [Option<Row>],
) -> Result<(), Exit> {
    let text = match std::fs::read_to_string(p) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        // Not UTF-8 or unreadable: refuse rather than silently rerun everything.
        Err(e) => {
            return Err(Exit::bad_input(format!(
                "{}: cannot resume from this table: {e}",
                p.display()
            )))
        }
    };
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
    let (have, table) = sweep::split_layout(table);
    let want = layout.map(Layout::text);
    if have != want.as_deref() {
        return Err(Exit::bad_input(format!(
            "{}: computed with layout `{}`, this sweep's is `{}` (other --samples, --seed or \
             parameters): rerun without --resume",
            p.display(),
            have.unwrap_or("a DVR grid"),
            want.as_deref().unwrap_or("a DVR grid")
        )));
    }
    let (c, rows) = sweep::from_csv(&p.display().to_string(), cols.params.len(), table)
        .map_err(Exit::bad_input)?;
    if c != *cols {
        return Err(Exit::bad_input(format!(
            "{}: header `{}` does not match this sweep's `{}`",
            p.display(),
            c.header().join(","),
            cols.header().join(",")
        )));
    }
    for r in rows {
        if let Some(i) = runs.points.iter().position(|g| *g == r.params) {
            done[i] = Some(r);
        }
    }
    Ok(())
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

/// What a final table is written with: its record lines and columns, and the sweep's layout (for the
/// JSON's statistics and the figures).
pub(crate) struct Table<'a> {
    /// The `--set` record (if known).
    pub fixed: Option<&'a str>,
    /// The layout line (netlist and random sweeps).
    pub layout: Option<&'a Layout>,
    /// The columns.
    pub cols: &'a Columns,
    /// The layout (also for a DVR grid sweep, which writes no layout line).
    pub full: &'a Layout,
}

/// Write the final table and for a whole sweep the JSON and the plots.
pub(crate) fn finish(
    dir: &Path,
    csv_path: &Path,
    t: &Table,
    rows: &[Row],
    whole: bool,
) -> Result<(), Exit> {
    let fail =
        |p: &Path, e: std::io::Error| Exit::failed(format!("{}: cannot write: {e}", p.display()));
    let text = with_record(t.fixed, t.layout, &sweep::to_csv(t.cols, rows));
    emt_analysis::atomic::write_atomic(csv_path, text.as_bytes()).map_err(|e| fail(csv_path, e))?;
    if whole {
        let json = dir.join("sweep.json");
        emt_analysis::atomic::write_atomic(&json, sweep::to_json(t.cols, t.full, rows).as_bytes())
            .map_err(|e| fail(&json, e))?;
        super::sweep_plots::plots(dir, t.cols, t.full, rows);
    }
    Ok(())
}

/// Print a short table and return exit 1 if any run failed.
pub(crate) fn report(path: &Path, cols: &Columns, rows: &[Row]) -> CmdResult {
    let failed: Vec<&Row> = rows.iter().filter(|r| !r.ok).collect();
    let passed = cols.values.iter().position(|c| c == "passed").map(|j| {
        rows.iter()
            .filter(|r| r.ok && r.values.get(j) == Some(&sweep::Cell::Bool(true)))
            .count()
    });
    println!(
        "{} runs: {} ok{}, {} failed; table in {}",
        rows.len(),
        rows.len() - failed.len(),
        passed.map_or(String::new(), |p| format!(" ({p} meeting every criterion)")),
        failed.len(),
        path.display()
    );
    for r in &failed {
        println!("  failed [{}]: {}", r.params.join(", "), r.error);
    }
    Ok(if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
