//! Unit tests of the whole front end: text in, validated netlist or positioned diagnostics out.

use super::*;
use crate::parse::Files;
use std::collections::HashMap;
use std::path::PathBuf;

struct MemFiles(HashMap<PathBuf, String>);

impl Files for MemFiles {
    fn read(&self, path: &Path) -> std::io::Result<String> {
        self.0
            .get(&self.canonical(path))
            .cloned()
            .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"))
    }
    fn canonical(&self, path: &Path) -> PathBuf {
        // normalise `a/./b` and `a/x/../b`
        let mut out = PathBuf::new();
        for c in path.components() {
            match c {
                std::path::Component::CurDir => {}
                std::path::Component::ParentDir => {
                    out.pop();
                }
                c => out.push(c),
            }
        }
        out
    }
}

fn mem(files: &[(&str, &str)]) -> MemFiles {
    MemFiles(
        files
            .iter()
            .map(|(p, t)| (PathBuf::from(p), t.to_string()))
            .collect(),
    )
}

fn ok(text: &str) -> Loaded {
    match load_str(Path::new("t.cir"), text, &mem(&[])) {
        Ok(l) => l,
        Err(e) => panic!("unexpected errors:\n{e}"),
    }
}

fn errs(text: &str) -> Vec<Diagnostic> {
    errs_files("t.cir", text, &mem(&[]))
}

fn errs_files(path: &str, text: &str, files: &MemFiles) -> Vec<Diagnostic> {
    match load_str(Path::new(path), text, files) {
        Ok(_) => panic!("expected errors"),
        Err(NetlistError::Invalid { diagnostics }) => diagnostics
            .into_iter()
            .filter(|d| d.severity == Severity::Error)
            .collect(),
        Err(e) => panic!("{e}"),
    }
}

fn elem<'a>(n: &'a Netlist, name: &str) -> &'a ElementKind {
    &n.elements
        .iter()
        .find(|e| e.name == name)
        .unwrap_or_else(|| panic!("no element {name}"))
        .kind
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1e-30)
}

#[test]
fn basic_elements_values_and_nodes() {
    let l = ok("title\nV1 In 0 DC 5\nR1 in MID 1kOhm\nL1 mid out 10mH IC=0.5\nC1 out 0 4.7uF ic=2\nI1 0 out 1m\n.tran 1u 10m uic\n.end\n");
    let n = &l.netlist;
    assert_eq!(n.title, "title");
    assert_eq!(n.top_nodes, ["in", "mid", "out"]);
    assert_eq!(
        *elem(n, "v1"),
        ElementKind::Vsource {
            pos: "in".into(),
            neg: "0".into(),
            wave: Wave::Dc(5.0)
        }
    );
    assert_eq!(
        *elem(n, "r1"),
        ElementKind::Resistor {
            a: "in".into(),
            b: "mid".into(),
            ohm: 1000.0
        }
    );
    assert_eq!(
        *elem(n, "l1"),
        ElementKind::Inductor {
            a: "mid".into(),
            b: "out".into(),
            henry: 10e-3,
            ic: Some(0.5)
        }
    );
    match elem(n, "c1") {
        ElementKind::Capacitor { farad, ic, .. } => {
            assert!(close(*farad, 4.7e-6) && *ic == Some(2.0))
        }
        k => panic!("{k:?}"),
    }
    assert_eq!(
        *elem(n, "i1"),
        ElementKind::Isource {
            pos: "0".into(),
            neg: "out".into(),
            wave: Wave::Dc(1e-3)
        }
    );
    assert!(l.diagnostics.is_empty(), "{:?}", l.diagnostics);
}

#[test]
fn title_line_is_never_an_element_and_end_stops() {
    let l = ok("R1 a b garbage\nR1 a 0 1\n.end\nthis is not parsed\n");
    assert_eq!(l.netlist.elements.len(), 1);
}

#[test]
fn tran_fields_and_emt_step() {
    let n = ok("t\nR1 a 0 1\n.tran 10u 0.2 0.1 1u UIC\n").netlist;
    let t = n.tran.unwrap();
    assert_eq!(
        (t.tstep, t.tstop, t.tstart, t.tmax, t.uic),
        (10e-6, 0.2, 0.1, Some(1e-6), true)
    );
    assert_eq!(t.dt(), 1e-6);
    let n = ok("t\nR1 a 0 1\n.tran 5u 1m uic\n").netlist;
    assert_eq!(n.tran.unwrap().dt(), 5e-6);
}

#[test]
fn tran_without_uic_warns() {
    let l = ok("t\nR1 a 0 1\n.tran 5u 1m\n");
    assert!(l
        .diagnostics
        .iter()
        .any(|d| d.severity == Severity::Warning && d.message.contains("UIC")));
}

#[test]
fn params_expressions_forward_references() {
    let n = ok("t\n.param r2={2*r1} r1=1k\n.param l = sqrt(4) * 1m c='max(1u, 2u)'\nR1 a 0 {r2 + 1}\nL1 a b {l}\nC1 b 0 {c}\nR2 b 0 {-2^2+5}\n.tran 1u 1m uic\n").netlist;
    assert_eq!(
        *elem(&n, "r1"),
        ElementKind::Resistor {
            a: "a".into(),
            b: "0".into(),
            ohm: 2001.0
        }
    );
    match elem(&n, "l1") {
        ElementKind::Inductor { henry, .. } => assert!(close(*henry, 2e-3)),
        k => panic!("{k:?}"),
    }
    match elem(&n, "c1") {
        ElementKind::Capacitor { farad, .. } => assert!(close(*farad, 2e-6)),
        k => panic!("{k:?}"),
    }
    assert_eq!(
        *elem(&n, "r2"),
        ElementKind::Resistor {
            a: "b".into(),
            b: "0".into(),
            ohm: 1.0
        }
    );
}

#[test]
fn param_errors_undefined_cycle_duplicate() {
    let e = errs("t\n.param a={b+1} b={a*2}\n.param c=1 c=2\nR1 x 0 {nope*2}\n");
    let msgs: Vec<&str> = e.iter().map(|d| d.message.as_str()).collect();
    assert!(
        msgs.iter().any(|m| m.contains("depends on itself")),
        "{msgs:?}"
    );
    assert!(
        msgs.iter().any(|m| m.contains("duplicate parameter `c`")),
        "{msgs:?}"
    );
    let und = e
        .iter()
        .find(|d| d.message.contains("undefined parameter `nope`"))
        .expect("undefined");
    assert_eq!((und.span.line, und.span.col), (4, 9));
}

#[test]
fn waveforms_with_spice_defaults() {
    let n = ok("t\nV1 a 0 SIN(0 325 50 0 0 -120)\nV2 b 0 sin(1 2)\nV3 c 0 PULSE(0 5 1m)\nV4 d 0 PWL(0 0 1m 1 2m -1) r=0\nV5 e 0 DC 0 SIN(0 1 60)\nR1 a b 1\nR2 c d 1\nR3 e 0 1\n.tran 1u 0.1 uic\n").netlist;
    assert_eq!(
        *elem(&n, "v1"),
        ElementKind::Vsource {
            pos: "a".into(),
            neg: "0".into(),
            wave: Wave::Sin {
                vo: 0.0,
                va: 325.0,
                freq: 50.0,
                td: 0.0,
                theta: 0.0,
                phase_deg: -120.0
            }
        }
    );
    match elem(&n, "v2") {
        ElementKind::Vsource {
            wave: Wave::Sin { freq, .. },
            ..
        } => assert!(close(*freq, 10.0)),
        k => panic!("{k:?}"),
    }
    match elem(&n, "v3") {
        ElementKind::Vsource {
            wave:
                Wave::Pulse {
                    td,
                    tr,
                    tf,
                    pw,
                    per,
                    ..
                },
            ..
        } => {
            assert_eq!((*td, *tr, *tf, *pw, *per), (1e-3, 1e-6, 1e-6, 0.1, 0.1))
        }
        k => panic!("{k:?}"),
    }
    assert_eq!(
        *elem(&n, "v4"),
        ElementKind::Vsource {
            pos: "d".into(),
            neg: "0".into(),
            wave: Wave::Pwl {
                points: vec![(0.0, 0.0), (1e-3, 1.0), (2e-3, -1.0)],
                repeat_from: Some(0.0)
            }
        }
    );
    match elem(&n, "v5") {
        ElementKind::Vsource {
            wave: Wave::Sin { freq, .. },
            ..
        } => assert_eq!(*freq, 60.0),
        k => panic!("{k:?}"),
    }
}

#[test]
fn waveform_errors() {
    let e = errs("t\nV1 a 0 SIN(0)\nV2 a 0 PWL(0 1 2)\nV3 a 0 PWL(1 0 0 1)\nV4 a 0\nV5 a 0 foo\n.tran 1u 1m uic\n");
    let lines: Vec<u32> = e.iter().map(|d| d.span.line).collect();
    assert_eq!(lines, [2, 3, 4, 5, 6], "{e:?}");
}

#[test]
fn switch_and_diode_models() {
    let n = ok("t\n.model sw1 SW(Vt=0.5 Vh=0.1 Ron=1m Roff=1meg)\n.model d1 D(Is=1e-14 N=1.5 Rs=2m vf=0.7 cjo=1p)\n.model d2 d(is=1e-12)\nS1 a 0 c 0 sw1 ON\nS2 a b c 0 SW1\nD1 a b d1\nD2 b 0 d2\nV1 c 0 1\n.tran 1u 1m uic\n").netlist;
    assert_eq!(
        *elem(&n, "s1"),
        ElementKind::VSwitch {
            a: "a".into(),
            b: "0".into(),
            cp: "c".into(),
            cn: "0".into(),
            vt: 0.5,
            vh: 0.1,
            ron: 1e-3,
            roff: 1e6,
            on: true
        }
    );
    match elem(&n, "s2") {
        ElementKind::VSwitch { on, .. } => assert!(!on),
        k => panic!("{k:?}"),
    }
    assert_eq!(
        *elem(&n, "d1"),
        ElementKind::Diode {
            anode: "a".into(),
            cathode: "b".into(),
            ron: 2e-3,
            roff: 1e6,
            vf: 0.7
        }
    );
    assert_eq!(
        *elem(&n, "d2"),
        ElementKind::Diode {
            anode: "b".into(),
            cathode: "0".into(),
            ron: 1e-3,
            roff: 1e6,
            vf: 0.0
        }
    );
}

#[test]
fn model_errors() {
    let e = errs("t\n.model sw1 SW(Ron=1)\n.model d1 D(rs=1)\n.model q1 NPN(bf=100)\nS1 a 0 c 0 d1\nD1 a 0 nomodel\nD2 a 0 sw1\n.model sw1 sw(ron=2)\n");
    let msgs: Vec<String> = e
        .iter()
        .map(|d| format!("{}:{} {}", d.span.line, d.span.col, d.message))
        .collect();
    assert!(
        msgs.contains(&"4:11 model type `NPN` is not supported (SW and D are)".to_string()),
        "{msgs:?}"
    );
    assert!(
        msgs.contains(&"5:12 model `d1` is not a SW model".to_string()),
        "{msgs:?}"
    );
    assert!(
        msgs.contains(&"6:8 unknown model `nomodel`".to_string()),
        "{msgs:?}"
    );
    assert!(
        msgs.contains(&"7:8 model `sw1` is not a D model".to_string()),
        "{msgs:?}"
    );
    assert!(
        msgs.iter()
            .any(|m| m.starts_with("8:8 duplicate model `sw1`")),
        "{msgs:?}"
    );
}

#[test]
fn coupling_checks() {
    let n = ok("t\nL1 a 0 1m\nL2 b 0 4m\nK1 L1 L2 0.99\nR1 a b 1\n").netlist;
    assert_eq!(
        *elem(&n, "k1"),
        ElementKind::Coupling {
            l1: "l1".into(),
            l2: "l2".into(),
            k: 0.99
        }
    );
    let e = errs("t\nL1 a 0 1m\nR2 b 0 4\nK1 L1 R2 0.9\nK2 L1 L9 0.9\nK3 L1 L1 1.5\n");
    let msgs: Vec<&str> = e.iter().map(|d| d.message.as_str()).collect();
    assert!(msgs.contains(&"`r2` is not an inductor"), "{msgs:?}");
    assert!(msgs.contains(&"unknown inductor `l9`"), "{msgs:?}");
    assert!(msgs.iter().any(|m| m.contains("(0, 1)")), "{msgs:?}");
}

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
        ElementKind::Diode {
            anode: "b".into(),
            cathode: "0".into(),
            ron: 3e-3,
            roff: 1e6,
            vf: 0.0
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
fn every_error_in_a_file_is_reported_with_position() {
    let text = "t
R1 a b 1.2
R2 a
C1 a b
R1 x y 2
Q1 a b c qmod
.foo bar
Z
R3 a b {1+}
V1 a 0 1.2.3
.probe v(nowhere) i(r99) v(a,b)
.tran 1u 1m uic
";
    let e = errs(text);
    let got: Vec<(u32, u32)> = e.iter().map(|d| (d.span.line, d.span.col)).collect();
    let m: Vec<String> = e
        .iter()
        .map(|d| format!("{}:{} {}", d.span.line, d.span.col, d.message))
        .collect();
    assert_eq!(
        got,
        [
            (3, 1),
            (4, 1),
            (5, 1),
            (6, 1),
            (7, 1),
            (8, 1),
            (9, 11),
            (10, 8),
            (11, 8),
            (11, 19)
        ],
        "{m:#?}"
    );
    assert!(e[0].message.contains("needs 2 nodes"));
    assert!(e[1].message.contains("has no value"));
    assert!(e[2]
        .message
        .contains("duplicate element name `r1` (first defined at t.cir:2:1)"));
    assert!(e[3].message.contains("not supported"));
    assert!(e[4].message.contains("`.foo`"));
    assert!(e[7].message.contains("bad number `1.2.3`"));
    assert!(e[8].message.contains("unknown node `nowhere`"));
    assert!(e[9].message.contains("unknown element `r99`"));
}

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
fn options_and_control_blocks() {
    let l = ok("t\nR1 a 0 1\n.options reltol=1e-4 method=gear foo=1 bar\n.control\nrun\nwrdata x.txt v(a)\n.endc\n.tran 1u 1m uic\n");
    let w: Vec<String> = l
        .diagnostics
        .iter()
        .map(|d| {
            format!(
                "{:?} {}:{} {}",
                d.severity, d.span.line, d.span.col, d.message
            )
        })
        .collect();
    assert!(
        w.contains(
            &"Warning 3:29 method `gear` ignored: emt integrates with the trapezoidal rule"
                .to_string()
        ),
        "{w:?}"
    );
    assert!(
        w.contains(&"Warning 3:34 unknown option `foo` ignored".to_string()),
        "{w:?}"
    );
    assert!(
        w.contains(&"Warning 3:40 unknown option `bar` ignored".to_string()),
        "{w:?}"
    );
    assert!(
        w.iter()
            .any(|m| m.starts_with("Note 4:1 `.control` block skipped")),
        "{w:?}"
    );
}

#[test]
fn emt_elements() {
    let text = "t
.param vhv=11k
.emt vsrc3 VS a b c 0 vll={vhv} f=50 phase=-30
.emt xfmr T1 a 0 lv 0 v={vhv},400 r=0.5,0.001 l=20m,26u lm=300
.emt xfmr T2 b 0 s1 0 s2 0 v=230,115,115
.emt xfmr3 TX a b c la lb lc conn=D,yg vll=11k,400 r=1,0.002 l=40m,60u rm=2meg lm=500
.emt xfmr3 TY a b c ya yb yc conn=y,y vll=11k,11k l=1m,1m
.emt breaker BRK1 lv 0 t=0.1,0.2 closed izero ron=2m
.emt igbt Q1 a lv ctrl=g,0 vt=0.5
.emt igbt Q2 lv 0
.emt vext VINV g 0 init=1
.emt iext IINJ 0 s1
R1 s2 0 1
";
    let n = ok(text).netlist;
    assert_eq!(
        *elem(&n, "vs"),
        ElementKind::Vsrc3 {
            abc: ["a".into(), "b".into(), "c".into()],
            n: "0".into(),
            vll: 11e3,
            freq: 50.0,
            phase_deg: -30.0
        }
    );
    match elem(&n, "t1") {
        ElementKind::Xfmr { windings, rm, lm } => {
            assert_eq!(windings.len(), 2);
            assert_eq!(
                windings[1],
                elab::Winding1 {
                    pos: "lv".into(),
                    neg: "0".into(),
                    v: 400.0,
                    r: 0.001,
                    l: 26e-6
                }
            );
            assert!(rm.is_infinite() && *lm == 300.0);
        }
        k => panic!("{k:?}"),
    }
    match elem(&n, "t2") {
        ElementKind::Xfmr { windings, .. } => assert_eq!(
            windings.iter().map(|w| w.v).collect::<Vec<_>>(),
            [230.0, 115.0, 115.0]
        ),
        k => panic!("{k:?}"),
    }
    match elem(&n, "tx") {
        ElementKind::Xfmr3 { sides, rm, lm } => {
            assert_eq!(
                (sides[0].conn, sides[1].conn),
                (elab::Conn::D, elab::Conn::Yg)
            );
            assert_eq!(
                (sides[1].vll, sides[1].r, *rm, *lm),
                (400.0, 0.002, 2e6, 500.0)
            );
            assert!(close(sides[1].l, 60e-6));
        }
        k => panic!("{k:?}"),
    }
    assert!(n.nodes.contains("ty.n1") && n.nodes.contains("ty.n2"));
    assert_eq!(
        *elem(&n, "brk1"),
        ElementKind::Breaker {
            a: "lv".into(),
            b: "0".into(),
            times: vec![0.1, 0.2],
            closed: true,
            izero: true,
            ron: 2e-3,
            roff: 1e6
        }
    );
    match elem(&n, "q1") {
        ElementKind::Igbt { ctrl, vt, .. } => {
            assert_eq!((ctrl.clone(), *vt), (Some(("g".into(), "0".into())), 0.5))
        }
        k => panic!("{k:?}"),
    }
    match elem(&n, "q2") {
        ElementKind::Igbt {
            ctrl,
            ron,
            rd,
            roff,
            ..
        } => assert_eq!((ctrl.clone(), *ron, *rd, *roff), (None, 1e-3, 1e-3, 1e6)),
        k => panic!("{k:?}"),
    }
    assert_eq!(
        *elem(&n, "vinv"),
        ElementKind::Vsource {
            pos: "g".into(),
            neg: "0".into(),
            wave: Wave::External(1.0)
        }
    );
    assert_eq!(
        *elem(&n, "iinj"),
        ElementKind::Isource {
            pos: "0".into(),
            neg: "s1".into(),
            wave: Wave::External(0.0)
        }
    );
    for p in ["vs.a", "vs.c", "t1.2", "t2.3", "tx.b.2", "tx.a", "brk1"] {
        assert!(n.check_probe(&ProbeWhat::I(p.into())).is_ok(), "{p}");
    }
    assert!(n.check_probe(&ProbeWhat::I("t1.3".into())).is_err());
}

#[test]
fn emt_errors() {
    let text = "t
.emt
.emt motor M1 a b
.emt vsrc3 VS a b c vll=1
.emt xfmr T1 a 0 b 0 v=1,2,3
.emt breaker B1 a 0 t=0.2,0.1
.emt breaker B2 a 0 t=0.1 open
.emt igbt Q1 a 0 gate=x
.emt xfmr3 TX a b c d e f conn=yg,z vll=1,2
.emt vsrc3 VS2 a b c 0
";
    let e = errs(text);
    let got: Vec<String> = e
        .iter()
        .map(|d| format!("{}:{} {}", d.span.line, d.span.col, d.message))
        .collect();
    let want_starts = [
        "2:1 `.emt` needs an element kind",
        "3:6 unknown `.emt` element kind `motor`",
        "4:12 `.emt vsrc3` needs 4 nodes, got 3",
        "5:22 `v=` of `t1` needs 2 value(s), got 3",
        "6:14 switching times of `b1` must be increasing",
        "7:27 unknown flag `open` (known: closed izero)",
        "8:18 unknown parameter `gate` of `.emt` element `q1`",
        "9:35 unknown connection `z` (y, yg or d)",
        "10:12 `.emt` element `vs2` needs `vll=`",
    ];
    assert_eq!(got.len(), want_starts.len(), "{got:#?}");
    for (g, w) in got.iter().zip(want_starts) {
        assert!(g.starts_with(w), "{g} !~ {w}");
    }
}

#[test]
fn emt_duplicate_names_clash_with_spice_elements() {
    let e = errs("t\nR1 a 0 1\n.emt breaker r1 a 0 t=1\n");
    assert!(e[0].message.contains("duplicate element name `r1`"));
    assert_eq!((e[0].span.line, e[0].span.col), (3, 14));
}

#[test]
fn zero_and_negative_values_are_errors() {
    let e = errs("t\nR1 a 0 0\nL1 a 0 -1m\nC1 a 0 {1/0}\n");
    assert_eq!(e.len(), 3, "{e:?}");
}

#[test]
fn never_panics_on_garbage() {
    // a few hostile inputs: no panic, errors or a result
    for text in [
        "",
        "\n",
        "t\n+",
        "t\n{",
        "t\n.param",
        "t\n.param a",
        "t\n.param a=",
        "t\nX",
        "t\n.subckt",
        "t\n.model",
        "t\nV1 a 0 PWL",
        "t\nS1 a b c d",
        "t\n.tran",
        "t\n.emt xfmr3 T a b c d e f conn=",
        "t\nR1 a b {",
        "t\nV1 a 0 SIN(0 1 50) SIN(0 1 50)",
        "t\n.include",
        "t\n.probe v(",
        "t\nR1 a b 1 tc=",
        "t\n.options =",
        "t\n.end",
        "\u{feff}t\nR1 a b 1\n",
        "t\nR1 a b 1e999",
    ] {
        let _ = load_str(Path::new("g.cir"), text, &mem(&[]));
    }
}

#[test]
fn lowering_maps_names_probes_and_controllers() {
    use emt_core::Probe;
    let text = "t
K1 L1 L2 0.9
L1 a 0 1m
L2 b 0 2m
R1 b 0 10
.emt vsrc3 VS a c d 0 vll=400
.emt xfmr T1 c 0 e 0 v=230,115 r=0.1,0.05 l=1m,0.5m
R2 e 0 5
.emt xfmr3 TX a c d f g h conn=d,y vll=400,400 l=1m,1m
R3 f 0 1
R4 g 0 1
R5 h 0 1
.emt igbt Q1 d k ctrl=a,0
R6 k 0 1
.emt vext VX m 0 init=2
R7 m 0 1
";
    let l = ok(text);
    let b = build(&l.netlist).unwrap_or_else(|e| panic!("{e}"));
    let c = &b.circuit;
    assert!(c.find_element("k1").is_some() && c.find_element("vs.b").is_some());
    let id = |n: &str| b.element(n).unwrap_or_else(|| panic!("{n}"));
    assert_eq!(
        b.probe(&ProbeWhat::I("vs.b".into())),
        Ok(Probe::Current(id("vs.b")))
    );
    assert_eq!(
        b.probe(&ProbeWhat::I("t1.2".into())),
        Ok(Probe::WindingCurrent(id("t1"), 1))
    );
    assert_eq!(
        b.probe(&ProbeWhat::I("t1".into())),
        Ok(Probe::Current(id("t1")))
    );
    assert_eq!(
        b.probe(&ProbeWhat::I("tx.b.2".into())),
        Ok(Probe::WindingCurrent(id("tx.b"), 1))
    );
    let (a, e) = (c.find_node("a").unwrap(), c.find_node("e").unwrap());
    assert_eq!(
        b.probe(&ProbeWhat::V("a".into(), Some("e".into()))),
        Ok(Probe::Voltage(a, e))
    );
    assert_eq!(
        b.probe(&ProbeWhat::V("tx.n2".into(), None)),
        Ok(Probe::Voltage(
            c.find_node("tx.n2").unwrap(),
            emt_core::NodeId::GROUND
        ))
    );
    assert!(b.probe(&ProbeWhat::I("nope".into())).is_err());
    assert!(b.control.is_needed());
    // the controller-driven pieces work in a run: the vext source holds its init value
    let mut sim =
        emt_core::Simulation::new(b.circuit.clone(), emt_core::SimOptions::new(1e-5)).unwrap();
    let pm = sim
        .add_probe(b.probe(&ProbeWhat::V("m".into(), None)).unwrap())
        .unwrap();
    let mut ctl = b.control.clone();
    let mut sink = emt_core::VecSink::new();
    sim.run(1e-3, &mut [&mut ctl], &mut sink).unwrap();
    assert!((sink.values[pm].last().unwrap() - 2.0).abs() < 1e-9);
}

#[test]
fn lowering_reports_core_rejections_at_the_element() {
    // a second winding without resistance or leakage is rejected by the core
    let l = ok("t\nV1 a 0 1\n.emt xfmr T1 a 0 b 0 v=1,2\nR1 b 0 1\n");
    match build(&l.netlist) {
        Err(NetlistError::Invalid { diagnostics }) => {
            assert_eq!(diagnostics.len(), 1);
            assert_eq!((diagnostics[0].span.line, diagnostics[0].span.col), (3, 11));
            assert!(
                diagnostics[0].message.contains("t1"),
                "{}",
                diagnostics[0].message
            );
        }
        other => panic!("{other:?}"),
    }
}

fn res(n: &Netlist, name: &str) -> f64 {
    match elem(n, name) {
        ElementKind::Resistor { ohm, .. } => *ohm,
        k => panic!("{name} is {k:?}"),
    }
}

#[test]
fn if_blocks_choose_one_branch_at_top_and_in_subcircuits() {
    // the same text as the ngspice check in docs/netlist.md (ngspice 39 picks the same branches)
    let text = "t\n.param kind=1 r2=5\n.subckt ld a params: k=0\n.if (k == 1)\nR1 a 0 1k\n.elseif (k == 2)\nR1 a 0 2k\n.else\nR1 a 0 3k\n.endif\n.ends ld\nV1 in 0 DC 1\n.if (kind == 1 && r2 > 2)\nR9 in mid 1k\n.else\nR9 in mid 9k\n.endif\nX1 mid ld params: k={kind+1}\nX2 mid ld\n.IF (kind != 1)\nR8 in 0 1\n.ENDIF\n.end\n";
    let l = ok(text);
    let n = &l.netlist;
    assert_eq!(res(n, "r9"), 1e3);
    assert_eq!(res(n, "x1.r1"), 2e3);
    assert_eq!(res(n, "x2.r1"), 3e3);
    assert!(!n.elements.iter().any(|e| e.name == "r8"));
    // nested blocks, instances and .emt lines inside branches
    let l = ok("t\n.param a=2 b=0\n.if (a >= 2)\n.if (b)\nR1 x 0 1\n.else\nR1 x 0 2\n.emt switch S1 x y closed\n.endif\n.endif\nV1 x 0 1\nR2 y 0 1\n.end\n");
    assert_eq!(res(&l.netlist, "r1"), 2.0);
    assert!(matches!(
        elem(&l.netlist, "s1"),
        ElementKind::Switch { closed: true, .. }
    ));
}

#[test]
fn if_block_errors_have_positions() {
    let e = errs("t\n.if (1)\nR1 a 0 1\n.end\n");
    assert!(
        e.iter()
            .any(|d| d.message.contains("without `.endif`") && d.span.line == 2),
        "{e:?}"
    );
    let e = errs("t\nR1 a 0 1\n.endif\n.else\n.end\n");
    assert!(
        e.iter()
            .any(|d| d.message.contains("`.endif` without `.if`") && d.span.line == 3),
        "{e:?}"
    );
    assert!(
        e.iter()
            .any(|d| d.message.contains("`.else` without `.if`") && d.span.line == 4),
        "{e:?}"
    );
    let e =
        errs("t\n.if (1)\n.param a=1\nR1 a 0 1\n.else\nR1 a 0 2\n.else\nR1 a 0 3\n.endif\n.end\n");
    assert!(
        e.iter()
            .any(|d| d.message.contains("`.param` inside `.if`") && d.span.line == 3),
        "{e:?}"
    );
    assert!(
        e.iter()
            .any(|d| d.message.contains("after `.else`") && d.span.line == 7),
        "{e:?}"
    );
    let e = errs(
        "t\n.if (zz == 1)\nR1 a 0 1\n.endif\n.if\nR2 a 0 1\n.endif\n.if (1 +)\n.endif\n.end\n",
    );
    assert!(
        e.iter()
            .any(|d| d.message.contains("undefined parameter `zz`")
                && d.span.line == 2
                && d.span.col == 6),
        "{e:?}"
    );
    assert!(
        e.iter()
            .any(|d| d.message.contains("needs a condition") && d.span.line == 5),
        "{e:?}"
    );
    assert!(
        e.iter()
            .any(|d| d.message.contains("in expression") && d.span.line == 8),
        "{e:?}"
    );
}

#[test]
fn top_level_parameter_overrides() {
    let text = "t\n.param rf=0.66 kind=0 g={2*rf}\nR1 a 0 {rf}\nR2 a 0 {g}\n.if (kind == 1)\nR3 a 0 5\n.endif\nX1 a sub\n.subckt sub p params: rf=7\nR4 p 0 {rf}\n.ends sub\nV1 a 0 1\n.end\n";
    let files = mem(&[]);
    let l = load_str_with_params(Path::new("t.cir"), text, &files, &[]).unwrap();
    assert_eq!(res(&l.netlist, "r1"), 0.66);
    assert!(!l.netlist.elements.iter().any(|e| e.name == "r3"));
    let l = load_str_with_params(
        Path::new("t.cir"),
        text,
        &files,
        &[("RF", 1.5), ("kind", 1.0)],
    )
    .unwrap();
    let n = &l.netlist;
    assert_eq!(res(n, "r1"), 1.5);
    assert_eq!(res(n, "r2"), 3.0); // a parameter defined from it follows
    assert_eq!(res(n, "r3"), 5.0); // and so does an .if condition
    assert_eq!(res(n, "x1.r4"), 7.0); // a subcircuit's own parameter of the same name is not touched
    match load_str_with_params(Path::new("net/t.cir"), text, &files, &[("rff", 1.0)]) {
        Err(NetlistError::Invalid { diagnostics }) => {
            let d = &diagnostics[0];
            assert_eq!(d.span.to_string(), "net/t.cir:1:1");
            assert!(
                d.message.contains("`rff=1`") && d.message.contains("g kind rf"),
                "{d}"
            );
        }
        other => panic!("{other:?}"),
    }
    assert!(load_str_with_params(Path::new("t.cir"), text, &files, &[("rf", f64::NAN)]).is_err());
}

#[test]
fn gate_switch_is_closed_by_the_netlist_controller_from_the_first_step() {
    let l = ok("t\nV1 a 0 10\n.emt switch S1 a b closed ron=1\nR1 b 0 9\n.emt switch S2 a c\nR2 c 0 1\n.tran 1u 5u uic\n.end\n");
    let b = build(&l.netlist).unwrap();
    assert!(b.control.is_needed());
    let s1 = b.find_element("S1").unwrap();
    let pb = b.find_node("B").unwrap();
    let pc = b.find_node("c").unwrap();
    let mut sim =
        emt_core::Simulation::new(b.circuit.clone(), emt_core::SimOptions::new(1e-6)).unwrap();
    sim.add_probe(emt_core::Probe::Voltage(pb, emt_core::NodeId::GROUND))
        .unwrap();
    sim.add_probe(emt_core::Probe::Voltage(pc, emt_core::NodeId::GROUND))
        .unwrap();
    sim.add_probe(emt_core::Probe::SwitchState(s1)).unwrap();
    let mut sink = emt_core::VecSink::default();
    let mut ctl = b.control.clone();
    let mut ctls: [&mut dyn emt_core::Controller; 1] = [&mut ctl];
    sim.run(5e-6, &mut ctls, &mut sink).unwrap();
    let n = sink.t.len();
    // the first step (the controller acts from the next one) and every later one: S1 closed
    assert_eq!(sink.values[2][n - 1], 1.0);
    assert!(
        (sink.values[0][n - 1] - 9.0).abs() < 1e-6,
        "{:?}",
        sink.values[0]
    ); // 10 V * 9 / (1 + 9)
    assert!(sink.values[1][n - 1].abs() < 1e-4, "{:?}", sink.values[1]); // S2 stays open (1 MOhm vs 1 ohm)
    let e = errs("t\n.emt switch S1 a b t=1\n.emt switch S2 a b closed ron=0\n.end\n");
    assert!(
        e.iter()
            .any(|d| d.message.contains("unknown parameter `t`")),
        "{e:?}"
    );
    assert!(e.iter().any(|d| d.span.line == 3), "{e:?}");
}
