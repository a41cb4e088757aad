//! Cross-validation against ngspice: the netlists in `netlists/xval/` run unchanged in `ngspice -b`
//! (their `.control` block writes the probes with `wrdata`) and in `emt sim`; the fundamental (magnitude
//! and phase) and, for the diode bridge and the PWM H-bridge, the THD of each compared signal must agree
//! over the whole 50 Hz cycles after the first 5 (tolerances of issue 3: 0.2 %, 0.2 degrees, 0.3 THD
//! percentage points).

use crate::util::{emt, repo_root, require_tool, run, scratch};
use std::path::Path;
use std::process::Command;

const F0: f64 = 50.0;
const SETTLE_CYCLES: f64 = 5.0;
const MAG_TOL: f64 = 0.2e-2; // relative
const PHASE_TOL_DEG: f64 = 0.2;
const THD_TOL_POINTS: f64 = 0.3;

/// Columns of a whitespace (ngspice `wrdata` with `wr_singlescale` and `wr_vecnames`) or comma (emt CSV)
/// separated table with a header line.
pub(crate) struct Table {
    pub names: Vec<String>,
    pub cols: Vec<Vec<f64>>,
}

pub(crate) fn read_table(path: &Path, comma: bool) -> Table {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines.next().expect("header line");
    let split = |l: &str| -> Vec<String> {
        if comma {
            // labels like "v(a,b)" are quoted
            let mut out = Vec::new();
            let mut cur = String::new();
            let mut q = false;
            for c in l.chars() {
                match c {
                    '"' => q = !q,
                    ',' if !q => out.push(std::mem::take(&mut cur)),
                    c => cur.push(c),
                }
            }
            out.push(cur);
            out
        } else {
            l.split_whitespace().map(str::to_string).collect()
        }
    };
    let names: Vec<String> = split(header)
        .iter()
        .map(|s| s.trim().to_ascii_lowercase())
        .collect();
    let mut cols = vec![Vec::new(); names.len()];
    for l in lines {
        let f: Vec<&str> = if comma {
            l.split(',').collect()
        } else {
            l.split_whitespace().collect()
        };
        if f.len() != names.len() {
            continue;
        }
        for (c, s) in cols.iter_mut().zip(f) {
            c.push(
                s.trim()
                    .parse::<f64>()
                    .unwrap_or_else(|e| panic!("{}: bad number `{s}`: {e}", path.display())),
            );
        }
    }
    Table { names, cols }
}

/// Linear interpolation of (t, x) at the sorted times `at`.
pub(crate) fn resample(t: &[f64], x: &[f64], at: &[f64]) -> Vec<f64> {
    let mut k = 0;
    at.iter()
        .map(|&ta| {
            while k + 2 < t.len() && t[k + 1] < ta {
                k += 1;
            }
            let (t0, t1) = (t[k], t[k + 1]);
            if t1 <= t0 {
                return x[k + 1];
            }
            let w = ((ta - t0) / (t1 - t0)).clamp(0.0, 1.0);
            x[k] + w * (x[k + 1] - x[k])
        })
        .collect()
}

/// Relative waveform error: RMS(emt - ngspice) / RMS(ngspice), ngspice resampled at emt's rows.
pub(crate) fn rms_error(t: &[f64], xe: &[f64], tn: &[f64], xn: &[f64]) -> f64 {
    let xn = resample(tn, xn, t);
    let (mut d2, mut n2) = (0.0, 0.0);
    for (e, n) in xe.iter().zip(&xn) {
        d2 += (e - n) * (e - n);
        n2 += n * n;
    }
    (d2 / n2).sqrt()
}

/// Harmonic phasors (peak amplitude, phase in degrees of a cosine) of h*F0 for h = 1..=hmax, over the
/// uniformly sampled window `x` starting at `t0`, `dt` apart, an integer number of cycles long.
pub(crate) fn phasors(x: &[f64], t0: f64, dt: f64, hmax: usize) -> Vec<(f64, f64)> {
    let n = x.len() as f64;
    (1..=hmax)
        .map(|h| {
            let w = 2.0 * std::f64::consts::PI * h as f64 * F0;
            let (mut re, mut im) = (0.0, 0.0);
            for (k, v) in x.iter().enumerate() {
                let th = w * (t0 + k as f64 * dt);
                re += v * th.cos();
                im -= v * th.sin();
            }
            let (re, im) = (2.0 * re / n, 2.0 * im / n);
            ((re * re + im * im).sqrt(), im.atan2(re).to_degrees())
        })
        .collect()
}

fn thd_percent(p: &[(f64, f64)]) -> f64 {
    let h: f64 = p[1..].iter().map(|(a, _)| a * a).sum();
    100.0 * h.sqrt() / p[0].0
}

struct Compare {
    /// Column label (as in both files).
    signal: &'static str,
    /// Compare the THD too (harmonics 2..=hmax).
    thd_hmax: Option<usize>,
}

/// `emt sim netlist args... -o csv`, required to succeed; its table.
pub(crate) fn sim_table(netlist: &Path, args: &[&str], csv: &Path) -> Table {
    let mut c = emt();
    c.arg("sim").arg(netlist).args(args).arg("-o").arg(csv);
    let out = run(c);
    assert!(
        out.status.success(),
        "emt sim {} failed: {}",
        netlist.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    read_table(csv, true)
}

/// Run `netlist` (in `netlists/xval/`) unchanged in `ngspice -b`, which writes `ng_file`, and in
/// `emt sim`; returns (ngspice's table, emt's table), checked to have the same columns.
pub(crate) fn run_both(case: &str, netlist: &str, ng_file: &str) -> (Table, Table) {
    run_both_in("xval", case, netlist, ng_file)
}

/// [`run_both`] for a netlist in `netlists/<folder>/`.
pub(crate) fn run_both_in(
    folder: &str,
    case: &str,
    netlist: &str,
    ng_file: &str,
) -> (Table, Table) {
    require_tool(
        "ngspice",
        "install ngspice 39 (Debian/Ubuntu: `apt-get install ngspice`)",
    );
    let dir = scratch(&format!("{folder}_{case}"));
    let path = repo_root().join("netlists").join(folder).join(netlist);
    // ngspice writes `ng_file` into its working directory
    let mut ng = Command::new("ngspice");
    ng.arg("-b").arg(&path).current_dir(&dir);
    let out = run(ng);
    let ng_path = dir.join(ng_file);
    assert!(
        out.status.success() && ng_path.exists(),
        "ngspice wrote no {ng_file}:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let et = sim_table(&path, &[], &dir.join("emt.csv"));
    let ngt = read_table(&ng_path, false);
    assert_eq!(
        ngt.names.len(),
        et.names.len(),
        "column counts: ngspice {:?}, emt {:?}",
        ngt.names,
        et.names
    );
    (ngt, et)
}

/// Run `netlists/<folder>/<netlist>` in ngspice and emt ([`run_both_in`]), and require every signal
/// (the same ones in the same order) within `tol` RMS of ngspice's, relative to its RMS, printing
/// each difference; emt's table.
pub(crate) fn agrees_with_ngspice(folder: &str, netlist: &str, ng_file: &str, tol: f64) -> Table {
    let (ngt, et) = run_both_in(folder, ng_file, netlist, ng_file);
    assert_eq!(ngt.names, et.names, "the same signals in the same order");
    let mut failures = Vec::new();
    for k in 1..et.names.len() {
        let err = rms_error(&et.cols[0], &et.cols[k], &ngt.cols[0], &ngt.cols[k]);
        eprintln!(
            "  {netlist} {:<10} RMS difference {:.3e} % of ngspice's RMS",
            et.names[k],
            100.0 * err
        );
        if err.is_nan() || err > tol {
            failures.push(format!("{}: {:.4} % RMS", et.names[k], 100.0 * err));
        }
    }
    assert!(failures.is_empty(), "{netlist}: {}", failures.join(", "));
    et
}

/// The column of `signal` (spaces ignored) in `names`; panics naming `who` if there is none.
pub(crate) fn column(names: &[String], signal: &str, who: &str) -> usize {
    names
        .iter()
        .position(|n| n.replace(' ', "") == signal)
        .unwrap_or_else(|| panic!("{who} has no column {signal} ({names:?})"))
}

/// Run `netlist` in ngspice and emt and compare the listed signals; panics with the failures.
fn cross_validate(case: &str, netlist: &str, ng_file: &str, signals: &[Compare]) {
    let (ngt, et) = run_both(case, netlist, ng_file);
    let t = &et.cols[0];
    let dt = t[1] - t[0];
    let tstop = *t.last().expect("rows");
    let period = 1.0 / F0;
    let cycles = ((tstop - SETTLE_CYCLES * period) / period + 1e-9).floor();
    assert!(cycles >= 4.0, "only {cycles} cycles to compare");
    let t0 = SETTLE_CYCLES * period;
    let m = (cycles * period / dt).round() as usize;
    let k0 = (t0 / dt).round() as usize;
    assert!(k0 + m <= t.len(), "window outside the emt rows");
    let at: Vec<f64> = t[k0..k0 + m].to_vec();
    let mut failures = Vec::new();
    eprintln!("case ({case}) {netlist}: {cycles} cycles from {t0} s, dt {dt} s");
    for s in signals {
        let ie = column(&et.names, s.signal, "emt");
        let ing = column(&ngt.names, s.signal, "ngspice");
        let xe = &et.cols[ie][k0..k0 + m];
        let xn = resample(&ngt.cols[0], &ngt.cols[ing], &at);
        let hmax = s.thd_hmax.unwrap_or(1);
        let pe = phasors(xe, t0, dt, hmax);
        let pn = phasors(&xn, t0, dt, hmax);
        let mag_err = (pe[0].0 - pn[0].0) / pn[0].0;
        let mut dph = pe[0].1 - pn[0].1;
        dph -= 360.0 * (dph / 360.0).round();
        let mut line = format!(
            "  {:<10} fundamental emt {:.6e} ngspice {:.6e} (error {:+.4} %), phase emt {:+.4} ngspice {:+.4} deg (error {:+.4} deg)",
            s.signal,
            pe[0].0,
            pn[0].0,
            100.0 * mag_err,
            pe[0].1,
            pn[0].1,
            dph
        );
        if mag_err.abs() > MAG_TOL {
            failures.push(format!(
                "({case}) {}: fundamental magnitude differs by {:+.4} % (tolerance 0.2 %)",
                s.signal,
                100.0 * mag_err
            ));
        }
        if dph.abs() > PHASE_TOL_DEG {
            failures.push(format!(
                "({case}) {}: fundamental phase differs by {dph:+.4} deg (tolerance 0.2 deg)",
                s.signal
            ));
        }
        if let Some(h) = s.thd_hmax {
            let (te, tn) = (thd_percent(&pe), thd_percent(&pn));
            line.push_str(&format!(
                ", THD(2..{h}) emt {te:.4} % ngspice {tn:.4} % (difference {:+.4} points)",
                te - tn
            ));
            if (te - tn).abs() > THD_TOL_POINTS {
                failures.push(format!(
                    "({case}) {}: THD differs by {:+.4} percentage points (tolerance 0.3)",
                    s.signal,
                    te - tn
                ));
            }
        }
        eprintln!("{line}");
    }
    assert!(
        failures.is_empty(),
        "cross-validation against ngspice failed:\n{}",
        failures.join("\n")
    );
}

#[test]
fn xval_a_three_phase_rl_load() {
    let s = ["v(la)", "v(lb)", "v(lc)", "i(vsa)", "i(vsb)", "i(vsc)"];
    let sig: Vec<Compare> = s
        .iter()
        .map(|s| Compare {
            signal: s,
            thd_hmax: None,
        })
        .collect();
    cross_validate("a", "a_rl_load.cir", "xval_a.txt", &sig);
}

#[test]
fn xval_b_six_diode_bridge() {
    let sig = [
        Compare {
            signal: "v(pa)",
            thd_hmax: Some(50),
        },
        Compare {
            signal: "i(vsa)",
            thd_hmax: Some(50),
        },
        Compare {
            signal: "i(vsb)",
            thd_hmax: Some(50),
        },
        Compare {
            signal: "i(vsc)",
            thd_hmax: Some(50),
        },
    ];
    cross_validate("b", "b_diode_bridge.cir", "xval_b.txt", &sig);
}

#[test]
fn xval_c_switched_three_phase_fault() {
    let s = ["v(la)", "v(lb)", "v(lc)", "i(vsa)", "i(vsb)", "i(vsc)"];
    let sig: Vec<Compare> = s
        .iter()
        .map(|s| Compare {
            signal: s,
            thd_hmax: None,
        })
        .collect();
    cross_validate("c", "c_rl_fault.cir", "xval_c.txt", &sig);
}

#[test]
fn xval_d_pwm_h_bridge() {
    let sig = [
        Compare {
            signal: "v(o1,b)",
            thd_hmax: Some(200),
        },
        Compare {
            signal: "i(vsns)",
            thd_hmax: Some(200),
        },
        Compare {
            signal: "v(a,b)",
            thd_hmax: None,
        },
    ];
    cross_validate("d", "d_hbridge_pwm.cir", "xval_d.txt", &sig);
}

#[test]
fn dft_helpers_recover_a_known_signal() {
    // 3 A at 50 Hz, phase 30 deg (cosine reference), plus 5 % 5th harmonic: THD 5 %
    let dt = 1e-5;
    let t0 = 0.1;
    let m = (0.1 / dt) as usize;
    let x: Vec<f64> = (0..m)
        .map(|k| {
            let t = t0 + k as f64 * dt;
            let w = 2.0 * std::f64::consts::PI * F0 * t;
            3.0 * (w + 30f64.to_radians()).cos() + 0.15 * (5.0 * w).sin()
        })
        .collect();
    let p = phasors(&x, t0, dt, 10);
    assert!(
        (p[0].0 - 3.0).abs() < 1e-9 && (p[0].1 - 30.0).abs() < 1e-9,
        "{:?}",
        p[0]
    );
    assert!((thd_percent(&p) - 5.0).abs() < 1e-9);
    let t: Vec<f64> = (0..=10).map(|k| k as f64).collect();
    let y: Vec<f64> = t.iter().map(|v| 2.0 * v).collect();
    assert_eq!(resample(&t, &y, &[0.5, 3.25, 10.0]), vec![1.0, 6.5, 20.0]);
}
