//! Linear controlled sources (issue 18) against ngspice: the netlists in `netlists/controlled/`
//! (an ideal transformer from E and F, a gyrator from two G, a CCVS-driven filter, an integrator on
//! a high-gain VCVS) run unchanged in `ngspice -b` and in `emt sim`; every recorded signal must
//! agree within 0.2 % RMS (the RMS of the difference over the RMS of ngspice's waveform, on emt's
//! time grid).

use crate::util::{emt, repo_root, require_tool, run, scratch};
use crate::xval::{read_table, resample};
use std::process::Command;

const RMS_TOL: f64 = 0.2e-2;

fn compare(netlist: &str, ng_file: &str) {
    require_tool(
        "ngspice",
        "install ngspice 39 (Debian/Ubuntu: `apt-get install ngspice`)",
    );
    let dir = scratch(&format!("controlled_{ng_file}"));
    let path = repo_root().join("netlists/controlled").join(netlist);
    let mut ng = Command::new("ngspice");
    ng.arg("-b").arg(&path).current_dir(&dir);
    let out = run(ng);
    let ng_path = dir.join(ng_file);
    assert!(
        out.status.success() && ng_path.exists(),
        "ngspice wrote no {ng_file}:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = dir.join("emt.csv");
    let mut c = emt();
    c.arg("sim").arg(&path).arg("-o").arg(&csv);
    let out = run(c);
    assert!(
        out.status.success(),
        "emt sim failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (ngt, et) = (read_table(&ng_path, false), read_table(&csv, true));
    assert_eq!(ngt.names, et.names, "the same signals in the same order");
    let mut failures = Vec::new();
    for k in 1..et.names.len() {
        let xn = resample(&ngt.cols[0], &ngt.cols[k], &et.cols[0]);
        let xe = &et.cols[k];
        let d: f64 = xe.iter().zip(&xn).map(|(a, b)| (a - b).powi(2)).sum();
        let r: f64 = xn.iter().map(|b| b * b).sum();
        let err = (d / r).sqrt();
        eprintln!(
            "  {netlist} {:<10} RMS difference {:.3e} % of ngspice's RMS",
            et.names[k],
            100.0 * err
        );
        if err.is_nan() || err > RMS_TOL {
            failures.push(format!("{}: {:.4} % RMS", et.names[k], 100.0 * err));
        }
    }
    assert!(failures.is_empty(), "{netlist}: {}", failures.join(", "));
}

#[test]
fn e_and_f_make_an_ideal_transformer() {
    compare("ideal_transformer.cir", "ctl_xfmr.txt");
}

#[test]
fn two_g_make_a_gyrator() {
    compare("gyrator.cir", "ctl_gyr.txt");
}

#[test]
fn h_drives_a_filter() {
    compare("ccvs_filter.cir", "ctl_ccvs.txt");
}

#[test]
fn a_high_gain_e_integrates() {
    compare("vcvs_integrator.cir", "ctl_int.txt");
}
