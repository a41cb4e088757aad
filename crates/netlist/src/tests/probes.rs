//! Probe selection (`.save`/`.probe`/`.print`) and the probe expression parser.

use super::*;

#[test]
fn probes_selection() {
    let n = ok("t\nV1 in 0 1\nR1 in out 1\nR2 out 0 1\n.save v(OUT) i(V1)\n.probe v(in, out)\n.print tran i(r1) out\n.plot tran V(out) i(r1) v(in)\n.tran 1u 1m uic\n").netlist;
    let labels: Vec<&str> = n.probes.iter().map(|p| p.label.as_str()).collect();
    // a probe named again (`.plot` after `.save`) is one column
    assert_eq!(
        labels,
        ["v(out)", "i(v1)", "v(in, out)", "i(r1)", "out", "v(in)"]
    );
    assert_eq!(
        n.probes[2].what,
        ProbeWhat::V("in".into(), Some("out".into()))
    );
    let n = ok("t\nV1 in 0 1\nR1 in out 1\nR2 out 0 1\n.save all\n").netlist;
    let labels: Vec<&str> = n.probes.iter().map(|p| p.label.as_str()).collect();
    assert_eq!(labels, ["v(in)", "v(out)"]);
}

#[test]
fn print_and_plot_lines_of_other_analyses_are_ignored_with_a_warning() {
    // SpiceSharp's `active-anti-alias-filter.cir` ends with `.PLOT AC VM(pole1) VM(adc)`
    let l = ok("t\nV1 in 0 1\nR1 in out 1\nR2 out 0 1\n.PLOT AC VM(out)\n.print dc v(in)\n.plot tran v(out)\n.tran 1u 1m uic\n");
    let labels: Vec<&str> = l.netlist.probes.iter().map(|p| p.label.as_str()).collect();
    assert_eq!(labels, ["v(out)"]);
    let w: Vec<String> = (l.diagnostics.iter())
        .map(|d| format!("{}:{} {}", d.span.line, d.span.col, d.message))
        .collect();
    assert_eq!(
        w,
        [
            "5:7 `.PLOT AC` is ignored: emt runs transient analyses only",
            "6:8 `.print dc` is ignored: emt runs transient analyses only"
        ]
    );
}

#[test]
fn print_items_separated_by_commas() {
    // ngspice's `res_array.cir`: `.PRINT TRAN I(VR1), I(VR2), I(VR3), I(VR4),I(VR5)`
    let n = ok("t\nV1 a 0 1\nR1 a b 1\nR2 b 0 1\n.PRINT TRAN I(V1), I(R1),I(R2) , v(a,b)\n.tran 1u 1m uic\n").netlist;
    let labels: Vec<&str> = n.probes.iter().map(|p| p.label.as_str()).collect();
    assert_eq!(labels, ["i(v1)", "i(r1)", "i(r2)", "v(a,b)"]);
}

#[test]
fn probe_expression_parser() {
    assert_eq!(
        parse_probe("V(x1.Node)"),
        Ok(ProbeWhat::V("x1.node".into(), None))
    );
    assert_eq!(
        parse_probe("v( a , b )"),
        Ok(ProbeWhat::V("a".into(), Some("b".into())))
    );
    assert_eq!(parse_probe("i(X1.R3)"), Ok(ProbeWhat::I("x1.r3".into())));
    for bad in ["v()", "x(a)", "i(a,b)", "v(a", "va", "v(a,b,c)", "v((a))"] {
        assert!(parse_probe(bad).is_err(), "{bad}");
    }
}

#[test]
fn probe_errors_are_typed_and_keep_their_messages() {
    assert_eq!(
        parse_probe("va").unwrap_err().to_string(),
        "bad probe `va`: expected v(node), v(node1,node2), i(element), or sums, differences, products and quotients of them and constants"
    );
    let n = ok("t\nR1 a 0 1\n").netlist;
    let e = n.check_probe(&ProbeWhat::V("a".into(), Some("b".into())));
    assert_eq!(e, Err(ProbeError::UnknownNode { node: "b".into() }));
    assert_eq!(e.unwrap_err().to_string(), "unknown node `b` in probe");
    let e = n.check_probe(&ProbeWhat::I("r2".into())).unwrap_err();
    assert_eq!(e.to_string(), "unknown element `r2` in probe");
    let built = build(&n).unwrap();
    assert_eq!(
        built.probe(&ProbeWhat::I("r2".into())).unwrap_err(),
        ProbeError::UnknownElement {
            element: "r2".into()
        }
    );
}

#[test]
fn probe_expressions_parse_to_postfix_programs() {
    let v = |n: &str| ExprOp::Probe(ProbeWhat::V(n.into(), None));
    let num = |x: f64| ExprOp::Num(x.to_bits());
    let expr = |s: &str| match parse_probe(s) {
        Ok(ProbeWhat::Expr(e)) => e.ops,
        other => panic!("{s}: {other:?}"),
    };
    assert_eq!(expr("V(2)+0.2"), [v("2"), num(0.2), ExprOp::Add]);
    // braced, as Xyce's and ngspice's `.print` write expressions
    assert_eq!(expr("{V(2)+0.2}"), [v("2"), num(0.2), ExprOp::Add]);
    assert_eq!(expr("{ i(v1) - 1.0 }"), expr("i(v1)-1.0"));
    assert_eq!(parse_probe("{v(a)}"), Ok(ProbeWhat::V("a".into(), None)));
    for bad in ["{v(a)", "v(a)}", "{{v(a)}}", "{}"] {
        assert!(parse_probe(bad).is_err(), "{bad}");
    }
    assert_eq!(expr("v(a) - v(b)"), [v("a"), v("b"), ExprOp::Sub]);
    assert_eq!(expr("2*v(x)"), [num(2.0), v("x"), ExprOp::Mul]);
    assert_eq!(
        expr("v(out)*i(vin)"),
        [
            v("out"),
            ExprOp::Probe(ProbeWhat::I("vin".into())),
            ExprOp::Mul
        ]
    );
    // precedence, unary minus, parentheses, SPICE suffixes
    assert_eq!(
        expr("-v(a)+v(b)*1k"),
        [
            v("a"),
            ExprOp::Neg,
            v("b"),
            num(1e3),
            ExprOp::Mul,
            ExprOp::Add
        ]
    );
    assert_eq!(
        expr("(v(a)+v(b))/2"),
        [v("a"), v("b"), ExprOp::Add, num(2.0), ExprOp::Div]
    );
    for bad in [
        "v(a)+",
        "2+3",
        "v(a)+x",
        "v(a)*(v(b)",
        "v(a)++",
        "v(a)+v(b,c,d)",
    ] {
        assert!(parse_probe(bad).is_err(), "{bad}");
    }
}

#[test]
fn probe_expressions_on_print_lines_keep_their_text_as_label() {
    let n = ok("t\nV1 in 0 1\nR1 in out 1\nR2 out 0 1\n.print tran v(in) - v(out) V(OUT)+0.2 2*i(r1) out\n.tran 1u 1m\n").netlist;
    let labels: Vec<&str> = n.probes.iter().map(|p| p.label.as_str()).collect();
    assert_eq!(labels, ["v(in) - v(out)", "v(out)+0.2", "2*i(r1)", "out"]);
    // a leaf the circuit does not have is named
    let e = errs("t\nR1 a 0 1\n.print tran v(a)-v(zz)\n");
    assert!(
        e.iter().any(|d| d.message.contains("unknown node `zz`")),
        "{e:?}"
    );
}

/// Every row of a run of `text` (probes `probes`, else the netlist's).
fn rows(text: &str, probes: &[&str]) -> (Vec<String>, Vec<(f64, Vec<f64>)>) {
    use crate::setup;
    struct Keep(Vec<(f64, Vec<f64>)>);
    impl emt_core::Sink for Keep {
        fn record(&mut self, t: f64, v: &[f64]) -> Result<bool, emt_core::SinkError> {
            self.0.push((t, v.to_vec()));
            Ok(true)
        }
    }
    let name = std::path::Path::new("t.cir");
    let src = setup::Source::Text { name, text };
    let loaded = setup::load(src, &LoadOptions::default()).unwrap();
    let nl = &loaded.netlist;
    let req: Vec<String> = probes.iter().map(|p| p.to_string()).collect();
    let sel = setup::select_probes(nl, &req).unwrap();
    let times = setup::times(nl, None, None, setup::DEFAULT_MAX_STEPS).unwrap();
    let opts = emt_core::SimOptions::new(times.dt);
    let mut p = setup::prepare(nl, name, &sel, times, opts).unwrap();
    let mut k = Keep(Vec::new());
    p.run(&mut k, &mut |_| true).unwrap();
    (sel.into_iter().map(|s| s.0).collect(), k.0)
}

#[test]
fn probe_expression_columns_are_computed_from_their_probes_every_row() {
    let net = "t\nV1 in 0 sin(0 10 50)\nR1 in out 3\nC1 out 0 100u\nL1 out 0 10m\n.tran 50u 40m\n";
    let (labels, r) = rows(
        net,
        &[
            "v(in)",
            "v(out)",
            "i(l1)",
            "V(in)-v(out)",
            "v(out)*i(l1)",
            "2*v(out)+0.5",
            "-i(l1)/4",
        ],
    );
    assert_eq!(labels[3], "v(in)-v(out)");
    assert!(r.len() > 100);
    for (t, v) in &r {
        assert_eq!(v[3], v[0] - v[1], "t = {t}");
        assert_eq!(v[4], v[1] * v[2], "t = {t}");
        assert_eq!(v[5], 2.0 * v[1] + 0.5, "t = {t}");
        assert_eq!(v[6], -v[2] / 4.0, "t = {t}");
    }
    // the same simple columns with and without expressions beside them: bit-identical
    let (_, plain) = rows(net, &["v(in)", "v(out)", "i(l1)"]);
    for ((_, a), (_, b)) in plain.iter().zip(&r) {
        assert_eq!(a[..], b[..3]);
    }
    // an expression whose probes are not columns of their own
    let (_, only) = rows(net, &["v(in)-v(out)"]);
    for ((_, a), (_, b)) in only.iter().zip(&r) {
        assert_eq!(a[0], b[3]);
    }
    // braced, as Xyce's `.print tran v(1) {v(1)+0.2}`: the same column
    let (_, braced) = rows(net, &["{V(in) - v(out)}"]);
    for ((_, a), (_, b)) in braced.iter().zip(&r) {
        assert_eq!(a[0], b[3]);
    }
    let n = ok("t\nV1 1 0 1\nR1 1 0 1\n.print tran v(1) {v(1)+0.2}\n.tran 1u 1m\n").netlist;
    assert!(
        matches!(n.probes[1].what, ProbeWhat::Expr(_)),
        "{:?}",
        n.probes
    );
    // Xyce's hierarchy separator: `i(x1:r1)` is the current of `x1.r1`, the same column
    let net = "t\nV1 in 0 sin(0 10 50)\nX1 in 0 s\n.subckt s a b\nR1 a b 3\n.ends\n.tran 1m 20m\n";
    let (_, a) = rows(net, &["i(x1.r1)", "i(X1:R1)"]);
    assert!(a.iter().all(|(_, v)| v[0] == v[1]) && a.iter().any(|(_, v)| v[0] != 0.0));
    let n = ok(net).netlist;
    assert!(n.check_probe(&ProbeWhat::I("x1:r1".into())).is_ok());
    assert!(n.check_probe(&ProbeWhat::I("x1:r2".into())).is_err());
}

#[test]
fn the_first_row_holds_the_initial_conditions() {
    // UIC: c1 at 6 V, l1 at 2 mA through r3 (0.2 V), c2 at 0 V; v(in) is the source's
    let net = "t\nv1 in 0 dc 10\nr1 in out 1k\nc1 out 0 1u ic=6\nr2 out mid 1k\nc2 mid 0 1u\nl1 mid x 1m ic=2m\nr3 x 0 100\n.tran 10u 1m uic\n";
    let (_, r) = rows(net, &["v(in)", "v(out)", "v(mid)", "v(x)", "i(l1)"]);
    let (t, v) = &r[0];
    assert_eq!(*t, 0.0);
    let want = [10.0, 6.0, 0.0, 0.2, 2e-3];
    for (k, (got, want)) in v.iter().zip(want).enumerate() {
        assert!((got - want).abs() < 1e-9, "column {k}: {got} vs {want}");
    }
    // .ic v(n)= on a node with a capacitor to ground
    let (_, r) = rows(
        "t\nr1 a 0 1k\nc1 a 0 1u\n.ic v(a)=5\n.tran 10u 1m uic\n",
        &["v(a)"],
    );
    assert!((r[0].1[0] - 5.0).abs() < 1e-9, "{:?}", r[0]);
    assert!(r[1].1[0] < 5.0 && r[1].1[0] > 4.9, "{:?}", r[1]);
    // a network at rest keeps its first row as before (all zero but the sources)
    let (_, r) = rows(
        "t\nv1 in 0 dc 10\nr1 in out 1k\nc1 out 0 1u\n.tran 10u 1m\n",
        &["v(in)", "v(out)"],
    );
    assert_eq!(r[0].1, [10.0, 0.0]);
}

#[test]
fn probe_functions_as_xyce_prints_them() {
    let v1 = ExprOp::Probe(ProbeWhat::V("1".into(), None));
    let prog = |s: &str| match parse_probe(s) {
        Ok(ProbeWhat::Expr(x)) => x.ops,
        other => panic!("{s}: {other:?}"),
    };
    assert_eq!(prog("int(v(1))"), [v1.clone(), ExprOp::Call(ProbeFn::Int)]);
    assert_eq!(
        prog("{NINT(V(1) + 6.0)}"),
        [
            v1.clone(),
            ExprOp::Num(6.0f64.to_bits()),
            ExprOp::Add,
            ExprOp::Call(ProbeFn::Nint)
        ]
    );
    assert_eq!(
        prog("2*abs(v(1))"),
        [
            ExprOp::Num(2.0f64.to_bits()),
            v1,
            ExprOp::Call(ProbeFn::Abs),
            ExprOp::Mul
        ]
    );
    // a function of no probe, or an unknown one, is no probe
    for bad in ["int(2)", "foo(v(1))", "int(v(1)", "int v(1)"] {
        assert!(parse_probe(bad).is_err(), "{bad}");
    }
    assert_eq!(ProbeFn::Int.apply(-2.7), -2.0);
    assert_eq!(ProbeFn::Nint.apply(2.5), 2.0);
    assert_eq!(ProbeFn::Nint.apply(-3.5), -4.0);
    assert_eq!(ProbeFn::Floor.apply(-2.2), -3.0);
    assert_eq!(ProbeFn::Ceil.apply(-2.2), -2.0);
    // per row, from the leaf probe
    let net = "t\nV1 1 0 sin(0 5 1k)\nR1 1 0 1\n.tran 10u 2m\n";
    let (_, r) = rows(
        net,
        &[
            "v(1)",
            "int(v(1))",
            "{floor(v(1))}",
            "ceil(v(1))",
            "nint(v(1)+6)",
        ],
    );
    assert!(r.len() > 100);
    for (t, v) in &r {
        assert_eq!(v[1], v[0].trunc(), "t = {t}");
        assert_eq!(v[2], v[0].floor(), "t = {t}");
        assert_eq!(v[3], v[0].ceil(), "t = {t}");
        assert_eq!(v[4], (v[0] + 6.0).round_ties_even(), "t = {t}");
    }
}
