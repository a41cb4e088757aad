//! `emt design` and the emt-control analysis against python-control: the reference script
//! `tests/reference/control_reference.py` defines the cases and computes the reference values; this
//! test runs it, computes the same quantities in Rust (library for plain loops, the CLI for designs)
//! and compares with the tolerances stated below.

use crate::util::{emt, repo_root, run, scratch};
use emt_control::analysis::Response;
use emt_control::Tf;
use serde_json::Value;
use std::process::Command;

/// Run the reference script (python-control), failing loudly with the install hint if it is missing.
fn reference() -> Value {
    let probe = Command::new("python3")
        .args(["-c", "import control, numpy, scipy"])
        .output();
    let ok = probe.as_ref().map(|o| o.status.success()).unwrap_or(false);
    assert!(
        ok,
        "python3 with python-control is needed by this test: python3 -m pip install -r tests/requirements.txt ({:?})",
        probe.map(|o| String::from_utf8_lossy(&o.stderr).to_string())
    );
    let script = repo_root().join("tests/reference/control_reference.py");
    let out = Command::new("python3")
        .arg(&script)
        .output()
        .expect("run python3");
    assert!(
        out.status.success(),
        "reference script failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("reference JSON")
}

fn f(v: &Value, k: &str) -> Option<f64> {
    v.get(k).and_then(Value::as_f64)
}

fn coeffs(v: &Value, k: &str) -> Vec<f64> {
    v[k].as_array()
        .unwrap_or_else(|| panic!("{k}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn join(c: &[f64]) -> String {
    c.iter()
        .map(|x| format!("{x:e}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Compare one field; `tol(reference)` is the allowed absolute difference. Both null is a match.
fn check(
    case: &str,
    field: &str,
    got: Option<f64>,
    want: Option<f64>,
    tol: f64,
    fails: &mut Vec<String>,
    table: &mut Vec<String>,
) {
    match (got, want) {
        (None, None) => table.push(format!(
            "{case:32} {field:22} {:>16} {:>16}",
            "null", "null"
        )),
        (Some(g), Some(w)) => {
            table.push(format!(
                "{case:32} {field:22} {g:16.9e} {w:16.9e}  diff {:.2e} (tol {tol:.1e})",
                (g - w).abs()
            ));
            if (g - w).abs() > tol || !g.is_finite() {
                fails.push(format!(
                    "{case}: {field} = {g} vs python-control {w} (|diff| {} > tol {tol})",
                    (g - w).abs()
                ));
            }
        }
        (g, w) => fails.push(format!("{case}: {field} = {g:?} vs python-control {w:?}")),
    }
}

fn run_json(args: &[String]) -> Value {
    let mut c = emt();
    c.args(args);
    let out = run(c);
    assert!(
        out.status.success(),
        "emt {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("emt {args:?}: bad JSON {e}"))
}

#[test]
fn analysis_and_designs_match_python_control() {
    let doc = reference();
    let mut fails = Vec::new();
    let mut table = Vec::new();
    for c in doc["cases"].as_array().expect("cases") {
        let name = c["name"].as_str().unwrap();
        let r = &c["reference"];
        let dt = f(r, "dt_s").unwrap();
        let got: Value = match c["kind"].as_str().unwrap() {
            "loop" => {
                let l0 = Tf::new(&coeffs(c, "num"), &coeffs(c, "den")).unwrap();
                let resp = Response::Loop { l0, delay: 0.0 };
                let (m, _, _) = resp.step_metrics().unwrap();
                let g = resp.margins().unwrap();
                serde_json::json!({
                    "rise_time_s": m.rise_time, "settling_time_s": m.settling_time,
                    "overshoot_percent": m.overshoot_percent, "peak_time_s": m.peak_time,
                    "gain_margin_db": g.gain_margin_db(), "phase_margin_deg": g.phase_margin_deg,
                    "gain_crossover_rad_s": g.gain_crossover, "phase_crossover_rad_s": g.phase_crossover,
                    "ms_db": resp.ms().unwrap().db(), "mt_db": resp.mt().unwrap().db(),
                })
            }
            "imc" => run_json(&[
                "design".into(),
                "imc".into(),
                "--plant-num".into(),
                join(&coeffs(c, "num")),
                "--plant-den".into(),
                join(&coeffs(c, "den")),
                "--delay".into(),
                format!("{:e}", f(c, "delay").unwrap()),
                "--lambda".into(),
                format!("{:e}", f(c, "lambda").unwrap()),
                "--order".into(),
                c["order"].to_string(),
                "--json".into(),
            ]),
            kind @ ("imc-pid" | "cohen-coon") => {
                let mut a: Vec<String> = vec!["design".into(), kind.into()];
                for k in ["k", "tau", "theta", "lambda"] {
                    if let Some(v) = f(c, k) {
                        a.push(format!("--{k}"));
                        a.push(format!("{v:e}"));
                    }
                }
                a.extend([
                    "--form".into(),
                    c["form"].as_str().unwrap().into(),
                    "--json".into(),
                ]);
                run_json(&a)
            }
            other => panic!("unknown case kind {other}"),
        };
        // Tolerances: python-control's step_info does not interpolate (its times are multiples of
        // its grid step dt), so times agree within 2 dt + 0.05 %; overshoot within 0.02 %-points;
        // margins within 1e-3 dB / deg; crossovers within 1e-4 relative; Ms, Mt within 1e-3 dB.
        let time_tol = |w: Option<f64>| 2.0 * dt + 5e-4 * w.unwrap_or(0.0).abs();
        for k in ["rise_time_s", "settling_time_s", "peak_time_s"] {
            check(
                name,
                k,
                f(&got, k),
                f(r, k),
                time_tol(f(r, k)),
                &mut fails,
                &mut table,
            );
        }
        check(
            name,
            "overshoot_percent",
            f(&got, "overshoot_percent"),
            f(r, "overshoot_percent"),
            0.02,
            &mut fails,
            &mut table,
        );
        for k in ["gain_margin_db", "phase_margin_deg", "ms_db", "mt_db"] {
            check(name, k, f(&got, k), f(r, k), 1e-3, &mut fails, &mut table);
        }
        for k in ["gain_crossover_rad_s", "phase_crossover_rad_s"] {
            let tol = 1e-4 * f(r, k).unwrap_or(0.0).abs();
            check(name, k, f(&got, k), f(r, k), tol, &mut fails, &mut table);
        }
        // PID parameters: exact formulas on both sides for FOPDT rules (1e-12); for IMC the python
        // side goes through python-control's minreal (pole-zero cancellation to ~1e-8), hence 1e-6.
        let pid_rel = if c["kind"] == "imc" { 1e-6 } else { 1e-12 };
        for k in ["kc", "tau_i_s", "tau_d_s", "tau_f_s"] {
            if r.get(k).is_some() {
                let tol = pid_rel * f(r, k).unwrap().abs() + 1e-15;
                check(name, k, f(&got, k), f(r, k), tol, &mut fails, &mut table);
            }
        }
    }
    eprintln!(
        "{:32} {:22} {:>16} {:>16}\n{}",
        "case",
        "field",
        "emt",
        "python-control",
        table.join("\n")
    );
    assert!(
        fails.is_empty(),
        "{} mismatches:\n{}",
        fails.len(),
        fails.join("\n")
    );
}

fn lc_args(lambda: &str) -> Vec<String> {
    // L = 3 mH, R = 1 ohm, C = 20 uF: G = (1/LC)/(s^2 + (R/L) s + 1/LC)
    let (l, r, c) = (3e-3f64, 1.0f64, 20e-6f64);
    vec![
        "design".into(),
        "imc".into(),
        "--plant-num".into(),
        format!("{:e}", 1.0 / (l * c)),
        "--plant-den".into(),
        format!("1 {:e} {:e}", r / l, 1.0 / (l * c)),
        "--lambda".into(),
        lambda.into(),
    ]
}

#[test]
fn thesis_lc_filter_design_across_lambda() {
    // The chapter's rise 0.348 ms / settling 0.589 ms fit lambda ~ 1e-4 s, not its stated 1e-3 s.
    for (lam, rise, settle) in [(1e-4, 3.3579e-4, 5.8339e-4), (1e-3, 3.3579e-3, 5.8339e-3)] {
        let mut a = lc_args(&format!("{lam:e}"));
        a.push("--json".into());
        let j = run_json(&a);
        let g = |k: &str| f(&j, k).unwrap();
        assert!(
            (g("rise_time_s") - rise).abs() < 1e-4 * rise,
            "{}",
            g("rise_time_s")
        );
        assert!(
            (g("settling_time_s") - settle).abs() < 1e-4 * settle,
            "{}",
            g("settling_time_s")
        );
        assert_eq!(g("overshoot_percent"), 0.0);
        assert!(j["peak_time_s"].is_null());
        // Finite phase margin 76.35 deg (the chapter prints 180), infinite gain margin.
        assert!((g("phase_margin_deg") - 76.3454).abs() < 1e-3);
        assert!(j["gain_margin_db"].is_null());
        // kc = RC/(2 lambda), tau_i = RC, tau_d = L/R, tau_f = lambda/2.
        assert!((g("kc") - 1e-5 / lam).abs() < 1e-9 * g("kc"));
        assert!((g("tau_i_s") - 2e-5).abs() < 1e-15);
        assert!((g("tau_d_s") - 3e-3).abs() < 1e-12);
        assert!((g("tau_f_s") - lam / 2.0).abs() < 1e-15);
        // Ms = sqrt(4/3) = 1.2494 dB (the chapter's 1.23 dB).
        assert!((g("ms_db") - 20.0 * (4.0f64 / 3.0).sqrt().log10()).abs() < 1e-6);
    }
    // Text report and the Bode figure.
    let dir = scratch("design_bode");
    let png = dir.join("bode.png");
    let mut a = lc_args("1e-4");
    a.extend(["--bode".into(), png.display().to_string()]);
    let mut c = emt();
    c.args(&a);
    let out = run(c);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("PID equivalent") && text.contains("phase margin 76.3454 deg"),
        "{text}"
    );
    let bytes = std::fs::read(&png).expect("bode png");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(bytes.len() > 10_000);
}

#[test]
fn second_source_imc_pid_numbers() {
    // Kc = 0.9658, tau_I = 2.26 min, tau_D = 0.2839 min for 2.688 e^{-40 s}/(115 s + 1) with lambda = 32 s.
    let j = run_json(
        &[
            "design", "imc-pid", "--k", "2.688", "--tau", "115", "--theta", "40", "--lambda", "32",
            "--json",
        ]
        .map(String::from),
    );
    // kc = 0.965831 -> 0.9658; td = 0.283951 min is printed truncated as 0.2839.
    let trunc4 = |x: f64| (x * 1e4).floor() / 1e4;
    assert!((f(&j, "kc").unwrap() - 0.9658).abs() < 5e-5);
    assert_eq!(trunc4(f(&j, "tau_d_s").unwrap() / 60.0), 0.2839);
    // tau_I = tau + theta/2 = 135 s = 2.25 min (printed 2.26).
    assert!((f(&j, "tau_i_s").unwrap() - 135.0).abs() < 1e-12);
    assert_eq!(j["controller_num"].as_array().unwrap().len(), 3);
}

#[test]
fn bad_arguments_exit_2_with_a_message() {
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "design",
                "imc",
                "--plant-num",
                "1",
                "--plant-den",
                "1 1",
                "--lambda",
                "0",
            ],
            "lambda",
        ),
        (
            vec![
                "design",
                "imc",
                "--plant-num",
                "1",
                "--plant-den",
                "1 1",
                "--lambda",
                "-1",
            ],
            "lambda",
        ),
        (
            vec![
                "design",
                "imc",
                "--plant-num",
                "1",
                "--plant-den",
                "1 -1",
                "--lambda",
                "1",
            ],
            "unstable",
        ),
        (
            vec![
                "design",
                "imc",
                "--plant-num",
                "1 0 0",
                "--plant-den",
                "1 1",
                "--lambda",
                "1",
            ],
            "not proper",
        ),
        (
            vec![
                "design",
                "imc",
                "--plant-num",
                "1",
                "--plant-den",
                "0 0",
                "--lambda",
                "1",
            ],
            "zeros",
        ),
        (
            vec![
                "design",
                "imc",
                "--plant-num",
                "1 x",
                "--plant-den",
                "1 1",
                "--lambda",
                "1",
            ],
            "--plant-num",
        ),
        (
            vec![
                "design",
                "imc",
                "--plant-num",
                "1",
                "--plant-den",
                "1 1",
                "--lambda",
                "1",
                "--order",
                "0",
            ],
            "order",
        ),
        (
            vec![
                "design", "imc-pid", "--k", "1", "--tau", "-5", "--theta", "1", "--lambda", "1",
            ],
            "tau",
        ),
        (
            vec![
                "design", "imc-pid", "--k", "1", "--tau", "5", "--theta", "1", "--lambda", "0",
            ],
            "lambda",
        ),
        (
            vec![
                "design",
                "cohen-coon",
                "--k",
                "1",
                "--tau",
                "5",
                "--theta",
                "0",
            ],
            "theta",
        ),
    ];
    for (args, needle) in cases {
        let mut c = emt();
        c.args(&args);
        let out = run(c);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: `{err}` should mention `{needle}`"
        );
    }
}
