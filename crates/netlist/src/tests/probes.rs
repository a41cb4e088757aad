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
