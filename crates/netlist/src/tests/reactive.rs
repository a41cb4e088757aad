//! ngspice's capacitor and inductor models and temperature coefficients (`elab/reactive.rs`).

use super::*;

fn farad(l: &Loaded, name: &str) -> f64 {
    match elem(&l.netlist, name) {
        ElementKind::Capacitor { farad, .. } => *farad,
        k => panic!("{name} is {k:?}"),
    }
}

fn henry(l: &Loaded, name: &str) -> f64 {
    match elem(&l.netlist, name) {
        ElementKind::Inductor { henry, .. } => *henry,
        k => panic!("{name} is {k:?}"),
    }
}

#[test]
fn values_from_models_at_their_temperature() {
    // TEMP 37; CM at TNOM 17 (dT 20), CT at the circuit's TNOM 27 (dT 10)
    let l = ok(
        "t\n.temp 37\nV1 a 0 1\nC1 a 0 CM\nC2 a 0 CM tc1=0.02\nC3 a 0 CT 2u\n\
         C4 a 0 2u CT m=2 scale=1.5\nC5 a 0 1u tc1=0.01 tc2=1e-3 dtemp=-5\nL1 a 0 LM\n\
         L2 a 0 LM temp=27 m=2\nL3 a 0 1m LM\nC6 a 0 __c6\nR6 a 0 __r6\n\
         .model __c6 c(cap=3u tnom=37)\n.model __r6 r(r=10meg)\n\
         .model CM c(cap=1u tnom=17 tc1=0.01)\n.model CT C(tc1=0.01)\n\
         .model LM l(ind=1m tnom=17 tc2=1e-3)\n.tran 1u 1m\n",
    );
    assert!(close(farad(&l, "c1"), 1e-6 * 1.2), "{}", farad(&l, "c1"));
    // the instance's TC1 overrides the model's
    assert!(close(farad(&l, "c2"), 1e-6 * 1.4));
    // the value after the model name, as ngspice reads it; before it as well
    assert!(close(farad(&l, "c3"), 2e-6 * 1.1));
    assert!(close(farad(&l, "c4"), 2e-6 * 1.1 * 1.5 * 2.0));
    // no model: the instance's coefficients at TEMP + dtemp against the circuit's TNOM (dT 5)
    assert!(close(farad(&l, "c5"), 1e-6 * (1.0 + 0.05 + 1e-3 * 25.0)));
    assert!(close(henry(&l, "l1"), 1e-3 * 1.4));
    assert!(close(henry(&l, "l2"), 1e-3 * 1.1 / 2.0));
    // a value given wins over the model's IND, the model's law still applies
    assert!(close(henry(&l, "l3"), 1e-3 * 1.4));
    // model names as KiCad writes them (`__C2`), for C and for R
    assert!(close(farad(&l, "c6"), 3e-6));
    assert!(
        matches!(elem(&l.netlist, "r6"), ElementKind::Resistor { ohm, .. } if close(*ohm, 10e6))
    );
}

#[test]
fn model_errors_name_what_ngspice_does() {
    let e = errs(
        "t\nV1 a 0 1\nC1 a 0 CF\nL1 a 0 LF\nC2 a 0 CG\nC3 a 0 cval\nC4 a 0 CN\n\
         .model CF c(c=100u tc1=1u)\n.model LF L(l=220n)\n.model CG c(cj=1e-3 cap=1n)\n\
         .model CN C(tnom=20)\n.tran 1u 1m\n",
    );
    let m = located(&e);
    let has = |at: &str, what: &str| m.iter().any(|x| x.starts_with(at) && x.contains(what));
    // a model's `c=` / `l=` is ngspice's kind flag: 0 F (open) / 0 H (short)
    assert!(
        has("3:8 ", "`c=1e-4` is not the value") && has("3:8 ", "write `cap=1e-4`"),
        "{m:?}"
    );
    assert!(has("3:8 ", "0 F (an open circuit)"), "{m:?}");
    assert!(
        has("4:8 ", "0 H (a short)") && has("4:8 ", "write `ind="),
        "{m:?}"
    );
    // geometry is not computed
    assert!(has("10:13 ", "`cj` of `cg`: emt does not compute"), "{m:?}");
    // a bare word that names no model
    assert!(
        has("6:8 ", "`cval` is neither a value nor a capacitor model"),
        "{m:?}"
    );
    assert!(has("6:8 ", "needs braces, `{cval}`"), "{m:?}");
    // a model without CAP and an element without a value
    assert!(
        has(
            "7:8 ",
            "`c4` has no value and its model `cn` gives none (`cap=`)"
        ),
        "{m:?}"
    );
    // the wrong kind of model
    let e = errs("t\nV1 a 0 1\nC1 a 0 LM\n.model LM L(ind=1m)\n.tran 1u 1m\n");
    assert!(
        located(&e).contains(&"3:8 model `lm` is not a C model".to_string()),
        "{e:?}"
    );
}
