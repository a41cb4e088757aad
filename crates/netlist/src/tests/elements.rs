//! Element lines: values, nodes, `.tran`, source waveforms, switch and diode models, couplings.

use super::*;
use emt_core::Waveform;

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
            wave: Waveform::Dc(5.0),
            init: None,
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
            wave: Waveform::Dc(1e-3),
            init: None,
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
fn tran_without_uic_starts_from_the_operating_point() {
    // emt now starts such a run from the DC operating point, as ngspice: no warning any more
    let l = ok("t\nR1 a 0 1\n.tran 5u 1m\n");
    assert!(!l.diagnostics.iter().any(|d| d.message.contains("UIC")));
    assert!(!l.netlist.tran.as_ref().unwrap().uic);
    let n = &l.netlist;
    assert_eq!(crate::setup::Init::Auto.resolve(n), crate::setup::Init::Op);
    let u = ok("t\nR1 a 0 1\n.tran 5u 1m uic\n").netlist;
    assert_eq!(
        crate::setup::Init::Auto.resolve(&u),
        crate::setup::Init::Rest
    );
    assert_eq!(
        crate::setup::Init::Steady.resolve(n),
        crate::setup::Init::Steady
    );
}

#[test]
fn waveforms_with_spice_defaults() {
    let n = ok("t\nV1 a 0 SIN(0 325 50 0 0 -120)\nV2 b 0 sin(1 2)\nV3 c 0 PULSE(0 5 1m)\nV4 d 0 PWL(0 0 1m 1 2m -1) r=0\nV5 e 0 DC 0 SIN(0 1 60)\nR1 a b 1\nR2 c d 1\nR3 e 0 1\n.tran 1u 0.1 uic\n").netlist;
    assert_eq!(
        *elem(&n, "v1"),
        ElementKind::Vsource {
            pos: "a".into(),
            neg: "0".into(),
            wave: Waveform::Sin {
                vo: 0.0,
                va: 325.0,
                freq: 50.0,
                td: 0.0,
                theta: 0.0,
                phase_deg: -120.0
            },
            init: None,
        }
    );
    match elem(&n, "v2") {
        ElementKind::Vsource {
            wave: Waveform::Sin { freq, .. },
            ..
        } => assert!(close(*freq, 10.0)),
        k => panic!("{k:?}"),
    }
    match elem(&n, "v3") {
        ElementKind::Vsource {
            wave:
                Waveform::Pulse {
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
    // written as 0, the rise, fall, width and period take SPICE's defaults too (ngspice's
    // `vsrcload.c`: `TR != 0 ? TR : TSTEP`), each said in a warning; a zero delay stays 0
    let l = ok("t\nV1 a 0 pulse(0 10 0 0 0 10 0)\nR1 a 0 1\n.tran 10m 10\n");
    match elem(&l.netlist, "v1") {
        ElementKind::Vsource {
            wave:
                Waveform::Pulse {
                    td,
                    tr,
                    tf,
                    pw,
                    per,
                    ..
                },
            ..
        } => assert_eq!((*td, *tr, *tf, *pw, *per), (0.0, 0.01, 0.01, 10.0, 10.0)),
        k => panic!("{k:?}"),
    }
    let said: Vec<&str> = l.diagnostics.iter().map(|d| d.message.as_str()).collect();
    assert_eq!(said.len(), 3, "{said:?}");
    assert!(said[0].contains("rise time 0 is 1e-2 s"), "{said:?}");
    assert!(said[2].contains("period 0 is 1e1 s"), "{said:?}");
    assert_eq!(
        *elem(&n, "v4"),
        ElementKind::Vsource {
            pos: "d".into(),
            neg: "0".into(),
            wave: Waveform::Pwl {
                points: vec![(0.0, 0.0), (1e-3, 1.0), (2e-3, -1.0)],
                repeat_from: Some(0.0)
            },
            init: None,
        }
    );
    match elem(&n, "v5") {
        ElementKind::Vsource {
            wave: Waveform::Sin { freq, .. },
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
    // without emt's vf= / roff=: SPICE's law (ngspice's defaults for what is not given)
    assert_eq!(
        *elem(&n, "d2"),
        ElementKind::SpiceDiode {
            anode: "b".into(),
            cathode: "0".into(),
            d: emt_core::SpiceDiode {
                is: 1e-12,
                n: 1.0,
                rs: 0.0,
                bv: None,
                ibv: 1e-3,
                nbv: 1.0,
                ..Default::default()
            }
        }
    );
}

#[test]
fn ltspice_ideal_diode_parameters_select_the_two_state_diode() {
    // LTspice's piecewise-linear diode: Ron, Roff, Vfwd (ngspice 39 ignores all three, each with
    // "unrecognized parameter"); Vrev has no counterpart and is a warning, as is Is beside vf
    let l = ok(
        "t\n.model dor D(Ron=50m Roff=1G Vfwd=10m Vrev=20)\n.model dv D(vf=0.7 is=1e-9)\n\
                D1 a 0 dor\nD2 a 0 dv\nV1 a 0 1\n.tran 1u 1m uic\n",
    );
    assert_eq!(
        *elem(&l.netlist, "d1"),
        ElementKind::Diode {
            anode: "a".into(),
            cathode: "0".into(),
            ron: 50e-3,
            roff: 1e9,
            vf: 10e-3
        }
    );
    let w: Vec<String> = (l.diagnostics.iter())
        .filter(|d| d.severity == Severity::Warning)
        .map(|d| format!("{}:{} {}", d.span.line, d.span.col, d.message))
        .collect();
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(
        w[0].starts_with("2:39 model `dor`: `vrev` ignored"),
        "{w:?}"
    );
    assert!(w[1].starts_with("3:20 model `dv`: `is` ignored"), "{w:?}");
}

#[test]
fn an_am_source_without_a_carrier_names_the_older_order() {
    // SpiceSharp's `AM(1 2 100 20k 0)` (VA VO MF FC TD) is a constant in ngspice 43 and later
    let l = ok("t\nV1 a 0 AM(1 2 100 20k 0 0 0)\nR1 a 0 1\n.tran 1u 1m\n");
    let w: Vec<&str> = l.diagnostics.iter().map(|d| d.message.as_str()).collect();
    assert!(
        w.iter().any(
            |m| m.contains("carrier frequency FC (its fifth value) is 0")
                && m.contains("AM(0 2 1 100 20000 0)")
        ),
        "{w:?}"
    );
    let l = ok("t\nV1 a 0 AM(0 2 1 100 20k 0)\nR1 a 0 1\n.tran 1u 1m\n");
    assert!(l.diagnostics.is_empty(), "{:?}", l.diagnostics);
}

#[test]
fn m_and_scale_of_r_l_c_as_ngspice() {
    // ngspice 39: R m / (R scale) as a conductance (`restemp.c`), L scale / m, C scale m
    let n = ok("t\nV1 a 0 1\nR1 a 0 10k m=2\nR2 a 0 10 scale=1k\nL1 a b 1m m=4\nC1 b 0 1u m=3 scale=2\n.tran 1u 1m uic\n").netlist;
    assert_eq!(res(&n, "r1"), 5e3);
    assert_eq!(res(&n, "r2"), 1e4);
    match elem(&n, "l1") {
        ElementKind::Inductor { henry, .. } => assert_eq!(*henry, 0.25e-3),
        k => panic!("{k:?}"),
    }
    match elem(&n, "c1") {
        ElementKind::Capacitor { farad, .. } => assert_eq!(*farad, 6e-6),
        k => panic!("{k:?}"),
    }
    let e = errs("t\nV1 a 0 1\nR1 a 0 10k m=0\n.tran 1u 1m uic\n");
    assert!(e[0].message.contains("`m=` must be positive"), "{e:?}");
}

#[test]
fn semiconductor_resistor_as_ngspice() {
    let ohm = |l: &Loaded, name: &str| match elem(&l.netlist, name) {
        ElementKind::Resistor { ohm, .. } => *ohm,
        k => panic!("{k:?}"),
    };
    // ngspice's ressetup.c/restemp.c: (L - 2 SHORT) / (W - 2 NARROW) RSH, L and W from the
    // instance or the model's L/DEFW (10 um), TC1/TC2 of the model at its TNOM unless the
    // instance gives them; a value given wins over the geometry
    let l = ok(
        "t\nV1 a 0 1\nR1 a 0 rm L=11u W=2u\nR2 a 0 rm\nR3 a 0 500 rm l=20u\n\
                R4 a 0 rm tc1=0\nR5 a 0 rq w=4u\nR6 a 0 rr\n\
                .model rm R RSH=1000 NARROW=0.5u short=1u tc1=0.01 tnom=20\n\
                .model rq r(rsh=100 dw=1u dlr=2u defw=3u l=30u)\n.model rr R(r=47 tce=2)\n\
                .tran 1u 1m\n",
    );
    assert!(close(ohm(&l, "r1"), 9000.0 * 1.07), "{}", ohm(&l, "r1"));
    assert!(close(ohm(&l, "r2"), 8e-6 / 9e-6 * 1000.0 * 1.07));
    assert!(close(ohm(&l, "r3"), 500.0 * 1.07));
    // the instance's TC1 = 0 overrides the model's: no temperature factor
    assert!(close(ohm(&l, "r4"), 8e-6 / 9e-6 * 1000.0));
    assert!(close(ohm(&l, "r5"), (30e-6 - 4e-6) / (4e-6 - 2e-6) * 100.0));
    // no geometry (RSH 0): the model's R=, here with the exponential TCE at TEMP = TNOM: 1
    assert!(close(ohm(&l, "r6"), 47.0));
    // `ngspice_res_array.cir`: W = 2 NARROW is an infinite resistance, open in ngspice: left out
    let l = ok("t\nV1 a 0 1\nR3 a 0 rmodel1 L=11u W=2u\nR4 a 0 1k\n\
                .model rmodel1 R RSH=1000 NARROW=1u\n.tran 1u 1m uic\n");
    assert!(l.netlist.elements.iter().all(|e| e.name != "r3"));
    let w = located(&l.diagnostics);
    assert!(
        w.iter()
            .any(|m| m.starts_with("3:8 ") && m.contains("infinite")),
        "{w:?}"
    );
    // no model and no geometry: ngspice's 1 mOhm, with a warning; the TCE law at another TEMP
    let l = ok("t\nV1 a 0 1\nR1 a 0 rz\nR2 a 0 5 rz tce=1\n.model rz R()\n.temp 37\n.tran 1u 1m\n");
    assert_eq!(ohm(&l, "r1"), 1e-3);
    assert!(close(ohm(&l, "r2"), 5.0 * 1.01_f64.powf(10.0)));
    assert!(located(&l.diagnostics)
        .iter()
        .any(|m| m.contains("set to 1 mOhm")));
    // a name that is no model: named, with the braces a parameter needs
    let e = errs("t\nV1 a 0 1\nR3 a 0 rval\n.param rval=1k\n.tran 1u 1m uic\n");
    assert_eq!((e[0].span.line, e[0].span.col), (3, 8), "{e:?}");
    assert!(
        e[0].message
            .contains("neither a value nor a resistor model"),
        "{e:?}"
    );
    assert!(e[0].message.contains("{rval}"), "{e:?}");
    // a model of another type
    let e = errs("t\nV1 a 0 1\nR3 a 0 dd\n.model dd D\n.tran 1u 1m uic\n");
    assert!(e[0].message.contains("is not a R model"), "{e:?}");
    // geometry without a model, noise parameters, and dtemp= beside temp=: warnings
    let l = ok(
        "t\nV1 a 0 1\nR1 a 0 1k l=2u\nR2 a 0 1k tc1=0.01 temp=37 dtemp=5\n\
                R3 a 0 rk\n.model rk R(rsh=1 kf=1e-25)\n.tran 1u 1m\n",
    );
    let w = located(&l.diagnostics);
    assert!(
        w.iter()
            .any(|m| m.starts_with("3:13 ") && m.contains("`l=`/`w=`")),
        "{w:?}"
    );
    assert!(w.iter().any(|m| m.contains("`dtemp=` ignored")), "{w:?}");
    assert!(w.iter().any(|m| m.contains("`kf` ignored")), "{w:?}");
    assert!(close(ohm(&l, "r2"), 1100.0));
}

#[test]
fn model_errors() {
    let e = errs("t\n.model sw1 SW(Ron=1)\n.model d1 D(rs=1)\n.model q1 NPN(bf=100)\nS1 a 0 c 0 d1\nD1 a 0 nomodel\nD2 a 0 sw1\n.model sw1 sw(ron=2)\n");
    let msgs = located(&e);
    assert!(
        msgs.contains(
            &"4:11 model type `NPN` (a BJT model) is not supported (SW, VSWITCH, CSW, D, R, C, L and LTRA are)"
                .to_string()
        ),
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
    // a model defined again is ngspice's first definition, with a warning (not an error)
    assert!(!msgs.iter().any(|m| m.starts_with("8:8 ")), "{msgs:?}");
}

#[test]
fn a_model_defined_again_keeps_the_first_and_model_values_need_no_equals() {
    // ngspice 39 (checked on a deck): the first `.model dd` is used; `RON 0.001` without `=` is
    // `RON=0.001` (SPICE's model cards allow both)
    let l = ok("t\nV1 a 0 1\nD1 a 0 dd\n.model dd D(is=1e-14)\n.model dd D(is=1e-9)\n\
                S1 a c a 0 sw1\nR2 c 0 1\n.model sw1 SW( RON 0.001 roff 1meg vt 0.5)\n.tran 1u 2u\n");
    match elem(&l.netlist, "d1") {
        ElementKind::SpiceDiode { d, .. } => assert_eq!(d.is, 1e-14),
        k => panic!("{k:?}"),
    }
    let w = located(&l.diagnostics);
    assert!(
        w.iter()
            .any(|m| m.starts_with("5:8 model `dd` defined again")),
        "{w:?}"
    );
    match elem(&l.netlist, "s1") {
        ElementKind::VSwitch { ron, roff, vt, .. } => {
            assert_eq!((*ron, *roff, *vt), (0.001, 1e6, 0.5))
        }
        k => panic!("{k:?}"),
    }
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
fn zero_and_negative_values_are_errors() {
    let e = errs("t\nR1 a 0 0\nL1 a 0 -1m\nC1 a 0 {1/0}\n");
    assert_eq!(e.len(), 3, "{e:?}");
}

#[test]
fn controlled_sources() {
    let l = ok("t
V1 a 0 1
E1 b 0 a 0 {2*5}
G1 c 0 (a, 0) 1m
F1 d 0 VAM 3
H1 e 0 VAM 50
VAM a x 0
R1 x 0 1
R2 b 0 1
R3 c 0 1
R4 d 0 1
R5 e 0 1
");
    match elem(&l.netlist, "e1") {
        ElementKind::Controlled {
            kind,
            ctrl_nodes,
            gain,
            ..
        } => {
            assert_eq!(*kind, 'e');
            assert_eq!(ctrl_nodes.as_ref().unwrap().0, "a");
            assert!(close(*gain, 10.0));
        }
        k => panic!("{k:?}"),
    }
    match elem(&l.netlist, "f1") {
        ElementKind::Controlled { ctrl_source, .. } => {
            assert_eq!(ctrl_source.as_deref(), Some("vam"))
        }
        k => panic!("{k:?}"),
    }
    assert!(build(&l.netlist).is_ok());
    let e = errs(
        "t
V1 a 0 1
E1 b 0 POLY(1) a 0 0 2
F1 c 0 VNONE 2
H1 d 0 R1 2
G1 e 0 a 0
R1 a 0 1
",
    );
    let msgs = located(&e);
    let has = |s: &str| msgs.iter().any(|m| m.contains(s));
    assert!(
        has("3:8 the `POLY` form of `E1` is not supported"),
        "{msgs:?}"
    );
    // `VALUE=` is a B source (ngspice's reading); a second key is an error
    let l =
        ok("t\nV1 a 0 1\nE1 b 0 VALUE={v(a)*2}\nG1 0 c value = 'v(a) * 1m'\nR1 b 0 1\nR2 c 0 1\n");
    assert!(matches!(
        elem(&l.netlist, "e1"),
        ElementKind::Behav { voltage: true, .. }
    ));
    assert!(matches!(
        elem(&l.netlist, "g1"),
        ElementKind::Behav { voltage: false, .. }
    ));
    let e = errs("t\nV1 a 0 1\nE1 b 0 VALUE={v(a)} tc1=1\nR1 b 0 1\n");
    assert!(
        located(&e)
            .iter()
            .any(|m| m.starts_with("3:21 unexpected `tc1=` in the `VALUE` form of `E1`")),
        "{e:?}"
    );
    assert!(has("6:1 `G1` needs a gain"), "{msgs:?}");
    // the lowering's errors: an unknown or wrong controlling element
    let l = ok("t
V1 a 0 1
F1 c 0 VNONE 2
H1 d 0 R1 2
R1 a 0 1
R2 c 0 1
R3 d 0 1
");
    let err = build(&l.netlist).expect_err("refused").to_string();
    assert!(
        err.contains("3:1") && err.contains("`vnone` does not exist"),
        "{err}"
    );
    assert!(
        err.contains("4:1") && err.contains("not an independent voltage source"),
        "{err}"
    );
}

#[test]
fn spice_spellings_ic_and_vswitch() {
    let l = ok("t
V1 a 0 sine(0 1 50)
V2 b 0 AC 1
R1 a b 1k
C1 a 0 1u
C2 a b 1u IC=3
C3 b c 1u
R2 c 0 1
.model vs1 VSWITCH(von=2 voff=1 ron=0.1)
S1 a c b 0 vs1
.ic v(a)=5 v(b)=2
.tran 1u 1m uic
");
    assert!(matches!(
        elem(&l.netlist, "v1"),
        ElementKind::Vsource {
            wave: emt_core::Waveform::Sin { .. },
            ..
        }
    ));
    assert!(matches!(
        elem(&l.netlist, "v2"),
        ElementKind::Vsource {
            wave: emt_core::Waveform::Dc(v),
            ..
        } if *v == 0.0
    ));
    let ic = |n: &str| match elem(&l.netlist, n) {
        ElementKind::Capacitor { ic, .. } => *ic,
        k => panic!("{k:?}"),
    };
    // .ic: C1 a-0 = 5, C2 keeps its own IC=3, C3 b-c = 2 - 0
    assert_eq!(
        (ic("c1"), ic("c2"), ic("c3")),
        (Some(5.0), Some(3.0), Some(2.0))
    );
    match elem(&l.netlist, "s1") {
        ElementKind::VSwitch {
            vt, vh, ron, roff, ..
        } => {
            assert_eq!((*vt, *vh, *ron, *roff), (1.5, 0.0, 0.1, 1e6));
        }
        k => panic!("{k:?}"),
    }
    assert!(l
        .diagnostics
        .iter()
        .any(|d| d.message.contains("ideal switch at 1.5 V")));
    let e = errs(
        "t
V1 a 0 1
R1 a 0 1
.ic v(nowhere)=1 v(a)
.model vs2 VSWITCH(von=0 voff=1)
S1 a 0 a 0 vs2
",
    );
    let msgs = located(&e);
    let has = |s: &str| msgs.iter().any(|m| m.contains(s));
    assert!(has("4:18 expected `v(node)=value` in `.ic`"), "{msgs:?}");
    assert!(has("4:7 unknown node `nowhere` in `.ic`"), "{msgs:?}");
    assert!(has("VSWITCH `vs2`: VON = 0 not above VOFF = 1"), "{msgs:?}");
}

#[test]
fn own_probes_can_be_skipped() {
    let text = "t\nV1 a 0 1\nR1 a 0 1\n.print tran v(nowhere) i(r1)\n";
    assert!(load_str(Path::new("t.cir"), text, &mem(&[])).is_err());
    let opts = crate::LoadOptions {
        own_probes: false,
        ..Default::default()
    };
    let l = crate::load_str_with(Path::new("t.cir"), text, &mem(&[]), &opts).expect("loads");
    assert!(l.netlist.probes.is_empty());
}

#[test]
fn a_coarse_tstep_without_tmax_gets_a_step_from_the_network() {
    // the L-C resonance (1.59 kHz, period 628 us) needs 628 us / 200 = 3.14 us: 50 us / 16
    let n = ok("t\nV1 in 0 SIN(0 1 1k)\nR1 in a 10\nL1 a b 10m\nC1 b 0 1u\n.tran 50u 10m uic\n")
        .netlist;
    let t = n.tran.clone().unwrap();
    let c = crate::choose_step(&n, &t);
    assert_eq!((c.every, c.dt), (16, 50e-6 / 16.0));
    assert!(c.reason.contains("resonance of l1 and c1"), "{}", c.reason);
    // the source alone (1 kHz: 5 us) on a resistor: 50 us / 10
    let n = ok("t\nV1 in 0 SIN(0 1 1k)\nR1 in 0 10\n.tran 50u 10m uic\n").netlist;
    let c = crate::choose_step(&n, n.tran.as_ref().unwrap());
    assert_eq!(c.every, 10);
    assert!(c.reason.contains("source v1"), "{}", c.reason);
    // a TSTEP already fine enough is the step
    let n = ok("t\nV1 in 0 SIN(0 1 50)\nR1 in a 1k\nC1 a 0 1u\n.tran 1u 10m uic\n").netlist;
    let c = crate::choose_step(&n, n.tran.as_ref().unwrap());
    assert_eq!((c.every, c.dt), (1, 1e-6));
    // the sources lowered to behavioural ones: EXP's shorter time constant (3 us: 0.15 us, so
    // 10 us / 67), AM's FC + FM (107.3 kHz: 46.6 ns, 10 us / 215), SFFM's FC + MDI FM (10 kHz +
    // 5 x 1.13 kHz: 319 ns, 10 us / 32)
    let step = |src: &str| {
        let n = ok(&format!("t\nV1 in 0 {src}\nR1 in 0 10\n.tran 10u 1m uic\n")).netlist;
        crate::choose_step(&n, n.tran.as_ref().unwrap())
    };
    let c = step("EXP(0 1 10u 5u 100u 3u)");
    assert_eq!(c.every, 67);
    assert!(c.reason.contains("EXP time constant of v1"), "{}", c.reason);
    let c = step("AM(0 1 1 10k 97.3k)");
    assert_eq!(c.every, 215);
    assert!(c.reason.contains("modulated source v1"), "{}", c.reason);
    assert_eq!(step("SFFM(0 1 10k 5 1.13k)").every, 32);
    // a time constant (1 ns) that would need more than 1000 steps per row: the step is limited,
    // and the note, said as a warning, gives the step the network asks for
    let n = ok("t\nV1 in 0 SIN(0 1 1k)\nR1 in a 1\nC1 a 0 1n\n.tran 10u 1m\n").netlist;
    let t = crate::setup::times(&n, None, None, crate::setup::DEFAULT_MAX_STEPS).unwrap();
    assert_eq!(t.every, 1000);
    assert!(t.coarse);
    let note = t.note.unwrap();
    assert!(
        note.contains("limited to 1000 steps per row: it needs 5.000e-11 s"),
        "{note}"
    );
    let n = ok("t\nV1 in 0 SIN(0 1 1k)\nR1 in a 1\nC1 a 0 1u\n.tran 10u 1m\n").netlist;
    let t = crate::setup::times(&n, None, None, crate::setup::DEFAULT_MAX_STEPS).unwrap();
    assert!(!t.coarse && !t.note.unwrap().contains("limited"));
    assert!(t.alias.is_none());
}

#[test]
fn a_spice_diode_s_junction_capacitance_rings_with_an_inductor() {
    // a buck converter's freewheeling diode (CJO 1 pF) and its 10 mH choke ring at 1.59 MHz in
    // discontinuous conduction (period 628 ns: 3.14 ns, 100 ns / 32); without CJO, or with
    // emt's two-state diode, the step is TSTEP
    let deck = |model: &str| {
        let n = ok(&format!(
            "t\nV1 a 0 PULSE(0 12 0 1u 1u 40u 100u)\nD1 0 b dm\nR0 a b 1\nL1 b c 10m\nC1 c 0 100u\nR1 c 0 100\n.model dm D({model})\n.tran 0.1u 1m\n"
        ))
        .netlist;
        crate::choose_step(&n, n.tran.as_ref().unwrap())
    };
    let c = deck("IS=1e-15 CJO=1p");
    assert_eq!((c.every, c.dt), (32, 0.1e-6 / 32.0));
    assert!(
        c.reason
            .contains("resonance of l1 and the junction capacitance of d1"),
        "{}",
        c.reason
    );
    assert_eq!(deck("IS=1e-15").every, 1);
    assert_eq!(deck("vf=0.7 CJO=1p").every, 1);
}

#[test]
fn rows_that_alias_a_periodic_source_are_warned_about() {
    // eSim's half-wave rectifier: `.tran 10e-03 100e-03` with a 50 Hz sine, a row at every zero
    // crossing: 2 rows per period, said with the source; TMAX given (a row at every step) is fine
    let at = |tran: &str| {
        let n = ok(&format!(
            "t\nV1 in 0 sine(0 20 50 0 0)\nR1 in 0 1k\n{tran}\n"
        ))
        .netlist;
        crate::setup::times(&n, None, None, crate::setup::DEFAULT_MAX_STEPS).unwrap()
    };
    let a = at(".tran 10e-03 100e-03 0e-03").alias.expect("warned");
    assert!(
        a.contains("2.000 rows per period of the SIN source v1 (5.0000e1 Hz)"),
        "{a}"
    );
    assert!(a.contains("--every-step"), "{a}");
    assert!(at(".tran 1m 100m").alias.is_none());
    assert!(at(".tran 10m 100m 0 10m").alias.is_none());
    // a PULSE train of period TSTEP
    let n = ok("t\nV1 in 0 PULSE(0 1 0 1u 1u 4u 10u)\nR1 in 0 1k\n.tran 10u 1m\n").netlist;
    let t = crate::setup::times(&n, None, None, crate::setup::DEFAULT_MAX_STEPS).unwrap();
    assert!(t.alias.unwrap().contains("the PULSE train of v1"));
}

#[test]
fn resistor_temperature_coefficients_follow_temp() {
    let ohm = |l: &Loaded, name: &str| match elem(&l.netlist, name) {
        ElementKind::Resistor { ohm, .. } => *ohm,
        k => panic!("{k:?}"),
    };
    // ngspice's restemp.c: R (1 + TC1 dT + TC2 dT^2), dT = T - TNOM; T = temp= or TEMP, + dtemp=
    let l = ok(
        "t\nV1 a 0 1\nR1 a 0 1k tc1=0.03125\nR2 a 0 1k tc=0.01,1e-4\n\
                R3 a 0 1k tc1=0.01 temp=37\nR4 a 0 1k tc1=0.01 dtemp=-10\nR5 a 0 1k\n\
                .temp 91\n.tran 1u 1m\n",
    );
    assert!(close(ohm(&l, "r1"), 1000.0 * (1.0 + 0.03125 * 64.0)));
    assert!(close(
        ohm(&l, "r2"),
        1000.0 * (1.0 + 0.01 * 64.0 + 1e-4 * 64.0 * 64.0)
    ));
    assert!(close(ohm(&l, "r3"), 1000.0 * (1.0 + 0.01 * 10.0)));
    assert!(close(ohm(&l, "r4"), 1000.0 * (1.0 + 0.01 * 54.0)));
    assert_eq!(ohm(&l, "r5"), 1000.0);
    assert!(l.diagnostics.iter().any(|d| d.severity == Severity::Warning
        && d.span.line == 8
        && d.message.contains("TEMP = 91 C (TNOM 27 C)")));
    // `.options temp= tnom=`; at TEMP = TNOM no warning and no change
    let l = ok("t\nV1 a 0 1\nR1 a 0 1k tc1=0.01\n.options tnom=50 temp=60\n.tran 1u 1m\n");
    assert!(close(ohm(&l, "r1"), 1100.0));
    let l = ok("t\nV1 a 0 1\nR1 a 0 1k tc1=0.01\n.options temp=27\n.tran 1u 1m\n");
    assert_eq!(ohm(&l, "r1"), 1000.0);
    assert!(!l.diagnostics.iter().any(|d| d.message.contains("TEMP =")));
    // several temperatures: the first, with a warning
    let l = ok("t\nV1 a 0 1\nR1 a 0 1k tc1=0.01\n.temp 37 50\n.tran 1u 1m\n");
    assert!(close(ohm(&l, "r1"), 1100.0));
    assert!(l
        .diagnostics
        .iter()
        .any(|d| d.message.contains("lists 2 temperatures")));
    // a factor that is not positive is an error at the value
    let e = errs("t\nV1 a 0 1\nR1 a 0 1k tc1=-0.1\n.temp 47\n.tran 1u 1m\n");
    assert!(e.iter().any(|d| d.span.line == 3
        && d.message.contains("`r1` at 47 C")
        && d.message.contains("not a positive factor")));
    let e = errs("t\nV1 a 0 1\nR1 a 0 1k\n.temp -300\n.tran 1u 1m\n");
    assert!(e.iter().any(|d| d.message.contains("below absolute zero")));
}

#[test]
fn diode_instance_parameters_and_temperature() {
    let d = |l: &Loaded, name: &str| match elem(&l.netlist, name) {
        ElementKind::SpiceDiode { d, .. } => *d,
        k => panic!("{k:?}"),
    };
    let model = ".model dm D(IS=1e-14 RS=1.2 CJO=2p BV=50 IBV=1m TT=1n)\n";
    // the unlabelled area and m=: IS, CJO times area m, RS over it, IBV times m (ngspice 39)
    let l = ok(&format!(
        "t\nV1 a 0 1\nD1 a 0 dm 2 m=3\nD2 a 0 dm area=2\n{model}.tran 1u 1m\n"
    ));
    let d1 = d(&l, "d1");
    assert!(close(d1.is, 6e-14) && close(d1.cjo, 12e-12) && close(d1.rs, 0.2));
    assert!(
        close(d1.ibv, 3e-3) && close(d(&l, "d2").ibv, 1e-3),
        "{d1:?}"
    );
    assert_eq!(d1.vt, emt_core::VT_27C);
    // temp= is the instance's temperature; dtemp= adds to TEMP, and is not used with temp=
    let l = ok(&format!(
        "t\nV1 a 0 1\nD1 a 0 dm temp=85\nD2 a 0 dm dtemp=58\nD3 a 0 dm temp=85 dtemp=5\n\
         D4 a 0 dm w=1 off\n{model}.tran 1u 1m\n"
    ));
    let d1 = d(&l, "d1");
    assert_eq!(d1, d(&l, "d2"));
    assert_eq!(d1, d(&l, "d3"));
    assert!(close(d1.vt, emt_core::K_OVER_Q * 358.15));
    // IS(T) = IS exp((T/TNOM - 1) EG / (N vt) + XTI / N ln(T/TNOM)), EG 1.11, XTI 3
    let r = 358.15 / 300.15;
    let want = 1e-14 * ((r - 1.0) * 1.11 / d1.vt + 3.0 * f64::ln(r)).exp();
    assert!(close(d1.is, want), "{} {want}", d1.is);
    let warned = |line: u32, what: &str| {
        l.diagnostics.iter().any(|g| {
            g.severity == Severity::Warning && g.span.line == line && g.message.contains(what)
        })
    };
    assert!(warned(5, "`dtemp=5` ignored"));
    assert!(warned(6, "`w` ignored") && warned(6, "`off` ignored"));
    // a model measured at TNOM = TEMP: its parameters as given, kT/q at that temperature
    let l = ok("t\nV1 a 0 1\nD1 a 0 dm\n.model dm D(IS=1e-14 VJ=0.8 CJO=1p TNOM=60)\n.temp 60\n.tran 1u 1m\n");
    let d1 = d(&l, "d1");
    assert!(d1.is == 1e-14 && d1.vj == 0.8 && d1.cjo == 1e-12, "{d1:?}");
    assert!(close(d1.vt, emt_core::K_OVER_Q * 333.15));
    // TLEVC 2 (not in ngspice 39), a BV driven through 0 by TCV, a temperature below 0 K
    let e = errs("t\nV1 a 0 1\nD1 a 0 dm\n.model dm D(tlevc=2)\n.tran 1u 1m\n");
    assert!(e
        .iter()
        .any(|g| g.message.contains("`tlevc` must be 0 or 1")));
    let e = errs("t\nV1 a 0 1\nD1 a 0 dm\n.model dm D(BV=5 TCV=0.1)\n.temp 100\n.tran 1u 1m\n");
    assert!(e.iter().any(|g| g.message.contains("BV(T)")), "{e:?}");
    let e = errs("t\nV1 a 0 1\nD1 a 0 dm dtemp=-400\n.model dm D\n.tran 1u 1m\n");
    assert!(e
        .iter()
        .any(|g| g.span.line == 3 && g.message.contains("below absolute zero")));
}

#[test]
fn a_capacitance_of_the_circuit_is_a_behavioural_current_and_an_inductance_an_error() {
    // ngspice's nonlinear capacitor: C(v) dv/dt, a B source; its ic= has no state to set
    let l = ok("t\nV1 a 0 1\nR1 a b 1k\nC1 b 0 c='1u*(1+v(b))' ic=2 m=3\n.tran 1u 2u\n");
    assert!(
        matches!(
            elem(&l.netlist, "c1"),
            ElementKind::Behav { voltage: false, .. }
        ),
        "{:?}",
        elem(&l.netlist, "c1")
    );
    let w = located(&l.diagnostics);
    assert!(
        w.iter()
            .any(|m| m.starts_with("4:27 `ic=` of `c1` ignored")),
        "{w:?}"
    );
    // a value in parentheses is one value
    let l = ok("t\nV1 a 0 1\nR1 a b r=(1k)\nC1 b 0 c = (2u) ic=1\n.tran 1u 2u\n");
    match elem(&l.netlist, "c1") {
        ElementKind::Capacitor { farad, .. } => assert_eq!(*farad, 2e-6),
        k => panic!("{k:?}"),
    }
    // unquoted over several tokens: ngspice reads something else (a capacitor of about 1 F)
    let e = located(&errs(
        "t\nV1 a 0 1\nR1 a b 1k\nC1 b 0 c = (v(b) < 2) ? 1u : 2u\n.tran 1u 2u\n",
    ));
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(
        e[0].starts_with("4:12 `c=` is followed by an expression without quotes"),
        "{e:?}"
    );
    let e = located(&errs(
        "t\nV1 a 0 1\nR1 a b 1k\nL1 b 0 l='1m*(1+i(v1))'\n.tran 1u 2u\n",
    ));
    assert!(
        e.iter()
            .any(|m| m.contains("`l1`: an inductance that is an expression")),
        "{e:?}"
    );
}
