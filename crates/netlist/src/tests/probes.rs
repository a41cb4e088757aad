//! Probe selection (`.save`/`.probe`/`.print`) and the probe expression parser.

use super::*;

#[test]
fn probes_selection() {
    let n = ok("t\nV1 in 0 1\nR1 in out 1\nR2 out 0 1\n.save v(OUT) i(V1)\n.probe v(in, out)\n.print tran i(r1) out\n.tran 1u 1m uic\n").netlist;
    let labels: Vec<&str> = n.probes.iter().map(|p| p.label.as_str()).collect();
    assert_eq!(labels, ["v(out)", "i(v1)", "v(in, out)", "i(r1)", "out"]);
    assert_eq!(
        n.probes[2].what,
        ProbeWhat::V("in".into(), Some("out".into()))
    );
    let n = ok("t\nV1 in 0 1\nR1 in out 1\nR2 out 0 1\n.save all\n").netlist;
    let labels: Vec<&str> = n.probes.iter().map(|p| p.label.as_str()).collect();
    assert_eq!(labels, ["v(in)", "v(out)"]);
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
        "bad probe `va`: expected v(node), v(node1,node2) or i(element)"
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
