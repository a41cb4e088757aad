//! `emt sim --init steady` end to end: the RLC tank of netlists/steady is periodic from its first
//! cycle (cycle 1 against cycle 5, relative to the peak) while the same run from rest is not.

use crate::util::{emt, run, scratch};

fn read_csv(p: &std::path::Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(p).expect("csv");
    text.lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().expect("number")).collect())
        .collect()
}

/// The worst difference of column `c` between cycle 1 and cycle 5 (2 000 rows a cycle at 10 us),
/// relative to the column's peak.
fn cycle_1_vs_5(rows: &[Vec<f64>], c: usize) -> f64 {
    let n = 2000;
    let peak = rows.iter().fold(0.0f64, |m, r| m.max(r[c].abs()));
    (0..n)
        .map(|k| (rows[k][c] - rows[4 * n + k][c]).abs())
        .fold(0.0, f64::max)
        / peak
}

#[test]
fn init_steady_starts_the_tank_periodic() {
    let d = scratch("steady_tank");
    let mut out = Vec::new();
    for init in ["steady", "rest"] {
        let csv = d.join(format!("{init}.csv"));
        let mut c = emt();
        c.args(["sim", "netlists/steady/rlc_tank.cir", "--init", init, "-o"])
            .arg(&csv);
        let o = run(c);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        assert_eq!(err.contains("--init steady"), init == "steady", "{err}");
        let rows = read_csv(&csv);
        assert_eq!(rows.len(), 10_001);
        out.push((cycle_1_vs_5(&rows, 1), cycle_1_vs_5(&rows, 2)));
    }
    println!(
        "cycle 1 vs 5, v(m) and i(ls): steady {:?}, rest {:?}",
        out[0], out[1]
    );
    assert!(out[0].0 < 1e-4 && out[0].1 < 1e-4, "{:?}", out[0]);
    // from rest the natural response is still there in the first cycle
    assert!(out[1].0 > 1e-2, "{:?}", out[1]);
}

/// The DVR test system of `netlists/dvr` with the DVR idle (bypass closed by the netlist's own
/// controller at t = 0, which the steady start takes into account; IGBTs off, their diodes
/// reverse-biased by the DC links), pre-fault: the PCC and load voltages of cycle 1 equal cycle 4.
#[test]
fn init_steady_starts_the_dvr_test_system_periodic() {
    let d = scratch("steady_dvr");
    let csv = d.join("dvr.csv");
    let mut c = emt();
    c.args(["sim", "netlists/dvr/system.cir", "--init", "steady"])
        .args(["--tstop", "80m", "-o"])
        .arg(&csv);
    let o = run(c);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = read_csv(&csv);
    let n = 20_000; // 1 us steps
    let worst = (1..rows[0].len())
        .map(|c| {
            let peak = rows.iter().fold(0.0f64, |m, r| m.max(r[c].abs()));
            (0..n)
                .map(|k| (rows[k][c] - rows[3 * n + k][c]).abs())
                .fold(0.0, f64::max)
                / peak
        })
        .fold(0.0, f64::max);
    println!("DVR test system, --init steady: cycle 1 vs 4 {worst:.3e} of the peak");
    assert!(worst < 1e-4, "{worst:.3e}");
}
