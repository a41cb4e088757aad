//! `.meas tran` lines: parsing, checks against the circuit, errors and warnings.

use super::*;
use emt_analysis::meas::{Cond, Edge, Kind, Nth, Stat, Trig};

const CIRCUIT: &str =
    "t\nV1 in 0 SIN(0 1 50)\nR1 in out 1\nC1 out 0 1m\n.tran 10u 40m uic\n.param k=2\n";

fn meas(lines: &str) -> Vec<Meas> {
    ok(&format!("{CIRCUIT}{lines}")).netlist.meas
}

fn v(n: &str) -> ProbeReq {
    ProbeReq {
        label: format!("v({n})"),
        what: ProbeWhat::V(n.into(), None),
    }
}

#[test]
fn statistics_find_when_trig_targ() {
    let m = meas(
        ".meas tran VMAX max v(out) from=10m to=30m\n.measure tran vpp PP v(in,out)\n\
         .meas tran q INTEG i(c1)\n.meas tran f1 FIND v(out) AT=5m\n\
         .meas tran f2 find v(in) when v(out)=0.2 rise=2 td=1m\n.meas tran w when v(out) = -0.1 cross=LAST\n\
         .meas tran d trig v(in) val=0.5 rise=1 targ v(out) val=0.5 fall=1\n.meas tran d2 trig at=1m targ v(out) val=0.1\n\
         .meas tran r param='vmax*k/2'\n",
    );
    let names: Vec<&str> = m.iter().map(|x| x.name.as_str()).collect();
    assert_eq!(names, ["vmax", "vpp", "q", "f1", "f2", "w", "d", "d2", "r"]);
    let k = |i: usize| match &m[i].kind {
        MeasKind::Probe(k) => k.clone(),
        MeasKind::Param(_) | MeasKind::Failed(_) => panic!("param"),
    };
    assert_eq!(
        k(0),
        Kind::Stat {
            stat: Stat::Max,
            signal: v("out"),
            from: 10e-3,
            to: Some(30e-3)
        }
    );
    match k(1) {
        Kind::Stat {
            stat: Stat::Pp,
            signal,
            from,
            to: None,
        } => {
            assert_eq!(signal.label, "v(in,out)");
            assert_eq!(from, 0.0);
        }
        k => panic!("{k:?}"),
    }
    assert!(matches!(
        k(2),
        Kind::Stat {
            stat: Stat::Integ,
            signal: ProbeReq {
                what: ProbeWhat::I(_),
                ..
            },
            ..
        }
    ));
    assert_eq!(
        k(3),
        Kind::FindAt {
            signal: v("out"),
            at: 5e-3
        }
    );
    let c = |s: &str, val, edge, nth, from| Cond {
        signal: v(s),
        val,
        edge,
        nth,
        from,
        to: None,
    };
    assert_eq!(
        k(4),
        Kind::FindWhen {
            signal: v("in"),
            when: c("out", 0.2, Edge::Rise, Nth::N(2), 1e-3)
        }
    );
    assert_eq!(
        k(5),
        Kind::When(c("out", -0.1, Edge::Cross, Nth::Last, 0.0))
    );
    assert_eq!(
        k(6),
        Kind::TrigTarg {
            trig: Trig::When(c("in", 0.5, Edge::Rise, Nth::N(1), 0.0)),
            targ: Trig::When(c("out", 0.5, Edge::Fall, Nth::N(1), 0.0)),
        }
    );
    assert_eq!(
        k(7),
        Kind::TrigTarg {
            trig: Trig::At(1e-3),
            targ: Trig::When(c("out", 0.1, Edge::Cross, Nth::N(1), 0.0)),
        }
    );
    let MeasKind::Param(e) = &m[8].kind else {
        panic!("not a param")
    };
    let r = e.eval(&|n| (n == "vmax").then_some(Some(3.0)));
    assert_eq!(r, Ok(3.0));
    assert!(e
        .eval(&|n| (n == "vmax").then_some(None))
        .unwrap_err()
        .contains("`vmax` has no value"));
}

#[test]
fn errors_name_the_place() {
    let e = errs(&format!("{CIRCUIT}.meas tran a max v(nowhere)\n"));
    assert_eq!(e.len(), 1);
    assert_eq!((e[0].span.line, e[0].span.col), (7, 18));
    assert!(
        e[0].message.contains("unknown node `nowhere`"),
        "{}",
        e[0].message
    );
    let e = errs(&format!("{CIRCUIT}.meas tran a find i(r9) at=1m\n"));
    assert!(e[0].message.contains("unknown element `r9`"));
    let e = errs(&format!("{CIRCUIT}.meas tran a deriv v(out) at=1m\n"));
    assert!(
        e[0].message
            .contains("measurement type `deriv` is not supported"),
        "{}",
        e[0].message
    );
    assert_eq!(e[0].span.col, 14);
    let e = errs(&format!("{CIRCUIT}.meas tran a bogus v(out)\n"));
    assert!(e[0].message.contains("unknown measurement type `bogus`"));
    let e = errs(&format!("{CIRCUIT}.meas tran a when v(out)=0.5 rise=0\n"));
    assert!(e[0].message.contains("count 1, 2, ... or LAST"));
    let e = errs(&format!(
        "{CIRCUIT}.meas tran a when v(out)=0.5 rise=1 fall=2\n"
    ));
    assert!(e[0].message.contains("only one of"));
    let e = errs(&format!("{CIRCUIT}.meas tran a max v(out) td=1m\n"));
    assert!(e[0].message.contains("unexpected `td`"), "{}", e[0].message);
    let e = errs(&format!("{CIRCUIT}.meas tran a param='nothing+1'\n"));
    assert!(e[0].message.contains("nothing"), "{}", e[0].message);
    let e = errs(&format!(
        "{CIRCUIT}.meas tran a find v(out) when v(out)=k\n"
    ));
    assert!(e[0].message.contains("needs a number"), "{}", e[0].message);
    let e = errs(&format!("{CIRCUIT}.meas tran a trig v(out) val=1 targ\n"));
    assert!(
        e[0].message.contains("expected a probe"),
        "{}",
        e[0].message
    );
}

#[test]
fn other_analyses_are_warned_about_and_ignored() {
    let l = ok(&format!(
        "{CIRCUIT}.meas ac g max vdb(out)\n.meas dc x when v(out)=1\n"
    ));
    assert!(l.netlist.meas.is_empty());
    let w: Vec<&str> = l.diagnostics.iter().map(|d| d.message.as_str()).collect();
    assert_eq!(
        w.iter()
            .filter(|m| m.contains("is ignored: emt runs transient"))
            .count(),
        2,
        "{w:?}"
    );
}

#[test]
fn param_without_equals_is_a_failed_result_as_in_ngspice() {
    // ngspice 39 runs `.meas tran b param a*2` and prints `b = failed` (checked with `ngspice -b`)
    let l = ok(&format!(
        "{CIRCUIT}.meas tran a max v(out)\n.meas tran b param a*2\n.meas tran c param='b+1'\n"
    ));
    let m = &l.netlist.meas;
    assert_eq!(m.len(), 3);
    assert!(matches!(&m[1].kind, MeasKind::Failed(w) if w.contains("without `=`")));
    assert!(matches!(&m[2].kind, MeasKind::Param(_)));
    let w = (l.diagnostics.iter())
        .find(|d| d.severity == Severity::Warning && d.message.contains("`.meas b`"))
        .expect("a warning");
    assert_eq!((w.span.line, w.span.col), (8, 14), "{w:?}");
}

#[test]
fn too_many_measurements_are_refused() {
    let max = crate::limits::MAX_MEAS;
    let mut t = String::from(CIRCUIT);
    for k in 0..=max {
        t.push_str(&format!(".meas tran m{k} max v(out)\n"));
    }
    let e = errs(&t);
    assert_eq!(e.len(), 1);
    assert!(
        e[0].message.contains("MAX_MEAS = 10000"),
        "{}",
        e[0].message
    );
    assert_eq!(e[0].span.line, 7 + max as u32);
}

#[test]
fn a_name_defined_again_is_a_warning_and_both_are_kept() {
    let l = ok(&format!(
        "{CIRCUIT}.meas tran a max v(out)\n.meas tran A min v(out)\n"
    ));
    let names: Vec<&str> = l.netlist.meas.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["a", "a"]);
    let w: Vec<&Diagnostic> = (l.diagnostics.iter())
        .filter(|d| d.severity == Severity::Warning)
        .collect();
    assert!(
        w.iter()
            .any(|d| d.message.contains("defined again (first at t.cir:7:12)")),
        "{w:?}"
    );
}

#[test]
fn max_at_min_at_probe_equalities_and_par_expressions() {
    let m = meas(
        ".meas tran tm max_at v(out) from=1m to=30m\n.meas tran tn MIN_AT v(in)\n\
         .meas tran te when v(out)=v(in) fall=last\n.meas tran y find par('v(out)*v(in)') at=2m\n",
    );
    let k = |i: usize| match &m[i].kind {
        MeasKind::Probe(k) => k.clone(),
        MeasKind::Param(_) | MeasKind::Failed(_) => panic!("param"),
    };
    assert!(
        matches!(k(0), Kind::Stat { stat: Stat::MaxAt, from, to: Some(to), .. }
        if from == 1e-3 && to == 30e-3)
    );
    assert!(matches!(
        k(1),
        Kind::Stat {
            stat: Stat::MinAt,
            ..
        }
    ));
    let Kind::When(c) = k(2) else { panic!("when") };
    assert_eq!((c.val, c.edge, c.nth), (0.0, Edge::Fall, Nth::Last));
    assert_eq!(c.signal.label, "v(out)=v(in)");
    assert!(matches!(c.signal.what, ProbeWhat::Expr(_)));
    let Kind::FindAt { signal, at } = k(3) else {
        panic!("find")
    };
    assert_eq!((signal.label.as_str(), at), ("par(v(out)*v(in))", 2e-3));
    assert!(matches!(signal.what, ProbeWhat::Expr(_)));
}
