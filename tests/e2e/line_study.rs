//! The 400 kV, 150 km line energisation study (issue 17, `netlists/lines/energisation_400kv.inc`):
//! the three-phase Bergeron `.emt line` against a coupled pi-section cascade of the same data,
//! without and with closing resistors. Targets of issue 17: receiving-end peaks within 3 %,
//! waveforms within 5 % RMS. The cascade here has 320 sections (a 1.6 us section travel time at
//! the 1 us step), the largest that keeps the test short; `scripts/line_energisation.py` gives the
//! convergence table up to 2560 sections (docs/validation.md, "Line energisation study"), where
//! the Bergeron line is 0.9 % (peaks) and 3.5 % (RMS) from the converged cascade.

use crate::util::{emt, repo_root, run, scratch};
use std::path::Path;

/// Peak phase-to-ground voltage of the rated 400 kV, V.
const PU: f64 = 400e3 * 0.816_496_580_927_726; // sqrt(2/3)
const SECTIONS: u32 = 320;
const PEAK_TOL: f64 = 0.03;
const RMS_TOL: f64 = 0.05;

/// The receiving-end voltages (one column per phase) of the study circuit.
fn simulate(dir: &Path, usepi: u32, pir: u32) -> Vec<[f64; 3]> {
    let inc = repo_root().join("netlists/lines/energisation_400kv.inc");
    let net = dir.join(format!("e_{usepi}_{pir}.cir"));
    std::fs::write(
        &net,
        format!(
            "line study variant\n.param usepi={usepi} nsec={SECTIONS} pir={pir}\n.include \"{}\"\n.end\n",
            inc.display()
        ),
    )
    .unwrap();
    let csv = dir.join(format!("e_{usepi}_{pir}.csv"));
    let mut c = emt();
    c.arg("sim").arg(&net).arg("-o").arg(&csv);
    for p in ["a", "b", "c"] {
        c.args(["--probe", &format!("v(rcv_{p})")]);
    }
    let out = run(c);
    assert!(
        out.status.success(),
        "emt sim {}: {}",
        net.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("time,v(rcv_a),v(rcv_b),v(rcv_c)"),
        "header"
    );
    lines
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|s| s.parse().unwrap()).collect();
            [f[1], f[2], f[3]]
        })
        .collect()
}

/// Max |v| of each phase, pu.
fn peaks(v: &[[f64; 3]]) -> [f64; 3] {
    let mut p = [0.0f64; 3];
    for row in v {
        for k in 0..3 {
            p[k] = p[k].max(row[k].abs() / PU);
        }
    }
    p
}

/// Per-phase RMS of `v - r` relative to the RMS of `r`.
fn rms_err(v: &[[f64; 3]], r: &[[f64; 3]]) -> [f64; 3] {
    assert_eq!(v.len(), r.len(), "same time grid");
    let mut e = [0.0; 3];
    for k in 0..3 {
        let (mut num, mut den) = (0.0, 0.0);
        for (a, b) in v.iter().zip(r) {
            num += (a[k] - b[k]).powi(2);
            den += b[k].powi(2);
        }
        e[k] = (num / den).sqrt();
    }
    e
}

/// Bergeron against the pi cascade for closing without (`pir` = 0) or with (1) resistors; the
/// largest peak in pu, for the literature check of the caller.
fn compare(name: &str, pir: u32) -> f64 {
    let dir = scratch(name);
    let berg = simulate(&dir, 0, pir);
    let pi = simulate(&dir, 1, pir);
    let (pb, pp) = (peaks(&berg), peaks(&pi));
    let e = rms_err(&berg, &pi);
    eprintln!("pir={pir}: Bergeron peaks {pb:.3?} pu, pi {SECTIONS} {pp:.3?} pu, RMS diff {e:.4?}");
    for k in 0..3 {
        let d = (pb[k] / pp[k] - 1.0).abs();
        assert!(
            d <= PEAK_TOL,
            "phase {k}: Bergeron peak {:.4} pu vs pi {:.4} pu ({:.2} %)",
            pb[k],
            pp[k],
            d * 100.0
        );
        assert!(
            e[k] <= RMS_TOL,
            "phase {k}: RMS difference {:.2} %",
            e[k] * 100.0
        );
    }
    pb.into_iter().fold(0.0, f64::max)
}

#[test]
fn energisation_bergeron_matches_pi_cascade_without_closing_resistors() {
    let peak = compare("line_study_plain", 0);
    // the band the literature gives for uncontrolled energisation of an open line (2-3 pu)
    assert!((2.0..3.0).contains(&peak), "largest peak {peak:.3} pu");
}

#[test]
fn energisation_bergeron_matches_pi_cascade_with_closing_resistors() {
    let peak = compare("line_study_pir", 1);
    // closing resistors bring it well below the uncontrolled case (literature: about 1.5-2 pu)
    assert!(peak < 2.0, "largest peak {peak:.3} pu");
}
