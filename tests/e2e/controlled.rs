//! Linear controlled sources (issue 18) against ngspice: the netlists in `netlists/controlled/`
//! (an ideal transformer from E and F, a gyrator from two G, a CCVS-driven filter, an integrator on
//! a high-gain VCVS) run unchanged in `ngspice -b` and in `emt sim`; every recorded signal must
//! agree within 0.2 % RMS (the RMS of the difference over the RMS of ngspice's waveform, on emt's
//! time grid).

use crate::xval::{rms_error, run_both_in};

const RMS_TOL: f64 = 0.2e-2;

fn compare(netlist: &str, ng_file: &str) {
    let (ngt, et) = run_both_in("controlled", ng_file, netlist, ng_file);
    assert_eq!(ngt.names, et.names, "the same signals in the same order");
    let mut failures = Vec::new();
    for k in 1..et.names.len() {
        let err = rms_error(&et.cols[0], &et.cols[k], &ngt.cols[0], &ngt.cols[k]);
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
