//! Saturable cores: `.emt nlind`, `sat=`/`phi0=` on `.emt xfmr` and `.emt xfmr3` (the wiring
//! against the same circuit written out), the `phi()` probe.

use super::*;
use emt_core::{SimOptions, Simulation, VecSink};

/// Run `text` to `t_stop` at 10 us recording `probes` (netlist probe syntax).
fn simulate(text: &str, probes: &[&str], t_stop: f64) -> Vec<Vec<f64>> {
    let l = ok(text);
    let b = build(&l.netlist).unwrap_or_else(|e| panic!("{e}"));
    let mut sim =
        Simulation::new(b.circuit.clone(), SimOptions::new(1e-5)).unwrap_or_else(|e| panic!("{e}"));
    for p in probes {
        let w = crate::parse_probe(p).unwrap();
        l.netlist
            .check_probe(&w)
            .unwrap_or_else(|e| panic!("{p}: {e}"));
        sim.add_probe(b.probe(&w).unwrap_or_else(|e| panic!("{p}: {e}")))
            .unwrap();
    }
    let mut sink = VecSink::new();
    sim.run(t_stop, &mut [], &mut sink).unwrap();
    sink.values
}

const SAT: &str = "(0.5 0.3 2 0.36 20 0.4)";

#[test]
fn a_transformer_core_is_the_saturable_inductor_behind_winding_1() {
    // energised at voltage zero (full offset), loaded: the xfmr with `sat=` against winding 1's
    // series R-L, an `.emt nlind` and a transformer without series impedance on winding 1
    let head = "t\nV1 p 0 sin(0 100 50)\nRS p h 0.5\nRL s 0 20\n";
    let a = format!(
        "{head}.emt xfmr T1 h 0 s 0 v=100,50 r=0.2,0.05 l=2m,0.5m lm=50 sat={SAT} phi0=0.1\n"
    );
    let b = format!(
        "{head}R1 h x 0.2\nL1 x m 2m\n.emt nlind LC m 0 table={SAT} phi0=0.1\n\
         .emt xfmr T1 m 0 s 0 v=100,50 r=0,0.05 l=0,0.5m lm=50\n"
    );
    let va = simulate(&a, &["v(s)", "i(t1.sat)", "phi(t1.sat)", "i(t1.1)"], 0.1);
    let vb = simulate(&b, &["v(s)", "i(lc)", "phi(lc)", "i(r1)"], 0.1);
    let peak = va[1].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(peak > 2.0, "the core must saturate: {peak} A");
    assert!((va[2][0] - 0.1).abs() < 1e-12, "initial flux {}", va[2][0]);
    for (x, y) in va.iter().zip(&vb) {
        for (p, q) in x.iter().zip(y) {
            assert!((p - q).abs() <= 1e-9 * (1.0 + q.abs()), "{p} vs {q}");
        }
    }
}

#[test]
fn a_three_phase_bank_has_a_core_per_unit_with_its_residual_flux() {
    let text = format!(
        "t\n.emt vsrc3 VS a b c 0 vll=100 f=50\n\
         .emt xfmr3 TX a b c la lb lc conn=yg,yg vll=100,100 r=0.1,0.1 l=1m,1m sat={SAT} phi0=0.2,-0.1,-0.1\n\
         RA la 0 10\nRB lb 0 10\nRC lc 0 10\n"
    );
    let v = simulate(
        &text,
        &[
            "phi(tx.a.sat)",
            "phi(tx.b.sat)",
            "phi(tx.c.sat)",
            "i(tx.a.sat)",
        ],
        0.02,
    );
    assert_eq!([v[0][0], v[1][0], v[2][0]], [0.2, -0.1, -0.1]);
    assert!(
        v[3].iter().any(|i| i.abs() > 0.5),
        "the core of phase a saturates"
    );
    // one value for all units
    let one = text.replace("phi0=0.2,-0.1,-0.1", "phi0=0.05");
    let v = simulate(&one, &["phi(tx.b.sat)"], 1e-4);
    assert_eq!(v[0][0], 0.05);
    let bad = text.replace("phi0=0.2,-0.1,-0.1", "phi0=0.2,0.1");
    assert_eq!(
        located(&errs(&bad)),
        ["3:99 `phi0=` of `tx` needs 1 or 3 value(s), got 2"],
    );
}

#[test]
fn flux_probes_name_saturable_inductors_only() {
    let text = format!(
        "t\nV1 p 0 sin(0 100 50)\nR1 p m 1\n.emt nlind L1 m 0 table={SAT}\n\
         .emt xfmr T1 p 0 s 0 v=100,100 r=1,1 l=1m,1m\nRL s 0 1\n"
    );
    let l = ok(&text);
    let p = |s: &str| crate::parse_probe(s).unwrap();
    assert!(l.netlist.check_probe(&p("phi(l1)")).is_ok());
    for bad in ["phi(r1)", "phi(t1.sat)", "phi(t1)", "phi(nope)"] {
        let e = l.netlist.check_probe(&p(bad)).expect_err(bad);
        assert!(e.to_string().contains("not a saturable inductor"), "{e}");
    }
    assert!(crate::parse_probe("phi(a,b)").is_err());
}
