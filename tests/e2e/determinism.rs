//! Determinism as a tested contract: `emt sim` on every netlist in `netlists/xval/` gives bit-identical
//! output samples across runs and rayon thread counts, and equal to the golden hashes below.
//!
//! The hash is FNV-1a (64 bit) over the CSV header text and the `f64::to_bits` of every sample parsed
//! back from the CSV (row by row, time first). To regenerate the golden values after an intended
//! change of the numerics: `EMT_BLESS=1 cargo test -p emt-cli --release --test e2e determinism -- --nocapture`
//! prints the new table (and skips only the golden comparison); paste it below and say why in the commit.

use crate::util::{emt, fnv1a, repo_root, run, scratch, FNV_OFFSET};
use std::path::Path;

/// (netlist file name, FNV-1a hash of header + sample bits, number of samples). Generated with
/// `EMT_BLESS=1` on 2026-12-17 (x86_64 Linux) when `emt sim` took the one CSV number format of
/// emt-analysis (shortest round-trip text): the engine's values are unchanged, but the old
/// ten-digit writer spelled a negative zero `0.000000000e0`, so it read back as +0.0; now it is
/// `-0.0`. Checked field by field against the previous binary's CSV: in (a), (b) and (c) exactly three
/// fields differ, all signed zeros in the t = 0 row; (d) has none and keeps its hash.
/// `line_c_switched_rl.cir` regenerated (`EMT_BLESS=1`, 2026-12-18) when steps became split at
/// source corners between grid points: its control PWL's corner at 150.01 us lies inside a
/// 0.1 us step, so the switch now closes at the control's true crossing (150.006 us, was
/// 150.06 us); against ngspice 39 on the same netlist i(ll) went from 0.0131 % to 0.0002 % RMS,
/// v(b) from 0.0230 % to 0.0053 %. The other seven netlists kept their hashes.
const GOLDEN: &[(&str, u64, usize)] = &[
    ("a_rl_load.cir", 0xdcd1222d3b963db9, 1600008),
    ("b_diode_bridge.cir", 0x209c152ae614b324, 1200006),
    ("c_rl_fault.cir", 0x37f97f5f6ffa581d, 1400007),
    ("d_hbridge_pwm.cir", 0xd30de673374ab28b, 1000005),
    // the transmission-line netlists (issue 17), blessed when they were added
    ("line_a_resistive.cir", 0x623d6c746930feb1, 16004),
    ("line_b_rc.cir", 0xab2de5219823f353, 24004),
    ("line_c_switched_rl.cir", 0xec5a84b8e9ef36e0, 50005),
    ("line_d_ltra.cir", 0x1a7db8882db55ab7, 40004),
];

/// Simulate `netlist` with `threads` rayon threads; (hash, samples).
fn hash_run(netlist: &Path, threads: usize, tag: &str) -> (u64, usize) {
    let dir = scratch(&format!("determinism-{tag}"));
    let out = dir.join("out.csv");
    let mut c = emt();
    c.arg("sim")
        .arg(netlist)
        .arg("-o")
        .arg(&out)
        .env("RAYON_NUM_THREADS", threads.to_string());
    let o = run(c);
    assert!(
        o.status.success(),
        "emt sim {} failed: {}",
        netlist.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(&out).expect("read output");
    let mut lines = text.lines();
    let mut h = FNV_OFFSET;
    fnv1a(&mut h, lines.next().expect("header").as_bytes());
    let mut n = 0;
    for (k, line) in lines.enumerate() {
        for f in line.split(',') {
            let v: f64 = f
                .parse()
                .unwrap_or_else(|e| panic!("{}: row {}: `{f}`: {e}", out.display(), k + 2));
            assert!(
                v.is_finite(),
                "{}: row {}: non-finite sample",
                out.display(),
                k + 2
            );
            fnv1a(&mut h, &v.to_bits().to_le_bytes());
            n += 1;
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    (h, n)
}

#[test]
fn xval_outputs_are_bit_identical_and_match_golden_hashes() {
    let dir = repo_root().join("netlists/xval");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("netlists/xval")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "cir"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no netlists in {}", dir.display());
    let bless = std::env::var_os("EMT_BLESS").is_some();
    let mut table = Vec::new();
    for f in &files {
        let name = f.file_name().expect("name").to_string_lossy().into_owned();
        let a = hash_run(f, 1, &format!("{name}-1"));
        let b = hash_run(f, 2, &format!("{name}-2"));
        assert_eq!(
            a, b,
            "{name}: output differs between two runs (1 and 2 threads)"
        );
        table.push((name, a.0, a.1));
    }
    if bless {
        eprintln!("EMT_BLESS: new golden table for tests/e2e/determinism.rs:");
        for (n, h, k) in &table {
            eprintln!("    (\"{n}\", 0x{h:016x}, {k}),");
        }
        return;
    }
    for (n, h, k) in &table {
        let g = GOLDEN
            .iter()
            .find(|g| g.0 == n)
            .unwrap_or_else(|| panic!("{n}: no golden hash (run with EMT_BLESS=1 and add it)"));
        assert_eq!(
            (g.1, g.2),
            (*h, *k),
            "{n}: output hash 0x{h:016x} ({k} samples) differs from the golden 0x{:016x} ({} samples); \
             if the numerics changed on purpose, regenerate with EMT_BLESS=1",
            g.1,
            g.2
        );
    }
    assert_eq!(
        GOLDEN.len(),
        table.len(),
        "golden table lists netlists that no longer exist"
    );
}
