//! `emt thd` end to end: exact THD of synthetic signals (both modes, CSV and COMTRADE input,
//! non-uniform steps), agreement with numpy's FFT on an ngspice waveform, COMTRADE files read by
//! the Python `comtrade` package, the figure, and exit code 2 with a message on bad input.

use crate::util::{emt, repo_root, require_tool, run, scratch};
use emt_analysis::{write_comtrade, write_csv, ComtradeOptions, DataFormat, Revision, Waveform};
use std::f64::consts::PI;
use std::path::Path;
use std::process::Command;

/// DC 0.3, fundamental 1.0 at 50 Hz, 5th 0.04, 7th 0.03, interharmonic 125 Hz 0.02 and a
/// 25 Hz subharmonic 0.05 (below the fundamental: never counted).
fn signal(t: f64) -> f64 {
    let w = 2.0 * PI * 50.0;
    0.3 + (w * t + 0.2).sin()
        + 0.04 * (5.0 * w * t - 0.7).sin()
        + 0.03 * (7.0 * w * t + 1.1).cos()
        + 0.02 * (2.5 * w * t + 0.4).sin()
        + 0.05 * (0.5 * w * t).sin()
}
const EXACT_POWERGUI: f64 = 5.385164807134504; // 100 sqrt(0.04^2 + 0.03^2 + 0.02^2)
const EXACT_HARMONIC: f64 = 5.0; // 100 sqrt(0.04^2 + 0.03^2)

/// The synthetic signal at pseudo-random steps between 2.5 us and 7.5 us for 0.3 s.
fn synthetic(uniform: bool) -> Waveform {
    let mut w = Waveform::with_channels(&["v(load_a)", "other"], &["V", "A"]);
    let mut s: u64 = 987654321;
    let mut t = 0.0;
    let mut k = 0u64;
    while t <= 0.3 {
        w.push(t, &[signal(t), 1.0]).unwrap();
        k += 1;
        t = if uniform {
            k as f64 * 5e-5
        } else {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            t + 5e-6 * (0.5 + (s >> 11) as f64 / (1u64 << 53) as f64)
        };
    }
    w
}

fn thd_json(file: &Path, signal: &str, extra: &[&str]) -> serde_json::Value {
    let mut c = emt();
    c.arg("thd")
        .arg(file)
        .args(["--signal", signal, "--json"])
        .args(extra);
    let out = run(c);
    assert!(
        out.status.success(),
        "emt thd failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn thd_exact_for_synthetic_signals_in_both_modes() {
    let d = scratch("thd_synthetic");
    for uniform in [true, false] {
        let w = synthetic(uniform);
        let csv = d.join(format!("syn_{uniform}.csv"));
        write_csv(&csv, &w).unwrap();
        let cfg = d.join(format!("syn_{uniform}.cfg"));
        let opts = ComtradeOptions {
            format: DataFormat::Binary32,
            ..Default::default()
        };
        write_comtrade(&cfg, &w, &opts).unwrap();
        for file in [&csv, &cfg] {
            for (mode, exact) in [("powergui", EXACT_POWERGUI), ("harmonic", EXACT_HARMONIC)] {
                let j = thd_json(
                    file,
                    "v(load_a)",
                    &["--start", "0.1", "--cycles", "4", "--mode", mode],
                );
                let thd = j["thd_percent"].as_f64().unwrap();
                let e = rel(thd, exact);
                eprintln!(
                    "uniform={uniform} {} {mode}: THD {thd} % (exact {exact}), rel err {e:.2e}",
                    file.display()
                );
                assert!(e < 1e-4, "THD {thd} vs {exact}: rel {e:e}");
                assert!((j["fundamental"].as_f64().unwrap() - 1.0).abs() < 1e-4);
                assert!((j["dc"].as_f64().unwrap() - 0.3).abs() < 1e-4);
                assert_eq!(j["resampled"].as_bool().unwrap(), !uniform);
                let h = j["harmonics"].as_array().unwrap();
                assert_eq!(h.len(), 50);
                assert_eq!(h[4]["order"].as_u64(), Some(5));
                assert!((h[4]["frequency_hz"].as_f64().unwrap() - 250.0).abs() < 1e-12);
                assert!((h[4]["percent"].as_f64().unwrap() - 4.0).abs() < 1e-3);
                assert!((h[6]["magnitude"].as_f64().unwrap() - 0.03).abs() < 1e-5);
                // sin(w t + 0.2) = cos(w (t - ts) + w ts + 0.2 - pi/2), ts the window start.
                let ts = j["window_start"].as_f64().unwrap();
                let want = (2.0 * PI * 50.0 * ts + 0.2 - PI / 2.0 + PI).rem_euclid(2.0 * PI) - PI;
                let ph = j["fundamental_phase_deg"].as_f64().unwrap().to_radians();
                let diff = (ph - want + PI).rem_euclid(2.0 * PI) - PI;
                assert!(diff.abs() < 1e-4, "phase {ph} rad, expected {want} rad");
            }
        }
    }
}

fn require_python_module(m: &str) {
    require_tool("python3", "install Python 3");
    let ok = Command::new("python3")
        .args(["-c", &format!("import {m}")])
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        ok,
        "python3 module `{m}` is needed: python3 -m pip install -r tests/requirements.txt"
    );
}

#[test]
fn thd_matches_numpy_fft_of_an_ngspice_waveform() {
    require_tool("ngspice", "apt-get install ngspice");
    require_python_module("numpy");
    let d = scratch("thd_ngspice");
    let script = repo_root().join("tests/reference/ngspice_thd.py");
    let out = run({
        let mut c = Command::new("python3");
        c.arg(&script).arg(&d);
        c
    });
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("reference.json")).unwrap()).unwrap();
    let (start, cycles) = (
        r["start"].as_f64().unwrap().to_string(),
        r["cycles"].as_u64().unwrap().to_string(),
    );
    for name in ["uniform", "raw"] {
        let re = &r[name];
        for mode in ["powergui", "harmonic"] {
            let j = thd_json(
                &d.join(format!("{name}.csv")),
                "v(b)",
                &["--start", &start, "--cycles", &cycles, "--mode", mode],
            );
            let ours = j["thd_percent"].as_f64().unwrap();
            let numpy = re[format!("thd_percent_{mode}")].as_f64().unwrap();
            let e = rel(ours, numpy);
            eprintln!("ngspice {name} {mode}: emt THD {ours} %, numpy {numpy} %, rel diff {e:.2e}");
            assert!(
                e < 1e-9,
                "{name} {mode}: THD {ours} vs numpy {numpy} (rel {e:e})"
            );
            assert_eq!(j["samples_per_cycle"], re["samples_per_cycle"]);
            assert_eq!(j["window_start"].as_f64(), re["window_start"].as_f64());
            for k in ["fundamental", "dc"] {
                let (a, b) = (j[k].as_f64().unwrap(), re[k].as_f64().unwrap());
                assert!(
                    (a - b).abs() <= 1e-9 * re["fundamental"].as_f64().unwrap(),
                    "{name} {k}: {a} vs {b}"
                );
            }
            let (pa, pb) = (
                j["fundamental_phase_deg"].as_f64().unwrap(),
                re["fundamental_phase_deg"].as_f64().unwrap(),
            );
            assert!((pa - pb).abs() < 1e-7, "{name} phase {pa} vs {pb}");
            for (a, b) in j["harmonics"]
                .as_array()
                .unwrap()
                .iter()
                .zip(re["harmonics"].as_array().unwrap())
            {
                assert_eq!(a["order"], b["order"]);
                let (ma, mb) = (
                    a["magnitude"].as_f64().unwrap(),
                    b["magnitude"].as_f64().unwrap(),
                );
                assert!(
                    (ma - mb).abs() <= 1e-9 * re["fundamental"].as_f64().unwrap(),
                    "{name} h{}: {ma} vs {mb}",
                    a["order"]
                );
            }
        }
    }
}

#[test]
fn comtrade_files_load_in_python_comtrade() {
    require_python_module("comtrade");
    let d = scratch("thd_comtrade_py");
    for uniform in [true, false] {
        // A three-phase-like record: a large voltage, a current with an offset, a constant.
        let mut w = Waveform::with_channels(&["Va", "Ia", "Vdc"], &["kV", "A", "V"]);
        let mut t = 0.0;
        for k in 0..3000 {
            let x = 2.0 * PI * 50.0 * t;
            w.push(
                t,
                &[
                    8.98 * x.sin() + 0.1 * (5.0 * x).sin(),
                    250.0 * (x - 0.5).cos() + 12.0,
                    1800.0,
                ],
            )
            .unwrap();
            t = if uniform {
                (k + 1) as f64 * 2e-5
            } else {
                t + 1e-5 * (1.0 + 0.6 * (k as f64 * 0.31).sin())
            };
        }
        let exact = d.join(format!("exact_{uniform}.csv"));
        write_csv(&exact, &w).unwrap();
        let mut pairs = Vec::new();
        for (rev, fmt) in [
            (Revision::R1999, DataFormat::Ascii),
            (Revision::R1999, DataFormat::Binary),
            (Revision::R2013, DataFormat::Ascii),
            (Revision::R2013, DataFormat::Binary),
            (Revision::R2013, DataFormat::Binary32),
            (Revision::R2013, DataFormat::Float32),
        ] {
            let cfg = d.join(format!("rec_{uniform}_{rev:?}_{fmt:?}.cfg"));
            let opts = ComtradeOptions {
                revision: rev,
                format: fmt,
                station: "Feeder 11kV".into(),
                ..Default::default()
            };
            write_comtrade(&cfg, &w, &opts).unwrap();
            let ours = d.join(format!("ours_{uniform}_{rev:?}_{fmt:?}.csv"));
            write_csv(&ours, &emt_analysis::read_comtrade(&cfg).unwrap()).unwrap();
            pairs.push(format!("{}={}", cfg.display(), ours.display()));
        }
        let out = run({
            let mut c = Command::new("python3");
            c.arg(repo_root().join("tests/reference/comtrade_check.py"))
                .arg(&exact)
                .args(&pairs);
            c
        });
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        assert_eq!(text.lines().count(), 6, "{text}");
        for line in text.lines() {
            let j: serde_json::Value = serde_json::from_str(line).unwrap();
            eprintln!("{line}");
            assert_eq!(j["station"], "Feeder 11kV");
            assert_eq!(j["channels"], serde_json::json!(["Va", "Ia", "Vdc"]));
            assert_eq!(j["units"], serde_json::json!(["kV", "A", "V"]));
            assert_eq!(j["samples"].as_u64(), Some(3000));
            assert!(j["time_err"].as_f64().unwrap() < 1e-9, "{line}");
            for (i, e) in j["err_steps"].as_array().unwrap().iter().enumerate() {
                assert!(
                    e.as_f64().unwrap() <= 1.0 + 1e-6,
                    "channel {i} error beyond the scaling step: {line}"
                );
            }
            for v in j["vs_ours"].as_array().unwrap() {
                assert!(
                    v.as_f64().unwrap() <= 1e-12,
                    "python-comtrade and emt disagree: {line}"
                );
            }
        }
    }
}

#[test]
fn thd_plot_writes_a_png() {
    let d = scratch("thd_plot");
    let csv = d.join("s.csv");
    write_csv(&csv, &synthetic(true)).unwrap();
    let png = d.join("fft.png");
    let mut c = emt();
    c.arg("thd").arg(&csv).args([
        "--signal",
        "v(load_a)",
        "--start",
        "0.1",
        "--cycles",
        "4",
        "--max-order",
        "10",
        "--plot",
    ]);
    c.arg(&png);
    let out = run(c);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("THD = 5.3852 %"), "{text}");
    let bytes = std::fs::read(&png).unwrap();
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n") && bytes.len() > 10_000,
        "{} bytes",
        bytes.len()
    );
}

#[test]
fn thd_bad_inputs_exit_2_with_a_message() {
    let d = scratch("thd_bad");
    let csv = d.join("s.csv");
    write_csv(&csv, &synthetic(true)).unwrap();
    let bad_csv = d.join("bad.csv");
    std::fs::write(&bad_csv, "time,v\n0,1\n1e-3,abc\n").unwrap();
    let s = csv.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["nofile.csv", "--signal", "v"], "nofile.csv"),
        (vec![s, "--signal", "nope"], "unknown signal `nope`"),
        (
            vec![s, "--signal", "v(load_a)", "--cycles", "100"],
            "not inside the data",
        ),
        (vec![s, "--signal", "v(load_a)", "--f0", "0"], "f0"),
        (vec![s, "--signal", "v(load_a)", "--f0", "-50"], "f0"),
        (
            vec![s, "--signal", "v(load_a)", "--f0", "5000"],
            "samples per cycle",
        ),
        (
            vec![s, "--signal", "v(load_a)", "--start", "-1"],
            "not inside the data",
        ),
        (vec![s, "--signal", "v(load_a)", "--cycles", "0"], "cycles"),
        (
            vec![s, "--signal", "v(load_a)", "--plot", "x.jpg"],
            "unknown figure format",
        ),
        (vec![s, "--signal", "v(load_a)", "--mode", "ieee"], "ieee"),
        (
            vec![bad_csv.to_str().unwrap(), "--signal", "v"],
            "bad.csv:3:2",
        ),
        (vec!["x.txt", "--signal", "v"], "unknown waveform format"),
    ];
    for (args, needle) in cases {
        let mut c = emt();
        c.arg("thd").args(&args);
        let out = run(c);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: stderr lacks `{needle}`: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}
