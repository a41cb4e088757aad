//! Subcircuits (scopes, nesting, parameters, errors) and `.include` files.

use super::*;

#[test]
fn subcircuits_scoped_nested_and_overridden() {
    let text = "t
.param g=10
.subckt branch a b params: r=1 l=1m
.param r2={2*r}
R1 a mid {r}
L1 mid b {l}
R2 mid 0 {r2*g}
.ends branch
.subckt pair p q
.subckt inner x
Rin x 0 5
.ends
X1 p q branch r=3
X2 q 0 branch
Xi q inner
.ends pair
XA in out pair
V1 in 0 1
.tran 1u 1m uic
";
    let n = ok(text).netlist;
    assert_eq!(
        *elem(&n, "xa.x1.r1"),
        ElementKind::Resistor {
            a: "in".into(),
            b: "xa.x1.mid".into(),
            ohm: 3.0
        }
    );
    assert_eq!(
        *elem(&n, "xa.x1.r2"),
        ElementKind::Resistor {
            a: "xa.x1.mid".into(),
            b: "0".into(),
            ohm: 60.0
        }
    );
    assert_eq!(
        *elem(&n, "xa.x2.r2"),
        ElementKind::Resistor {
            a: "xa.x2.mid".into(),
            b: "0".into(),
            ohm: 20.0
        }
    );
    assert_eq!(
        *elem(&n, "xa.x2.l1"),
        ElementKind::Inductor {
            a: "xa.x2.mid".into(),
            b: "0".into(),
            henry: 1e-3,
            ic: None
        }
    );
    assert_eq!(
        *elem(&n, "xa.xi.rin"),
        ElementKind::Resistor {
            a: "out".into(),
            b: "0".into(),
            ohm: 5.0
        }
    );
    assert_eq!(n.top_nodes, ["in", "out"]);
    assert!(n.nodes.contains("xa.x1.mid"));
    assert!(n
        .check_probe(&ProbeWhat::V("xa.x1.mid".into(), None))
        .is_ok());
    assert!(n.check_probe(&ProbeWhat::I("xa.x2.r1".into())).is_ok());
    assert!(n.check_probe(&ProbeWhat::V("mid".into(), None)).is_err());
}

#[test]
fn subcircuit_errors() {
    let text = "t
.subckt a p
Xb p b
.ends
.subckt b p
Xa p a
.ends
.subckt c p q params: r=1
R1 p q {r}
.ends
X1 n a
X2 n c
X3 n 0 c k=2
X4 n 0 nosuch
.subckt self p
X9 p self
.ends
X5 n self
.subckt inner_only p
.subckt hidden p
R1 p 0 1
.ends
.ends
X6 n hidden
";
    let e = errs(text);
    let msgs: Vec<String> = e
        .iter()
        .map(|d| format!("{}:{} {}", d.span.line, d.span.col, d.message))
        .collect();
    assert!(
        msgs.iter()
            .any(|m| m.starts_with("6:6 recursive subcircuit `a` (a -> b -> a)")),
        "{msgs:?}"
    );
    assert!(
        msgs.iter()
            .any(|m| m.starts_with("12:1 `x2` connects 1 nodes but subcircuit `c` has 2 ports")),
        "{msgs:?}"
    );
    assert!(
        msgs.iter()
            .any(|m| m.starts_with("13:10 subcircuit `c` has no parameter `k`")),
        "{msgs:?}"
    );
    assert!(
        msgs.iter()
            .any(|m| m.starts_with("14:8 unknown subcircuit `nosuch`")),
        "{msgs:?}"
    );
    assert!(
        msgs.iter()
            .any(|m| m.starts_with("16:6 recursive subcircuit `self` (self -> self)")),
        "{msgs:?}"
    );
    assert!(
        msgs.iter()
            .any(|m| m.starts_with("24:6 unknown subcircuit `hidden`")),
        "{msgs:?}"
    );
}

#[test]
fn unterminated_subckt_and_stray_ends() {
    let e = errs("t\n.ends\n.subckt s a\nR1 a 0 1\n");
    let msgs: Vec<&str> = e.iter().map(|d| d.message.as_str()).collect();
    assert_eq!(
        msgs,
        ["`.ends` without `.subckt`", "subcircuit `s` has no `.ends`"]
    );
}

#[test]
fn includes_relative_and_recursive() {
    let files = mem(&[
        ("dir/main.cir", ""),
        (
            "dir/sub/parts.inc",
            "* parts\n.include ../models.inc\nR1 a b {rv}\n",
        ),
        ("dir/models.inc", ".param rv=7\n.model dd D(rs=3m)\n"),
        ("dir/loop1.inc", ".include loop2.inc\n"),
        ("dir/loop2.inc", "R9 x 0 1\n.inc \"loop1.inc\"\n"),
    ]);
    let l = load_str(
        Path::new("dir/main.cir"),
        "t\n.include sub/parts.inc\nD1 b 0 dd\n",
        &files,
    )
    .unwrap();
    assert_eq!(
        *elem(&l.netlist, "r1"),
        ElementKind::Resistor {
            a: "a".into(),
            b: "b".into(),
            ohm: 7.0
        }
    );
    assert_eq!(
        *elem(&l.netlist, "d1"),
        ElementKind::SpiceDiode {
            anode: "b".into(),
            cathode: "0".into(),
            d: emt_core::SpiceDiode {
                rs: 3e-3,
                ..Default::default()
            }
        }
    );
    let e = errs_files(
        "dir/main.cir",
        "t\n.include loop1.inc\n.include missing.inc\n",
        &files,
    );
    assert_eq!(e.len(), 2, "{e:?}");
    assert!(e[0].message.contains("recursive include of `loop1.inc`"));
    assert_eq!(e[0].span.file.as_ref(), "dir/loop2.inc");
    assert_eq!((e[0].span.line, e[0].span.col), (2, 6));
    assert!(e[1].message.contains("cannot read include file"));
    assert_eq!((e[1].span.line, e[1].span.col), (3, 10));
}

#[test]
fn a_subcircuit_defined_again_keeps_the_first_as_ngspice() {
    // ngspice 39: "redefinition of .subckt div, ignored"; v(m) = 0.5 with the first (1k)
    let l = ok(
        ".title t\n.subckt div a b\nR1 a b 1k\n.ends\n.subckt div a b\nR1 a b 3k\n.ends\n\
                V1 in 0 1\nR0 in m 1k\nX1 m 0 div\n.tran 1u 2u\n",
    );
    match elem(&l.netlist, "x1.r1") {
        ElementKind::Resistor { ohm, .. } => assert_eq!(*ohm, 1e3),
        k => panic!("{k:?}"),
    }
    let w = located(&l.diagnostics);
    assert!(
        w.iter()
            .any(|m| m.starts_with("5:9 subcircuit `div` defined again")),
        "{w:?}"
    );
}

#[test]
fn a_second_tran_is_ignored_with_a_warning() {
    // a deck that includes a netlist with its own `.tran`: the first is run
    let l = ok("t\nV1 a 0 1\nR1 a 0 1k\n.tran 1u 5m\n.tran 10u 1m\n");
    assert_eq!(l.netlist.tran.as_ref().map(|t| t.tstop), Some(5e-3));
    let w = located(&l.diagnostics);
    assert!(
        w.iter()
            .any(|m| m.starts_with("5:1 second `.tran` ignored")),
        "{w:?}"
    );
}
