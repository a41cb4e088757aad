//! Snapshots end to end: `emt sim --save-state FILE --at T` then `--load-state FILE` continues the
//! run bit for bit (the resumed output equals the uninterrupted run's rows from T on, as text),
//! for a netlist of each element family that keeps run state (diodes, netlist-gated IGBTs,
//! lines, a saturable inductor, an arrester in the Newton iteration, a Cockcroft-Walton multiplier,
//! a network split at its lines); and a state that does not fit is refused with exit code 2.

use std::path::Path;

use crate::util::{emt, run, scratch};

/// Run `emt sim netlist extra... -o out` plus `more`; the exit code and stderr.
fn sim(netlist: &str, extra: &[&str], out: &Path, more: &[&str]) -> (i32, String) {
    let mut c = emt();
    c.args(["sim", netlist])
        .args(extra)
        .arg("-o")
        .arg(out)
        .args(more);
    let o = run(c);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn lines(p: &Path) -> Vec<String> {
    std::fs::read_to_string(p)
        .expect("csv")
        .lines()
        .map(str::to_owned)
        .collect()
}

/// Save in the middle, resume, compare; returns the number of resumed rows.
fn continues_bit_for_bit(netlist: &str, extra: &[&str]) -> usize {
    let stem = Path::new(netlist).file_stem().unwrap().to_string_lossy();
    let d = scratch(&format!("snapshot_{stem}_{}", extra.len()));
    let (full, saved, resumed) = (d.join("full.csv"), d.join("saved.csv"), d.join("b.csv"));
    let state = d.join("state.json");
    let (code, err) = sim(netlist, extra, &full, &[]);
    assert_eq!(code, 0, "{netlist}: {err}");
    let all = lines(&full);
    // the time of the middle row, as written
    let mid = all[all.len() / 2].split(',').next().unwrap().to_string();
    let st = state.to_str().unwrap();
    let (code, err) = sim(netlist, extra, &saved, &["--save-state", st, "--at", &mid]);
    assert_eq!(code, 0, "{netlist}: {err}");
    assert!(err.contains("saved to"), "{err}");
    assert_eq!(lines(&saved), all, "{netlist}: saving changed the run");
    let (code, err) = sim(netlist, extra, &resumed, &["--load-state", st]);
    assert_eq!(code, 0, "{netlist}: {err}");
    let b = lines(&resumed);
    assert_eq!(b[0], all[0], "{netlist}: header");
    let from = all.len() - (b.len() - 1);
    assert_eq!(all[from].split(',').next().unwrap(), mid, "{netlist}");
    assert!(b.len() > 100, "{netlist}: only {} rows resumed", b.len());
    for (k, (x, y)) in all[from..].iter().zip(&b[1..]).enumerate() {
        assert_eq!(x, y, "{netlist}: resumed row {k} differs");
    }
    b.len() - 1
}

#[test]
fn a_resumed_run_equals_the_uninterrupted_one() {
    for (netlist, extra) in [
        ("netlists/xval/b_diode_bridge.cir", &[][..]),
        ("netlists/xval/d_hbridge_pwm.cir", &[]),
        ("netlists/lines/ferranti_300km.cir", &[]),
        ("netlists/saturable/inrush.cir", &[]),
        ("netlists/nonlinear/arrester_bank.cir", &[]),
        ("netlists/nonlinear/recovery_1n4148.cir", &[]),
        ("netlists/spice/cw_multiplier.cir", &[]),
        // saved at 2.5 ms, on a corner of `I1` (its corners are damped: issue 18)
        ("netlists/spice/forced_corners.cir", &[]),
        ("netlists/behavioural/bddt_cap.cir", &[]),
        ("netlists/behavioural/bddt.cir", &[]),
        ("netlists/grid/grid20.cir", &["--split", "always"]),
    ] {
        continues_bit_for_bit(netlist, extra);
    }
}

#[test]
fn a_state_that_does_not_fit_is_refused() {
    let d = scratch("snapshot_refused");
    let state = d.join("s.json");
    let st = state.to_str().unwrap();
    let bridge = "netlists/xval/b_diode_bridge.cir";
    let (code, err) = sim(
        bridge,
        &[],
        &d.join("a.csv"),
        &["--save-state", st, "--at", "50m"],
    );
    assert_eq!(code, 0, "{err}");
    // another network
    let (code, err) = sim(
        "netlists/xval/a_rl_load.cir",
        &[],
        &d.join("b.csv"),
        &["--load-state", st],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cannot continue from this state"), "{err}");
    // another step
    let (code, err) = sim(
        bridge,
        &["--dt", "2u"],
        &d.join("c.csv"),
        &["--load-state", st],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("another step"), "{err}");
    // another source frequency (the sines' rotation would be wrong)
    let text = std::fs::read_to_string(crate::util::repo_root().join(bridge)).unwrap();
    let f60 = d.join("b60.cir");
    std::fs::write(&f60, text.replace(" 50 0 0", " 60 0 0")).unwrap();
    let (code, err) = sim(
        f60.to_str().unwrap(),
        &[],
        &d.join("e.csv"),
        &["--load-state", st],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("sine source's frequency"), "{err}");
    // another resistance: a variant, continued
    let rs = d.join("rs.cir");
    std::fs::write(&rs, text.replace(" rs=0.5 ", " rs=0.7 ")).unwrap();
    let (code, err) = sim(
        rs.to_str().unwrap(),
        &[],
        &d.join("f.csv"),
        &["--load-state", st],
    );
    assert_eq!(code, 0, "{err}");
    let (code, err) = sim(bridge, &[], &d.join("f0.csv"), &["--load-state", st]);
    assert_eq!(code, 0, "{err}");
    let (varied, same) = (lines(&d.join("f.csv")), lines(&d.join("f0.csv")));
    assert_eq!(varied[..2], same[..2], "the snapshot's own row");
    assert_ne!(varied, same, "the resistance took no effect");
    // not a state file
    std::fs::write(d.join("bad.json"), "{\"format\": \"emt-state\"").unwrap();
    let bad = d.join("bad.json");
    let (code, err) = sim(
        bridge,
        &[],
        &d.join("g.csv"),
        &["--load-state", bad.to_str().unwrap()],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("bad.json:") && err.contains("not an emt state file"),
        "{err}"
    );
    // a time outside the run
    let (code, err) = sim(
        bridge,
        &[],
        &d.join("h.csv"),
        &["--save-state", st, "--at", "5"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not inside the run"), "{err}");
}

/// `summary.json` of a case run as JSON.
fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("case1_sag_rl/summary.json")).expect("summary");
    serde_json::from_str(&text).expect("json")
}

/// Run the short case 1 with `more` settings into `out`; the exit code and stderr.
fn case1(out: &Path, more: &[String]) -> (i32, String) {
    let mut c = emt();
    c.args(["run", "cases/case1_sag_rl.toml"])
        .args(crate::util::SHORT);
    for m in more {
        c.args(["--set", m]);
    }
    c.arg("-o").arg(out);
    let o = run(c);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_dvr_case_saved_in_mid_sag_ends_with_the_same_summary() {
    // the default controller, and one with every optional state (harmonic compensation, the
    // release on a PCC step)
    let extra: [&[&str]; 2] = [
        &[],
        &[
            "controller.harmonics=5,7,11,13",
            "detector.release_step_pu=0.3",
        ],
    ];
    for (n, more) in extra.iter().enumerate() {
        let more: Vec<String> = more.iter().map(|s| s.to_string()).collect();
        let d = scratch(&format!("snapshot_case1_{n}"));
        let state = d.join("mid.json");
        let st = state.display().to_string();
        let (code, err) = case1(&d.join("full"), &more);
        assert_eq!(code, 0, "{err}");
        // the sag is 0.1 .. 0.3 s in the short case; save in its middle
        let mut save = more.clone();
        save.extend([format!("sim.save_state={st}"), "sim.save_at=0.2".into()]);
        let (code, err) = case1(&d.join("saved"), &save);
        assert_eq!(code, 0, "{err}");
        let mut load = more.clone();
        load.push(format!("sim.load_state={st}"));
        let (code, err) = case1(&d.join("resumed"), &load);
        assert_eq!(code, 0, "{err}");
        let (full, saved, resumed) = (
            summary(&d.join("full")),
            summary(&d.join("saved")),
            summary(&d.join("resumed")),
        );
        for (k, v) in full.as_object().unwrap() {
            if k == "wall_time_s" || k == "steps" {
                continue;
            }
            assert_eq!(&saved[k], v, "{more:?}: saving changed `{k}`");
            assert_eq!(&resumed[k], v, "{more:?}: the resumed run's `{k}` differs");
        }
        // the resumed run took only the steps after the snapshot
        assert_eq!(resumed["steps"].as_u64().unwrap(), 30_000);
        if n == 0 {
            // the same controller only: another kind would continue from a state it did not make
            let (code, err) = case1(
                &d.join("pi"),
                &[format!("sim.load_state={st}"), "controller.kind=pi".into()],
            );
            assert_eq!(code, 2, "{err}");
            assert!(
                err.contains("controller settings differ") && err.contains("controller.kind"),
                "{err}"
            );
        }
    }
}

#[test]
fn one_prefault_state_serves_a_sweep_of_fault_resistances() {
    // the fault branch is open before the fault: a run resumed from a pre-fault state with another
    // fault resistance is the full run with that resistance
    let d = scratch("snapshot_prefault");
    let st = d.join("pre.json").display().to_string();
    let save = [format!("sim.save_state={st}"), "sim.save_at=0.09".into()];
    let (code, err) = case1(&d.join("pre"), &save);
    assert_eq!(code, 0, "{err}");
    for r in ["0.3", "2"] {
        let set = format!("fault.resistance={r}");
        let (code, err) = case1(&d.join(format!("full{r}")), std::slice::from_ref(&set));
        assert_eq!(code, 0, "{err}");
        let (code, err) = case1(
            &d.join(format!("res{r}")),
            &[set, format!("sim.load_state={st}")],
        );
        assert_eq!(code, 0, "{err}");
        let (a, b) = (
            summary(&d.join(format!("full{r}"))),
            summary(&d.join(format!("res{r}"))),
        );
        assert_eq!(a["waveform_hash"], b["waveform_hash"], "R = {r}");
        assert_eq!(a["thd_percent"], b["thd_percent"], "R = {r}");
    }
}
