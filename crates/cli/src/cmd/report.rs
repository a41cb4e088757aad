//! The default job (`emt` with no arguments): the thesis reproduction report. Runs the four DVR cases of
//! `cases/` with the IMC (each case's default) and with the PI controller, prints our figures beside the
//! thesis's (THD, fundamental, load voltage, response time), and writes every run's outputs under
//! `out/<case>/` (IMC) and `out/<case>_pi/`, plus `out/report.md` and `out/report.json`. The sags are
//! also run (shortened, no outputs) with the thesis's control law (no PCC feed-forward) for the
//! thesis's IMC-against-PI comparison of the response times.

use super::check::{default_cases, load_all};
use super::run_dvr::{simulate, write_outputs};
use crate::exit::{CmdResult, Exit};
use emt_cases::dvr::DvrOutcome;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The PI's margins to each criterion (limit - value for upper limits, value - limit for lower ones;
/// positive: within), e.g. `THD +0.31 %, load +0.05 pu, response -1.93 ms, ITIC +0.12 pu`.
fn margins(s: &emt_cases::dvr::Summary) -> String {
    let parts: Vec<String> = s
        .criteria
        .iter()
        .map(|c| {
            let (label, unit, lower) = match c.name.as_str() {
                "thd_percent" => ("THD", "%", false),
                "load_voltage_pu" => ("load", "pu", true),
                "response_time_ms" => ("response", "ms", false),
                "itic" => ("ITIC", "pu", true),
                other => (other, "", false),
            };
            match c.value {
                Some(v) => {
                    let m = if lower { v - c.limit } else { c.limit - v };
                    format!("{label} {m:+.2} {unit}")
                }
                None => format!("{label} not reached"),
            }
        })
        .collect();
    format!("comparison: {}", parts.join(", "))
}

/// The overrides of the thesis-law runs: the feed-forward off (the thesis's fixed-amplitude delta
/// scheme) and the run shortened to the sag's response (a 2-cycle THD window from 0.34 s).
const THESIS_LAW: [&str; 3] = [
    "controller.feedforward=false",
    "sim.t_stop=0.4",
    "thd.cycles=2",
];

/// The sags' response times with the default control law and with the thesis's (no feed-forward),
/// IMC beside PI.
fn thesis_law_table(md: &mut String, outs: &[DvrOutcome], law: &[DvrOutcome]) {
    if law.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "\nResponse times of the sags, ms: the default delta scheme feeds the PCC phasor forward, so both \
         controllers respond alike; the thesis's finding (the IMC faster than the PI) is a property of its \
         control law, the fixed-amplitude delta scheme (`--set controller.feedforward=false`; runs shortened \
         to 0.4 s: {}).\n",
        THESIS_LAW.join(" ")
    );
    let _ = writeln!(
        md,
        "| case | IMC default | PI default | IMC thesis's law | PI thesis's law | thesis (IMC) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    let find = |set: &[DvrOutcome], case: &str, ctl: &str| {
        set.iter()
            .find(|o| o.summary.case == case && o.summary.controller == ctl)
            .map(|o| opt(o.summary.response_time_ms, 2))
            .unwrap_or_else(|| "-".into())
    };
    for o in law.iter().filter(|o| o.summary.controller == "imc") {
        let case = o.summary.case.as_str();
        let _ = writeln!(
            md,
            "| {case} | {} | {} | {} | {} | {} |",
            find(outs, case, "imc"),
            find(outs, case, "pi"),
            find(law, case, "imc"),
            find(law, case, "pi"),
            o.case
                .thesis
                .as_ref()
                .and_then(|t| t.response_time_ms)
                .map_or("-".into(), |r| format!("< {r}")),
        );
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".to_string(), |x| format!("{x:.digits$}"))
}

/// Run the reproduction report.
pub fn run() -> CmdResult {
    let cases_dir = Path::new("cases");
    if !cases_dir.is_dir() {
        return Err(Exit::bad_input(
            "the reproduction report reads cases/ in the current folder: run `emt` (or `cargo run --release`) from the repository root",
        ));
    }
    let paths: Vec<PathBuf> = default_cases(cases_dir)?;
    if paths.is_empty() {
        return Err(Exit::bad_input("no DVR case files with criteria in cases/"));
    }
    let mut jobs = Vec::new();
    for kind in ["imc", "pi"] {
        for c in load_all(&paths, &[format!("controller.kind={kind}")])? {
            jobs.push((kind, false, c));
        }
    }
    // the thesis's control law (no feed-forward) on the sags, IMC and PI, shortened to the sag's
    // response (no outputs written): the thesis's comparison of the response times
    let sags: Vec<PathBuf> = paths
        .iter()
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().contains("sag"))
        })
        .cloned()
        .collect();
    for kind in ["imc", "pi"] {
        let mut sets = vec![format!("controller.kind={kind}")];
        sets.extend(THESIS_LAW.iter().map(|s| s.to_string()));
        for c in load_all(&sags, &sets)? {
            jobs.push((kind, true, c));
        }
    }
    println!(
        "emt reproduction report: {} DVR cases x IMC and PI, and the sags with the thesis's control law ({} runs, two at a time)",
        paths.len(),
        jobs.len()
    );
    let results: Vec<Result<DvrOutcome, Exit>> = jobs
        .par_iter()
        .map(|(kind, thesis_law, c)| {
            let out = simulate(c, false, crate::exit::DEFAULT_MAX_STEPS)?;
            if *thesis_law {
                return Ok(out);
            }
            let dir = if *kind == "imc" {
                c.name.clone()
            } else {
                format!("{}_{kind}", c.name)
            };
            write_outputs(&out, &Path::new("out").join(dir))?;
            Ok(out)
        })
        .collect();
    let mut outs = Vec::new();
    let mut law = Vec::new();
    for (r, job) in results.into_iter().zip(&jobs) {
        if job.1 {
            law.push(r?);
        } else {
            outs.push(r?);
        }
    }
    let mut md = String::new();
    let _ = writeln!(md, "# Thesis reproduction report (generated by `emt`)\n");
    let _ = writeln!(
        md,
        "The thesis's controller is the IMC: its rows are checked against the criteria (pass/fail). The PI \
         is the thesis's point of comparison: its rows give each figure's margin to the same limits \
         (positive: within), not a verdict; its slower response to the sags is the thesis's finding.\n"
    );
    let _ = writeln!(
        md,
        "| case | ctl | THD % (a, b, c) | thesis THD % | fundamental pu | thesis fund. pu | load pu | PCC pu | response ms | thesis response ms | worst ITIC margin pu | criteria | wall s / sim s |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut imc_pass = true;
    for o in &outs {
        let s = &o.summary;
        let th = o.case.thesis.as_ref();
        let imc = s.controller == "imc";
        if imc {
            imc_pass &= s.passed;
        }
        let verdict = if imc {
            let failed: Vec<&str> = s
                .criteria
                .iter()
                .filter(|c| !c.passed)
                .map(|c| c.name.as_str())
                .collect();
            if failed.is_empty() {
                "pass".to_string()
            } else {
                format!("FAIL: {}", failed.join(", "))
            }
        } else {
            margins(s)
        };
        let itic = s
            .criteria
            .iter()
            .find(|c| c.name == "itic")
            .and_then(|c| c.value)
            .map_or("-".into(), |v| format!("{v:+.3}"));
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} ({:.2}, {:.2}, {:.2}) | {} | {:.4} | {} | {:.4} | {:.4} | {} | {} | {} | {} | {:.2} |",
            s.case,
            s.controller,
            s.thd_percent,
            s.thd_percent_phases[0],
            s.thd_percent_phases[1],
            s.thd_percent_phases[2],
            opt(th.map(|t| t.thd_percent), 2),
            s.fundamental_pu,
            opt(th.map(|t| t.fundamental_pu), 4),
            s.load_voltage_pu,
            s.pcc_voltage_pu,
            opt(s.response_time_ms, 2),
            th.and_then(|t| t.response_time_ms).map_or("-".into(), |r| format!("< {r}")),
            itic,
            verdict,
            s.wall_time_s / o.case.sim.t_stop
        );
    }
    thesis_law_table(&mut md, &outs, &law);
    let _ = writeln!(
        md,
        "\nWall times were measured with two runs in parallel on a shared machine; `emt run` alone gives the single-run figure."
    );
    let _ = writeln!(
        md,
        "\n{}",
        if imc_pass {
            "The reproduction holds: the IMC meets every criterion in all four cases."
        } else {
            "The reproduction does NOT hold: the IMC misses a criterion (FAIL in the table)."
        }
    );
    print!("{md}");
    std::fs::create_dir_all("out").map_err(|e| Exit::failed(format!("out: {e}")))?;
    emt_analysis::atomic::write_atomic("out/report.md".as_ref(), md.as_bytes())
        .map_err(|e| Exit::failed(format!("out/report.md: {e}")))?;
    let json: Vec<_> = outs.iter().map(|o| &o.summary).collect();
    let text = serde_json::to_string_pretty(&json).map_err(Exit::failed)?;
    emt_analysis::atomic::write_atomic("out/report.json".as_ref(), (text + "\n").as_bytes())
        .map_err(|e| Exit::failed(format!("out/report.json: {e}")))?;
    eprintln!("wrote out/report.md, out/report.json and out/<case>[_pi]/");
    Ok(ExitCode::SUCCESS)
}
