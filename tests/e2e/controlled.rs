//! Linear controlled sources (issue 18) against ngspice: the netlists in `netlists/controlled/`
//! (an ideal transformer from E and F, a gyrator from two G, a CCVS-driven filter, an integrator on
//! a high-gain VCVS) run unchanged in `ngspice -b` and in `emt sim`; every recorded signal must
//! agree within 0.2 % RMS (the RMS of the difference over the RMS of ngspice's waveform, on emt's
//! time grid).

use crate::xval::{agrees_with_ngspice, rms_error, run_both_in};

const RMS_TOL: f64 = 0.2e-2;

fn compare(netlist: &str, ng_file: &str) {
    agrees_with_ngspice("controlled", netlist, ng_file, RMS_TOL);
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

#[test]
fn w_switches_when_its_source_current_crosses_the_thresholds() {
    // the switching instants (v(o) crossing 1 V, interpolated in both outputs) within one step
    // (5 us), and every row but the one recorded right after each instant within 0.2 % RMS: that
    // row blends the states before and after the switching (interpolated switching, docs/models.md)
    let (ngt, et) = run_both_in("controlled", "csw", "current_switch.cir", "ctl_csw.txt");
    assert_eq!(ngt.names, et.names);
    let crossings = |t: &[f64], v: &[f64]| -> Vec<f64> {
        (1..t.len())
            .filter(|&k| (v[k - 1] - 1.0) * (v[k] - 1.0) < 0.0)
            .map(|k| t[k - 1] + (1.0 - v[k - 1]) / (v[k] - v[k - 1]) * (t[k] - t[k - 1]))
            .collect()
    };
    let (ce, cn) = (
        crossings(&et.cols[0], &et.cols[1]),
        crossings(&ngt.cols[0], &ngt.cols[1]),
    );
    eprintln!("  W1 switching instants: emt {ce:?}, ngspice {cn:?}");
    assert_eq!(ce.len(), cn.len(), "the same number of switchings");
    assert!(ce.len() >= 8, "the switch must switch: {ce:?}");
    for (a, b) in ce.iter().zip(&cn) {
        assert!(
            (a - b).abs() < 5e-6,
            "switching at {a} s in emt, {b} s in ngspice"
        );
    }
    // the rows to compare: not the first row at or after a switching instant
    let t = &et.cols[0];
    let keep: Vec<usize> = (0..t.len())
        .filter(|&k| k == 0 || !ce.iter().any(|&c| t[k - 1] < c && c <= t[k]))
        .collect();
    let pick = |v: &[f64]| keep.iter().map(|&k| v[k]).collect::<Vec<f64>>();
    let tk = pick(t);
    for k in 1..et.names.len() {
        let err = rms_error(&tk, &pick(&et.cols[k]), &ngt.cols[0], &ngt.cols[k]);
        eprintln!(
            "  current_switch.cir {:<8} RMS difference {:.3e} % ({} of {} rows)",
            et.names[k],
            100.0 * err,
            keep.len(),
            t.len()
        );
        assert!(
            !err.is_nan() && err <= RMS_TOL,
            "{}: {:.4} % RMS",
            et.names[k],
            100.0 * err
        );
    }
}
