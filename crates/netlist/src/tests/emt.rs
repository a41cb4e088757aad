//! `.emt` elements and their errors.

use super::*;
use emt_core::Waveform;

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
        ElementKind::Xfmr {
            windings, rm, lm, ..
        } => {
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
        ElementKind::Xfmr3 { sides, rm, lm, .. } => {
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
            wave: Waveform::External,
            init: Some(1.0),
        }
    );
    assert_eq!(
        *elem(&n, "iinj"),
        ElementKind::Isource {
            pos: "0".into(),
            neg: "s1".into(),
            wave: Waveform::External,
            init: Some(0.0),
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
