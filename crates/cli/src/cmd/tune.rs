//! `emt tune CASE --param KEY=LOW:HIGH [--index ise|iae|itae] [--particles P] [--iterations I] [--seed S]
//! [--jobs N] [-o DIR]`: the thesis's particle-swarm search (section 5.4) in which every evaluation is a
//! whole simulation of the case; the objective (the index of the load-voltage error during the event)
//! is `emt_cases::tune`. This command parses, runs the swarm, prints and writes.
//! Deterministic for a given seed whatever `--jobs` is (the swarm and each simulation are).

use crate::exit::{CmdResult, Exit};
use emt_cases::sweep;
use emt_cases::tune::{case_at, evaluate, ErrorIndex};
use emt_control::pso::{self, PsoOptions};
use std::path::PathBuf;
use std::process::ExitCode;

/// The error index minimised.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Index {
    /// Integral of the squared error.
    Ise,
    /// Integral of the absolute error.
    Iae,
    /// Integral of time times the absolute error.
    Itae,
}

/// Largest swarm (`--particles`).
pub const MAX_PARTICLES: usize = 10_000;
/// Most swarm iterations (`--iterations`); with [`MAX_PARTICLES`] the simulation count stays far
/// below 2^64.
pub const MAX_ITERATIONS: usize = 100_000;

/// Arguments of `emt tune`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The case file, e.g. `cases/case1_sag_rl.toml`.
    pub case: PathBuf,
    /// A tuned parameter and its range, `KEY=LOW:HIGH` (repeatable), e.g. `controller.lambda=2e-5:1e-3`.
    #[arg(long = "param", value_name = "KEY=LOW:HIGH", required = true)]
    pub params: Vec<String>,
    /// The error index to minimise.
    #[arg(long, value_enum, default_value = "ise")]
    pub index: Index,
    /// Swarm size.
    #[arg(long, default_value_t = 8)]
    pub particles: usize,
    /// Swarm iterations after the initial evaluation.
    #[arg(long, default_value_t = 10)]
    pub iterations: usize,
    /// Seed of the swarm's random stream.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Parallel simulations (default: all cores).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// A fixed override applied to every evaluation (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Output folder (default `out/<case>-tune`).
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: Option<PathBuf>,
}

fn parse_range(arg: &str) -> Result<(String, f64, f64), Exit> {
    let bad = |m: &str| Exit::bad_input(format!("--param {arg}: {m}"));
    let (key, range) = arg
        .split_once('=')
        .ok_or_else(|| bad("expected KEY=LOW:HIGH"))?;
    let (lo, hi) = range
        .split_once(':')
        .ok_or_else(|| bad("expected KEY=LOW:HIGH"))?;
    let lo: f64 = lo.trim().parse().map_err(|_| bad("LOW is not a number"))?;
    let hi: f64 = hi.trim().parse().map_err(|_| bad("HIGH is not a number"))?;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(bad("need finite LOW < HIGH"));
    }
    let key = key.trim();
    if key.is_empty() {
        return Err(bad("empty key"));
    }
    Ok((key.to_string(), lo, hi))
}

impl From<Index> for ErrorIndex {
    fn from(i: Index) -> ErrorIndex {
        match i {
            Index::Ise => ErrorIndex::Ise,
            Index::Iae => ErrorIndex::Iae,
            Index::Itae => ErrorIndex::Itae,
        }
    }
}

/// Run `emt tune`.
pub fn run(args: Args) -> CmdResult {
    let ranges: Vec<(String, f64, f64)> = args
        .params
        .iter()
        .map(|p| parse_range(p))
        .collect::<Result<_, _>>()?;
    if args.particles == 0 || args.iterations == 0 {
        return Err(Exit::bad_input(
            "--particles and --iterations must be at least 1",
        ));
    }
    if args.particles > MAX_PARTICLES {
        return Err(Exit::bad_input(format!(
            "--particles: {} is more than {MAX_PARTICLES}",
            args.particles
        )));
    }
    if args.iterations > MAX_ITERATIONS {
        return Err(Exit::bad_input(format!(
            "--iterations: {} is more than {MAX_ITERATIONS}",
            args.iterations
        )));
    }
    let (pool, jobs) = super::sweep::pool(args.jobs)?;
    let base = emt_cases::case::load(&args.case)
        .and_then(|c| c.with_overrides(&args.set))
        .map_err(Exit::bad_input)?;
    if base.study != "dvr" {
        return Err(Exit::bad_input(format!(
            "{}: emt tune runs `study = \"dvr\"` cases",
            args.case.display()
        )));
    }
    let keys: Vec<String> = ranges.iter().map(|r| r.0.clone()).collect();
    let lower: Vec<f64> = ranges.iter().map(|r| r.1).collect();
    let upper: Vec<f64> = ranges.iter().map(|r| r.2).collect();
    // Keys that the case does not accept are bad input: check both corners before simulating anything.
    for x in [&lower, &upper] {
        let f = case_at(&base, &keys, x).map_err(Exit::bad_input)?;
        emt_cases::dvr::load(&f).map_err(Exit::bad_input)?;
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-tune", base.name)));
    std::fs::create_dir_all(&dir)
        .map_err(|e| Exit::bad_input(format!("{}: cannot create folder: {e}", dir.display())))?;

    let total = args.particles * (args.iterations + 1);
    eprintln!(
        "tune {}: {} particles x {} iterations = up to {total} simulations on {jobs} job(s)",
        base.name,
        args.particles,
        args.iterations + 1
    );
    let bar = super::sweep::progress_bar(total, "simulations");
    let opts = PsoOptions {
        particles: args.particles,
        iterations: args.iterations,
        seed: args.seed,
        parallel: true,
        ..PsoOptions::default()
    };
    // Ctrl-C: the simulations already running finish, every later evaluation is skipped (infinite
    // cost), and the best point found so far is reported; no result file is written.
    if let Err(e) = crate::interrupt::install() {
        eprintln!("warning: {e}");
    }
    let simulated = std::sync::atomic::AtomicUsize::new(0);
    let objective = |x: &[f64]| {
        if crate::interrupt::requested() {
            return f64::INFINITY;
        }
        let v = evaluate(&base, &keys, x, args.index.into()).unwrap_or(f64::INFINITY);
        simulated.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        bar.inc(1);
        v
    };
    let result = pool
        .install(|| pso::minimize(objective, &lower, &upper, &opts))
        .map_err(Exit::bad_input)?;
    bar.finish_and_clear();
    if crate::interrupt::requested() {
        eprintln!(
            "emt tune: interrupted ({}) after {} of up to {total} simulations; best so far: {} with {} = {:.6e}; no result file written",
            crate::interrupt::reason(),
            simulated.into_inner(),
            point_text(&keys, &result.best),
            format!("{:?}", args.index).to_uppercase(),
            result.best_value
        );
        return Ok(ExitCode::from(crate::interrupt::exit_code()));
    }
    if !result.best_value.is_finite() {
        return Err(Exit::failed(
            "every evaluation failed: no run of the case succeeded inside the ranges",
        ));
    }

    // The best run again, for its summary.
    let best_file = case_at(&base, &keys, &result.best).map_err(Exit::failed)?;
    let best_case = emt_cases::dvr::load(&best_file).map_err(Exit::failed)?;
    let best =
        emt_cases::dvr::run(&best_file.name, &best_case, &mut |_| {}).map_err(Exit::failed)?;

    let index_name = format!("{:?}", args.index).to_lowercase();
    let mut csv = format!("iteration,best_{index_name}\n");
    for (i, v) in result.history.iter().enumerate() {
        csv.push_str(&format!("{i},{}\n", sweep::format_number(*v)));
    }
    let json = serde_json::json!({
        "case": base.name,
        "index": index_name,
        "params": keys,
        "lower": lower,
        "upper": upper,
        "best": result.best,
        "best_value": result.best_value,
        "evaluations": result.evaluations,
        "particles": args.particles,
        "iterations": args.iterations,
        "seed": args.seed,
        "history": result.history,
        "best_summary": best.summary,
    });
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        emt_analysis::atomic::write_atomic(&p, bytes)
            .map_err(|e| Exit::failed(format!("{}: cannot write: {e}", p.display())))
    };
    write("convergence.csv", csv.as_bytes())?;
    write("tune.json", format!("{json:#}\n").as_bytes())?;
    write(
        "best_summary.json",
        format!("{:#}\n", serde_json::json!(best.summary)).as_bytes(),
    )?;
    let it: Vec<f64> = (0..result.history.len()).map(|i| i as f64).collect();
    let fig = emt_plot::XyFigure {
        title: format!(
            "PSO convergence: best {} of the load-voltage error",
            index_name.to_uppercase()
        ),
        x_label: "iteration".into(),
        y_label: index_name.to_uppercase(),
        series: vec![emt_plot::XySeries {
            label: "best so far",
            x: &it,
            y: &result.history,
        }],
        log_x: false,
        size: (900, 600),
    };
    let png = dir.join("convergence.png");
    if let Err(e) = emt_plot::xy(&png, &fig) {
        eprintln!("warning: {}: plot not written: {e}", png.display());
    }
    println!(
        "best {}: {} with {} = {:.6e} after {} simulations; best run: THD {:.3} %, load voltage {:.4} pu, response {} ms; written to {}",
        if keys.len() == 1 { "value" } else { "values" },
        point_text(&keys, &result.best),
        index_name.to_uppercase(),
        result.best_value,
        result.evaluations,
        best.summary.thd_percent,
        best.summary.load_voltage_pu,
        best.summary.response_time_ms.map_or("-".into(), |r| format!("{r:.2}")),
        dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// `key = value, ...` of a point of the search (values to 7 significant digits).
fn point_text(keys: &[String], point: &[f64]) -> String {
    let parts: Vec<String> = keys
        .iter()
        .zip(point)
        .map(|(k, v)| format!("{k} = {v:.6e}"))
        .collect();
    parts.join(", ")
}
