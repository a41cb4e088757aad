//! `emt check [CASE...]`: run case files (default: every DVR case in `cases/` that has criteria), print
//! a table of their acceptance criteria, and exit 1 if any criterion fails.

use crate::exit::{CmdResult, Exit};
use emt_cases::case::{self, CaseFile};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `emt check`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Case files; default: every `cases/*.toml` with `study = "dvr"` and a `[criteria]` table.
    pub cases: Vec<PathBuf>,
    /// Override a parameter in every case, e.g. `--set controller.kind=pi` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// The DVR case files in `dir` that carry criteria, sorted by name.
pub fn default_cases(dir: &Path) -> Result<Vec<PathBuf>, Exit> {
    let rd =
        std::fs::read_dir(dir).map_err(|e| Exit::bad_input(format!("{}: {e}", dir.display())))?;
    let mut out = Vec::new();
    for entry in rd.flatten() {
        let p = entry.path();
        if p.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let c = case::load(&p).map_err(Exit::bad_input)?;
        let has_criteria = c
            .table()
            .map(|t| t.contains_key("criteria"))
            .unwrap_or(false);
        if c.study == "dvr" && has_criteria {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

/// Load the case files with the overrides; a non-DVR case is bad input.
pub fn load_all(paths: &[PathBuf], set: &[String]) -> Result<Vec<CaseFile>, Exit> {
    paths
        .iter()
        .map(|p| {
            let c = case::load(p)
                .and_then(|c| c.with_overrides(set))
                .map_err(Exit::bad_input)?;
            if c.study != "dvr" {
                return Err(Exit::bad_input(format!(
                    "{}: `emt check` runs DVR cases; this one is study `{}` (use `emt run`)",
                    p.display(),
                    c.study
                )));
            }
            Ok(c)
        })
        .collect()
}

/// Run `emt check`.
pub fn run(args: Args) -> CmdResult {
    let paths = if args.cases.is_empty() {
        default_cases(Path::new("cases"))?
    } else {
        args.cases.clone()
    };
    if paths.is_empty() {
        return Err(Exit::bad_input(
            "no case files with criteria found in cases/",
        ));
    }
    let cases = load_all(&paths, &args.set)?;
    // validate every case before running any
    for c in &cases {
        emt_cases::dvr::load(c).map_err(super::run_dvr::exit_of)?;
    }
    let results: Vec<_> = cases
        .par_iter()
        .map(|c| super::run_dvr::simulate(c, false, crate::exit::DEFAULT_MAX_STEPS))
        .collect();
    println!(
        "{:<30} {:<5} {:<17} {:>10} {:>8} {:>6}",
        "case", "ctl", "criterion", "value", "limit", ""
    );
    let mut failed = 0;
    for (c, r) in cases.iter().zip(results) {
        let out = r?;
        let s = &out.summary;
        for cr in &s.criteria {
            let value = cr.value.map_or("null".to_string(), |v| format!("{v:.4}"));
            println!(
                "{:<30} {:<5} {:<17} {:>10} {:>8} {:>6}",
                c.name,
                s.controller,
                cr.name,
                value,
                cr.limit,
                if cr.passed { "pass" } else { "FAIL" }
            );
            if let Some(e) = &cr.event {
                println!("    {}", super::run_dvr::itic_event_text(e));
            }
            if !cr.passed {
                failed += 1;
            }
        }
    }
    if failed > 0 {
        println!("{failed} criteria failed");
        Ok(ExitCode::from(1))
    } else {
        println!("all criteria met");
        Ok(ExitCode::SUCCESS)
    }
}
