//! `emt sim` end to end: probes and headers, CSV format, TSTART, stdout, COMTRADE, current signs,
//! subcircuit names, `.emt` elements against hand calculations, diagnostics and exit codes.

use crate::util::{emt, run, scratch};
use std::path::{Path, PathBuf};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write netlist");
    p
}

/// Run `emt sim` with `args`; returns (exit code, stdout, stderr).
fn sim(args: &[&str]) -> (i32, String, String) {
    let mut c = emt();
    c.arg("sim").args(args);
    let o = run(c);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn rows(csv: &str) -> (String, Vec<Vec<f64>>) {
    let mut l = csv.lines();
    let header = l.next().expect("header").to_string();
    let data = l
        .map(|r| {
            r.split(',')
                .map(|x| x.parse::<f64>().unwrap_or_else(|e| panic!("`{x}`: {e}")))
                .collect()
        })
        .collect();
    (header, data)
}

const DIVIDER: &str = "divider
V1 in 0 DC 10
R1 in Mid 1k
R2 mid 0 3k
.tran 1u 10u uic
";

#[test]
fn probes_header_signs_and_rows() {
    let d = scratch("sim_divider");
    let n = write(&d, "div.cir", DIVIDER);
    let out = d.join("o.csv");
    let (code, _, err) = sim(&[
        n.to_str().unwrap(),
        "--probe",
        "V(Mid)",
        "--probe",
        "i(V1)",
        "--probe",
        "I(r1)",
        "--probe",
        "v(in,mid)",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    let (h, r) = rows(&text.replace("\"v(in,mid)\"", "vinmid"));
    assert_eq!(h, "time,v(mid),i(v1),i(r1),vinmid");
    assert!(
        text.starts_with("time,v(mid),i(v1),i(r1),\"v(in,mid)\"\n"),
        "{}",
        &text[..60]
    );
    assert_eq!(r.len(), 11, "one row per step from 0 to 10 us");
    for (k, row) in r.iter().enumerate() {
        assert!((row[0] - k as f64 * 1e-6).abs() < 1e-15);
        assert!((row[1] - 7.5).abs() < 1e-9, "{row:?}");
        // SPICE signs: the source delivers power, so its current is negative; R1 carries in -> mid
        assert!((row[2] + 2.5e-3).abs() < 1e-12, "{row:?}");
        assert!((row[3] - 2.5e-3).abs() < 1e-12, "{row:?}");
        assert!((row[4] - 2.5).abs() < 1e-9, "{row:?}");
    }
    // every value in the shortest text that reads back as the same double (emt-analysis's
    // csvio tests check that text against ryu on random bit patterns): no padding zeros
    assert!(
        text.lines().nth(1).unwrap().starts_with("0.0,7.5,"),
        "{}",
        &text[..60]
    );
    for line in text.lines().skip(1) {
        for f in line.split(',') {
            let mant = f.split('e').next().unwrap();
            assert!(
                !mant.contains('.') || !mant.ends_with('0') || mant.ends_with(".0"),
                "`{f}` is padded"
            );
        }
    }
    assert!(
        err.contains("steps")
            && err.contains("factorisations")
            && err.contains("cache hits")
            && err.contains("re-solves"),
        "{err}"
    );
    assert_eq!(
        err.lines().filter(|l| l.starts_with("emt sim:")).count(),
        1,
        "{err}"
    );
}

#[test]
fn default_probes_stdout_and_netlist_selection() {
    let d = scratch("sim_defaults");
    let n = write(&d, "div.cir", DIVIDER);
    // no selection: all top-level node voltages, CSV on stdout
    let (code, out, err) = sim(&[n.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("time,v(in),v(mid)\n"), "{out}");
    let (code, out2, _) = sim(&[n.to_str().unwrap(), "-o", "-"]);
    assert_eq!(code, 0);
    assert_eq!(out, out2);
    // a .probe selection
    let n = write(&d, "sel.cir", &format!("{DIVIDER}.probe i(R2) v(MID)\n"));
    let (code, out, err) = sim(&[n.to_str().unwrap(), "--tstop", "3u"]);
    assert_eq!(code, 0, "{err}");
    let (h, r) = rows(&out);
    assert_eq!(h, "time,i(r2),v(mid)");
    assert_eq!(r.len(), 4);
}

#[test]
fn rc_charge_matches_the_exponential_and_tstart_drops_rows() {
    let d = scratch("sim_rc");
    // tau = 1 ms, dt = 10 us; output from 2 ms
    let n = write(
        &d,
        "rc.cir",
        "rc\nV1 in 0 5\nR1 in out 1k\nC1 out 0 1u\n.tran 10u 5m 2m uic\n.save v(out) i(c1)\n",
    );
    let (code, out, err) = sim(&[n.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let (_, r) = rows(&out);
    assert!(
        (r[0][0] - 2e-3).abs() < 1e-12,
        "first row at TSTART, got {}",
        r[0][0]
    );
    assert_eq!(r.len(), 301);
    for row in &r {
        let (t, v, i) = (row[0], row[1], row[2]);
        let want = 5.0 * (1.0 - (-t / 1e-3).exp());
        assert!((v - want).abs() < 1e-4 * 5.0, "t={t}: {v} vs {want}");
        let iw = 5e-3 * (-t / 1e-3).exp();
        assert!((i - iw).abs() < 1e-4 * 5e-3, "t={t}: {i} vs {iw}");
    }
}

#[test]
fn rows_that_alias_a_source_are_warned_and_every_step_writes_them_all() {
    // eSim's half-wave rectifier's `.tran`: a row every 10 ms on a 50 Hz sine is a zero crossing
    // every row; the warning names it, and --every-step writes the chosen step's rows (0.1 ms)
    let d = scratch("sim_every_step");
    let n = write(
        &d,
        "hw.cir",
        "hw\nv1 in gnd sine(0 20 50 0 0)\nd1 in out dd\nr1 out gnd 1k\n.model dd D(is=2.5n n=1.7 rs=0.5)\n\
         .tran 10e-03 100e-03 0e-03\n",
    );
    let (code, out, err) = sim(&[n.to_str().unwrap(), "--probe", "v(in)"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("warning:") && err.contains("2.000 rows per period of the SIN source v1"),
        "{err}"
    );
    let (_, r) = rows(&out);
    assert_eq!(r.len(), 11);
    assert!(
        r.iter().all(|x| x[1].abs() < 1e-12),
        "every row a zero crossing"
    );
    let (code, out, err) = sim(&[n.to_str().unwrap(), "--probe", "v(in)", "--every-step"]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("rows per period"), "{err}");
    let (_, r) = rows(&out);
    assert_eq!(r.len(), 1001, "a row every 0.1 ms");
    let peak = r.iter().map(|x| x[1]).fold(f64::MIN, f64::max);
    assert!((peak - 20.0).abs() < 1e-9, "the 20 V peak at 5 ms: {peak}");
}

#[test]
fn subcircuit_names_and_dt_override() {
    let d = scratch("sim_subckt");
    let n = write(&d, "sub.cir", "sub\n.subckt half a b params: r=1k\nR1 a m {r}\nR2 m b {r}\n.ends\nV1 in 0 4\nX1 in 0 half r=2k\n.tran 1u 5u uic\n");
    let (code, out, err) = sim(&[
        n.to_str().unwrap(),
        "--probe",
        "v(x1.m)",
        "--probe",
        "i(X1.R1)",
        "--dt",
        "2.5u",
    ]);
    assert_eq!(code, 0, "{err}");
    let (h, r) = rows(&out);
    assert_eq!(h, "time,v(x1.m),i(x1.r1)");
    assert_eq!(r.len(), 3, "0, 2.5u, 5u");
    assert!((r[1][0] - 2.5e-6).abs() < 1e-15);
    assert!(
        (r[2][1] - 2.0).abs() < 1e-9 && (r[2][2] - 1e-3).abs() < 1e-12,
        "{:?}",
        r[2]
    );
}

#[test]
fn emt_elements_transformer_source_breaker_and_igbt() {
    let d = scratch("sim_emt");
    let n = write(
        &d,
        "emt.cir",
        "emt elements
.emt vsrc3 VS a b c 0 vll=11k f=50
.emt xfmr T1 a 0 lv 0 v=11k,400 r=1m,1u l=1u,1n lm=1e3
RL lv 0 1
* breaker opens at 15 ms (no current-zero wait): the load current must be 0 afterwards
.emt breaker BRK b bl t=15m closed
RB bl 0 100
* netlist-gated IGBT: on while v(g) > 0.5, gate from a PULSE (on from 5 ms)
VG g 0 PULSE(0 1 5m 1u 1u 1 2)
.emt igbt Q1 c cl ctrl=g,0 vt=0.5
RQ cl 0 50
.tran 10u 20m uic
.save v(lv) v(a) i(brk) i(q1) i(vs.a) i(t1.2)
",
    );
    let (code, out, err) = sim(&[n.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let (h, r) = rows(&out);
    assert_eq!(h, "time,v(lv),v(a),i(brk),i(q1),i(vs.a),i(t1.2)");
    let vpk = 11e3 * (2.0f64 / 3.0).sqrt();
    for row in &r {
        let t = row[0];
        let va = vpk * (2.0 * std::f64::consts::PI * 50.0 * t).sin();
        assert!(
            (row[2] - va).abs() < 1e-6 * vpk,
            "t={t}: v(a) {} vs {va}",
            row[2]
        );
        // ideal-ish transformer: v(lv) = v(a) * 400/11k within the small leakage drop
        assert!(
            (row[1] - va * 400.0 / 11e3).abs() < 2e-3 * 400.0 * 1.5,
            "t={t}: v(lv) {} vs {}",
            row[1],
            va * 400.0 / 11e3
        );
        if t > 15.1e-3 {
            assert!(row[3].abs() < 1.0, "breaker open at t={t}: i = {}", row[3]);
        }
        let vc = vpk * (2.0 * std::f64::consts::PI * 50.0 * t - 240f64.to_radians()).sin();
        if t < 4.9e-3 {
            // gate off: only the anti-parallel diode conducts, when v(c) is negative
            let want = vc.min(0.0) / 50.0;
            assert!(
                (row[4] - want).abs() < 0.01 * vpk / 50.0,
                "igbt off at t={t}: i = {} vs {want}",
                row[4]
            );
        }
        if t > 5.2e-3 {
            // conducts forward when gated; the anti-parallel diode conducts when reversed
            assert!(
                (row[4] - vc / 50.0).abs() < 0.01 * vpk / 50.0,
                "t={t}: i(q1) {} vs {}",
                row[4],
                vc / 50.0
            );
        }
    }
    // before the breaker opens it carried v(b)/100
    let k = r.iter().position(|row| row[0] >= 10e-3).unwrap();
    let vb = vpk * (2.0 * std::f64::consts::PI * 50.0 * r[k][0] - 120f64.to_radians()).sin();
    assert!(
        (r[k][3] - vb / 100.0).abs() < 1e-3 * vpk / 100.0,
        "{} vs {}",
        r[k][3],
        vb / 100.0
    );
}

#[test]
fn comtrade_output_and_unknown_extension() {
    let d = scratch("sim_cfg");
    let n = write(&d, "div.cir", DIVIDER);
    let cfg = d.join("o.cfg");
    let (code, _, err) = sim(&[
        n.to_str().unwrap(),
        "--probe",
        "v(mid)",
        "--probe",
        "i(v1)",
        "-o",
        cfg.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&cfg).unwrap();
    assert!(text.contains("v(mid)") && text.contains("i(v1)"), "{text}");
    assert!(d.join("o.dat").exists());
    let (code, _, err) = sim(&[n.to_str().unwrap(), "-o", d.join("o.xyz").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("unknown format"), "{err}");
}

#[test]
fn bad_input_lists_every_error_with_position_and_exits_2() {
    let d = scratch("sim_bad");
    let n = write(&d, "bad.cir", "bad\nR1 a b 1.2.3\nR1 a 0 1\nD1 a 0 nomodel\nX1 a nosub\n.probe v(nowhere)\n.tran 1u 1m uic\n");
    let (code, out, err) = sim(&[n.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(out.is_empty());
    let p = n.display().to_string();
    for want in [
        format!("{p}:2:8: bad number `1.2.3`"),
        format!("{p}:4:8: unknown model `nomodel`"),
        format!("{p}:5:6: unknown subcircuit `nosub`"),
        format!("{p}:6:8: unknown node `nowhere`"),
    ] {
        assert!(err.contains(&want), "missing `{want}` in\n{err}");
    }
    assert!(!err.contains("panicked"));
    // unknown probe on the command line, missing file, bad --tstop
    let n = write(&d, "ok.cir", DIVIDER);
    let (code, _, err) = sim(&[n.to_str().unwrap(), "--probe", "v(zz)"]);
    assert_eq!(code, 2);
    assert!(err.contains("unknown node `zz`"), "{err}");
    let (code, _, err) = sim(&[n.to_str().unwrap(), "--probe", "i(r9)"]);
    assert_eq!(code, 2);
    assert!(err.contains("unknown element `r9`"), "{err}");
    let (code, _, err) = sim(&[n.to_str().unwrap(), "--probe", "x(a)"]);
    assert_eq!(code, 2, "{err}");
    let (code, _, err) = sim(&[d.join("missing.cir").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("missing.cir"), "{err}");
    let (code, _, _) = sim(&[n.to_str().unwrap(), "--tstop", "abc"]);
    assert_eq!(code, 2);
    let n = write(&d, "notran.cir", "t\nR1 a 0 1\nV1 a 0 1\n");
    let (code, _, err) = sim(&[n.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains(".tran"), "{err}");
}

#[test]
fn failing_simulation_exits_1_with_time_and_place() {
    let d = scratch("sim_fail");
    // a huge current into a huge resistance overflows to infinity at the first step
    let n = write(
        &d,
        "inf.cir",
        "t\nI1 0 a 1e300\nR1 a 0 1e300\n.tran 1u 10u uic\n",
    );
    let (code, _, err) = sim(&[n.to_str().unwrap(), "-o", d.join("o.csv").to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("t = "), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}
