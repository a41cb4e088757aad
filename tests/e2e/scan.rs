//! `emt scan` end to end: the CSV of an RLC tank against its exact impedance, the series
//! resonance of an open lossless line on stderr, the transfer columns, the figure, and exit
//! code 2 with a message on bad arguments.

use crate::util::{emt, run, scratch};
use std::f64::consts::PI;

fn read_csv(p: &std::path::Path) -> (String, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(p).expect("scan csv");
    let mut lines = text.lines();
    let header = lines.next().expect("header").to_string();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().expect("number"))
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn scan_of_a_tank_matches_the_exact_impedance() {
    let d = scratch("scan_tank");
    let csv = d.join("tank.csv");
    let png = d.join("tank.png");
    let mut c = emt();
    c.args([
        "scan",
        "netlists/scan/tank.cir",
        "--port",
        "a",
        "--from",
        "10",
    ])
    .args([
        "--to",
        "1e5",
        "--points",
        "301",
        "--log",
        "--transfer",
        "M",
        "-o",
    ])
    .arg(&csv)
    .arg("--plot")
    .arg(&png);
    let out = run(c);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("maximum (parallel resonance)"), "{err}");
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    let (header, rows) = read_csv(&csv);
    assert_eq!(
        header,
        "freq_hz,z_mag_ohm,z_deg,z_re_ohm,z_im_ohm,zt_mag_ohm,zt_deg,zt_re_ohm,zt_im_ohm"
    );
    assert_eq!(rows.len(), 301);
    assert_eq!((rows[0][0], rows[300][0]), (10.0, 1e5));
    for r in &rows {
        let w = 2.0 * PI * r[0];
        // Y = 1/(0.5 + j w 1m) + j w 10u + 1/2k + 1/800
        let (zr, zi) = (0.5, w * 1e-3);
        let d2 = zr * zr + zi * zi;
        let (yr, yi) = (zr / d2 + 1.0 / 2e3 + 1.0 / 800.0, -zi / d2 + w * 10e-6);
        let y2 = yr * yr + yi * yi;
        let (er, ei) = (yr / y2, -yi / y2);
        let mag = er.hypot(ei);
        assert!((r[1] - mag).abs() < 1e-9 * mag, "{r:?}");
        assert!((r[2] - ei.atan2(er).to_degrees()).abs() < 1e-7, "{r:?}");
        assert!((r[3] - er).abs() < 1e-9 * mag && (r[4] - ei).abs() < 1e-9 * mag);
        // the transfer to m: Z times the divider j w L / (R + j w L)
        let div = zi / d2.sqrt();
        assert!((r[5] - mag * div).abs() < 1e-9 * mag, "{r:?}");
    }
}

#[test]
fn scan_of_an_open_line_finds_the_quarter_wave_resonance() {
    let d = scratch("scan_line");
    let csv = d.join("line.csv");
    let mut c = emt();
    c.args(["scan", "netlists/scan/open_line.cir", "--port", "a,0"])
        .args(["--from", "100", "--to", "400", "--points", "301", "-o"])
        .arg(&csv);
    let out = run(c);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("1 resonance(s)"), "{err}");
    let line = err.lines().find(|l| l.contains("minimum")).expect(&err);
    assert!(line.trim_start().starts_with("250.000000 Hz"), "{line}");
    let (_, rows) = read_csv(&csv);
    for r in &rows {
        let exact = 400.0 / (2.0 * PI * r[0] * 1e-3).tan();
        assert!((r[4] + exact).abs() < 1e-9 * 400.0, "{r:?}");
    }
}

#[test]
fn scan_bad_arguments_exit_2() {
    let d = scratch("scan_bad");
    let o = d.join("x.csv");
    let o = o.to_str().unwrap();
    let cases: [(&[&str], &str); 8] = [
        (&["--port", "nope"], "no node `nope`"),
        (&["--port", "a,a"], "two nodes are the same"),
        (&["--port", "a", "--transfer", "zz"], "no node `zz`"),
        (
            &["--port", "a", "--from", "100", "--to", "100"],
            "above --from",
        ),
        (&["--port", "a", "--from", "0"], "--from 0"),
        (&["--port", "a", "--from", "-5"], "--from -5"),
        (&["--port", "a", "--points", "1"], "--points 1"),
        (&["--port", "a", "--plot", "x.bmp"], "bmp"),
    ];
    for (args, msg) in cases {
        let mut c = emt();
        c.args(["scan", "netlists/scan/tank.cir", "-o", o]);
        let mut a: Vec<&str> = args.to_vec();
        if !a.contains(&"--from") {
            a.extend(["--from", "10"]);
        }
        if !a.contains(&"--to") {
            a.extend(["--to", "1000"]);
        }
        c.args(&a);
        let out = run(c);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(msg), "{args:?}: `{msg}` not in {err}");
        assert!(!std::path::Path::new(o).exists(), "{args:?} wrote {o}");
    }
    let mut c = emt();
    c.args([
        "scan",
        "netlists/scan/no_such.cir",
        "--port",
        "a",
        "--from",
        "1",
        "--to",
        "2",
    ]);
    assert_eq!(run(c).status.code(), Some(2));
}
