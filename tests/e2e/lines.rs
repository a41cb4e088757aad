//! Transmission lines (issue 17) end to end. Cross-validation against ngspice: the netlists
//! `netlists/xval/line_*.cir` run unchanged in `ngspice -b` and in `emt sim` (the helpers of
//! `xval`), and each signal's waveform must agree over the whole run: the RMS of the difference
//! (ngspice resampled linearly onto emt's grid) relative to the RMS of ngspice's waveform, within
//! 0.5 % for the lossless `T` cases and 2 % for the lossy `O`/LTRA case (emt's Bergeron line with
//! lumped resistance against ngspice's exact convolution). Then the Ferranti rise of a 300 km
//! lossy line through a netlist against the exact distributed-line phasor solution (0.3 %).

use crate::util::{emt, repo_root, run, scratch};
use crate::xval::{column, phasors, read_table, rms_error, run_both};

const T_TOL: f64 = 0.5e-2;
const LTRA_TOL: f64 = 2e-2;
const FERRANTI_TOL: f64 = 0.3e-2;

/// Run `netlist` in both simulators and check every signal's relative RMS error against `tol`.
fn waveforms_agree(case: &str, netlist: &str, ng_file: &str, signals: &[&str], tol: f64) {
    let (ngt, et) = run_both(case, netlist, ng_file);
    let t = &et.cols[0];
    eprintln!(
        "case ({case}) {netlist}: {} emt rows, {} ngspice rows",
        t.len(),
        ngt.cols[0].len()
    );
    let mut failures = Vec::new();
    for s in signals {
        let ie = column(&et.names, s, "emt");
        let ing = column(&ngt.names, s, "ngspice");
        let err = rms_error(t, &et.cols[ie], &ngt.cols[0], &ngt.cols[ing]);
        let peak = ngt.cols[ing].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        eprintln!(
            "  {s:<8} RMS error {:.4} % of ngspice's RMS (tolerance {:.2} %), ngspice peak {peak:.6e}",
            100.0 * err,
            100.0 * tol
        );
        if err.is_nan() || err > tol {
            failures.push(format!(
                "({case}) {s}: RMS error {:.4} % (tolerance {:.2} %)",
                100.0 * err,
                100.0 * tol
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "line waveforms differ from ngspice:\n{}",
        failures.join("\n")
    );
}

#[test]
fn line_xval_a_resistive_terminations() {
    let s = ["v(a)", "v(b)", "i(vs)"];
    waveforms_agree(
        "line_a",
        "line_a_resistive.cir",
        "xval_line_a.txt",
        &s,
        T_TOL,
    );
}

#[test]
fn line_xval_b_rc_termination() {
    let s = ["v(a)", "v(b)", "i(vs)"];
    waveforms_agree("line_b", "line_b_rc.cir", "xval_line_b.txt", &s, T_TOL);
}

#[test]
fn line_xval_c_switched_rl_termination() {
    let s = ["v(a)", "v(b)", "i(vs)", "i(ll)"];
    waveforms_agree(
        "line_c",
        "line_c_switched_rl.cir",
        "xval_line_c.txt",
        &s,
        T_TOL,
    );
}

#[test]
fn line_xval_d_ltra_open_energisation() {
    let s = ["v(a)", "v(b)", "i(vs)"];
    waveforms_agree("line_d", "line_d_ltra.cir", "xval_line_d.txt", &s, LTRA_TOL);
}

/// Complex numbers for the exact phasor solution (re, im).
#[derive(Clone, Copy)]
struct Cx(f64, f64);

impl Cx {
    fn mul(self, o: Cx) -> Cx {
        Cx(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: Cx) -> Cx {
        let d = o.0 * o.0 + o.1 * o.1;
        Cx(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
    fn add(self, o: Cx) -> Cx {
        Cx(self.0 + o.0, self.1 + o.1)
    }
    fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
    /// The principal square root.
    fn sqrt(self) -> Cx {
        let r = self.abs();
        let re = (0.5 * (r + self.0)).sqrt();
        let im = (0.5 * (r - self.0)).sqrt().copysign(self.1);
        Cx(re, im)
    }
    fn cosh(self) -> Cx {
        Cx(self.0.cosh() * self.1.cos(), self.0.sinh() * self.1.sin())
    }
    fn sinh(self) -> Cx {
        Cx(self.0.sinh() * self.1.cos(), self.0.cosh() * self.1.sin())
    }
}

#[test]
fn complex_helpers_are_right() {
    let z = Cx(0.3, -1.2);
    let s = z.sqrt();
    let back = s.mul(s);
    assert!((back.0 - 0.3).abs() < 1e-12 && (back.1 + 1.2).abs() < 1e-12);
    // cosh^2 - sinh^2 = 1
    let (c, h) = (z.cosh(), z.sinh());
    let one = c.mul(c).add(Cx(-1.0, 0.0).mul(h.mul(h)));
    assert!((one.0 - 1.0).abs() < 1e-12 && one.1.abs() < 1e-12);
    let q = Cx(1.0, 2.0).div(Cx(3.0, -1.0));
    assert!((q.0 - 0.1).abs() < 1e-12 && (q.1 - 0.7).abs() < 1e-12);
}

#[test]
fn ferranti_rise_of_a_300_km_line_through_the_netlist() {
    // netlists/lines/ferranti_300km.cir: the line as `.emt line` (a -> b) and as O/LTRA (a2 -> b2)
    let (r, l, c, len, rload) = (0.03e-3, 0.9e-6, 12.7e-12, 300e3, 1e6);
    let w = 2.0 * std::f64::consts::PI * 50.0;
    let z = Cx(r, w * l);
    let y = Cx(0.0, w * c);
    let gl = z.mul(y).sqrt().mul(Cx(len, 0.0));
    let zc = z.div(y).sqrt();
    // V2/V1 = ZL / (ZL cosh(gamma len) + Zc sinh(gamma len)), the far end loaded by 1 Mohm
    let zl = Cx(rload, 0.0);
    let exact = zl.div(zl.mul(gl.cosh()).add(zc.mul(gl.sinh()))).abs();
    assert!(exact > 1.05, "the test line should show a Ferranti rise");

    let dir = scratch("ferranti_300km");
    let csv = dir.join("emt.csv");
    let mut cmd = emt();
    cmd.arg("sim")
        .arg(repo_root().join("netlists/lines/ferranti_300km.cir"))
        .arg("-o")
        .arg(&csv);
    let out = run(cmd);
    assert!(
        out.status.success(),
        "emt sim failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let tab = read_table(&csv, true);
    let t = &tab.cols[0];
    let dt = t[1] - t[0];
    // the last 5 cycles (0.3-0.4 s)
    let m = (0.1 / dt).round() as usize;
    let k0 = t.len() - m;
    let amp = |sig: &str| {
        let k = column(&tab.names, sig, "emt");
        phasors(&tab.cols[k][k0..], t[k0], dt, 1)[0].0
    };
    let mut failures = Vec::new();
    for (how, a, b) in [(".emt line", "v(a)", "v(b)"), ("O/LTRA", "v(a2)", "v(b2)")] {
        let ratio = amp(b) / amp(a);
        let err = (ratio - exact) / exact;
        eprintln!(
            "Ferranti 300 km ({how}): V2/V1 = {ratio:.6}, exact {exact:.6}, error {:+.4} % (tolerance 0.3 %)",
            100.0 * err
        );
        if err.is_nan() || err.abs() > FERRANTI_TOL {
            failures.push(format!("{how}: error {:+.4} %", 100.0 * err));
        }
    }
    assert!(
        failures.is_empty(),
        "Ferranti rise: {}",
        failures.join(", ")
    );
}
