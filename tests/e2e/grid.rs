//! The generated benchmark grid of issue 20 end to end (`netlists/grid/`, made by
//! `tests/bench/gen_grid.py`): the 20-bus grid, split at its lines into subnetworks, against
//! ngspice on the same plain-SPICE netlist (4 ms, the fault at 1.5 ms through 2 mH + 0.5 ohm, a
//! transient a 1 us step resolves: see the generator's docstring for why not 0.5 ohm alone): every
//! probe's RMS error relative to ngspice's RMS within 1 %; and the 100-bus grid (whose parts run in
//! parallel) gives the same bytes with `--threads 1` and `--threads 2`.

use crate::util::{emt, repo_root, run, scratch};
use crate::xval::{column, rms_error, run_both_in};

const GRID_TOL: f64 = 1e-2;

#[test]
fn grid20_split_at_lines_agrees_with_ngspice() {
    let (ngt, et) = run_both_in("grid", "grid20", "grid20.cir", "grid.txt");
    let t = &et.cols[0];
    let mut failures = Vec::new();
    for s in ["v(b6a)", "v(b6b)", "v(b6c)", "v(b0a)", "v(b10b)", "v(f1)"] {
        let ie = column(&et.names, s, "emt");
        let ing = column(&ngt.names, s, "ngspice");
        let err = rms_error(t, &et.cols[ie], &ngt.cols[0], &ngt.cols[ing]);
        eprintln!(
            "  {s:<8} RMS error {:.4} % of ngspice's RMS (tolerance {:.1} %)",
            100.0 * err,
            100.0 * GRID_TOL
        );
        if err.is_nan() || err > GRID_TOL {
            failures.push(format!("{s}: {:.4} %", 100.0 * err));
        }
    }
    assert!(
        failures.is_empty(),
        "grid20 differs from ngspice: {failures:?}"
    );
}

#[test]
fn grid100_is_bit_identical_on_one_and_two_threads() {
    let dir = scratch("grid100_threads");
    let path = repo_root().join("netlists/grid/grid100.cir");
    let mut outs = Vec::new();
    for threads in ["1", "2"] {
        let csv = dir.join(format!("t{threads}.csv"));
        let mut c = emt();
        c.args([
            "sim",
            "--tstop",
            "12m",
            "--stats",
            "--threads",
            threads,
            "-o",
        ])
        .arg(&csv)
        .arg(&path);
        let out = run(c);
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success(), "emt sim failed: {err}");
        assert!(err.contains("split at lines"), "not split: {err}");
        outs.push(std::fs::read(&csv).unwrap());
    }
    assert!(outs[0].len() > 1000);
    assert!(outs[0] == outs[1], "--threads 1 and --threads 2 differ");
}
