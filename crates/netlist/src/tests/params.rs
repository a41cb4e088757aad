//! Parameters and expressions, top-level overrides and `.if` blocks.

use super::*;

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
fn user_functions_in_params_values_and_b_sources() {
    let n = ok(
        "t\n.func icap(a,b,c,d) '2*a*sqrt(b*c*d)'\n.func twice(x) = {2*x}\n\
                .param cap_val = 'max(icap(1,2,3,4))'\nR1 a 0 {twice(icap(1, 2, 3, 4)) + k}\n\
                .param k=1\nC1 a 0 'cap_val'\nV1 in 0 1\nB1 b 0 V={twice(v(in))}\nR2 b 0 1\n\
                .tran 1u 1m uic\n",
    )
    .netlist;
    let c = 2.0 * (24.0f64).sqrt();
    match elem(&n, "r1") {
        ElementKind::Resistor { ohm, .. } => assert!(close(*ohm, 2.0 * c + 1.0), "{ohm}"),
        k => panic!("{k:?}"),
    }
    match elem(&n, "c1") {
        ElementKind::Capacitor { farad, .. } => assert!(close(*farad, c), "{farad}"),
        k => panic!("{k:?}"),
    }
    match elem(&n, "b1") {
        ElementKind::Behav { ops, sense, .. } => {
            assert_eq!(sense.len(), 1);
            let e = emt_core::behav::Expr::new(ops.clone(), 2).unwrap();
            assert_eq!(e.eval(&[0.0, 1.5]), 3.0);
        }
        k => panic!("{k:?}"),
    }
}

#[test]
fn user_function_errors_name_the_function() {
    let e = errs("t\n.func f(x) {2*x}\nR1 a 0 {f(1, 2)}\n.tran 1u 1m uic\n");
    assert!(
        e[0].message
            .contains("`f` (a `.func`) takes 1 argument(s), got 2"),
        "{}",
        e[0].message
    );
    assert_eq!((e[0].span.line, e[0].span.col), (3, 9));
    let e = errs("t\n.func sin(x) {2*x}\nR1 a 0 1\n.tran 1u 1m uic\n");
    assert!(
        e[0].message.contains("is a built-in function"),
        "{}",
        e[0].message
    );
    let e = errs("t\n.func g(x, x) {x}\nR1 a 0 1\n.tran 1u 1m uic\n");
    assert!(
        e[0].message.contains("repeated parameter name `x`"),
        "{}",
        e[0].message
    );
    let e = errs("t\n.func h(x) {x +* 2}\nR1 a 0 1\n.tran 1u 1m uic\n");
    assert!(
        e[0].message.contains("in `.func h` body"),
        "{}",
        e[0].message
    );
    // a function is known from its line on
    let e = errs("t\nR1 a 0 {later(1)}\n.func later(x) {x}\n.tran 1u 1m uic\n");
    assert!(
        e[0].message.contains("unknown function `later`"),
        "{}",
        e[0].message
    );
}

#[test]
fn exp_sources_follow_ngspice_with_its_defaults() {
    // EXP(v1 v2 td1 tau1 td2 tau2) as ngspice's vsrcload.c; td1, tau2 written 0 take TSTEP
    let n = ok(
        "t\nV1 a 0 EXP(1 5 2u 1u 6u 3u)\nR1 a 0 1\nI2 0 b exp(0 2 0 1u 4u 0)\nR2 b 0 1\n\
                V3 c 0 EXP(0 1)\nR3 c 0 1\n.tran 0.5u 20u\n",
    )
    .netlist;
    let f = |t: f64, v1: f64, v2: f64, td1: f64, tau1: f64, td2: f64, tau2: f64| {
        if t <= td1 {
            v1
        } else if t <= td2 {
            v1 + (v2 - v1) * (1.0 - (-(t - td1) / tau1).exp())
        } else {
            v1 + (v2 - v1) * (1.0 - (-(t - td1) / tau1).exp())
                + (v1 - v2) * (1.0 - (-(t - td2) / tau2).exp())
        }
    };
    // a waveform of the core (its td1, td2 corners), not a behavioural source
    let wave = |name: &str| match elem(&n, name) {
        ElementKind::Vsource { wave, .. } | ElementKind::Isource { wave, .. } => wave.clone(),
        k => panic!("{k:?}"),
    };
    let (v1, i2, v3) = (wave("v1"), wave("i2"), wave("v3"));
    for k in 0..=40 {
        let t = k as f64 * 0.5e-6;
        assert!(
            close(v1.eval(t), f(t, 1.0, 5.0, 2e-6, 1e-6, 6e-6, 3e-6)),
            "{t}"
        );
        assert!(
            close(i2.eval(t), f(t, 0.0, 2.0, 0.5e-6, 1e-6, 4e-6, 0.5e-6)),
            "{t}"
        );
        // only v1 v2 given: td1 = tau1 = tau2 = TSTEP, td2 = td1 + TSTEP
        assert!(
            close(v3.eval(t), f(t, 0.0, 1.0, 0.5e-6, 0.5e-6, 1e-6, 0.5e-6)),
            "{t}"
        );
    }
    let e = errs("t\nV1 a 0 EXP(0 1 0 -1u)\nR1 a 0 1\n.tran 1u 1m\n");
    assert!(
        e[0].message
            .contains("the `EXP` time constant tau1 must be positive, got -0.000001"),
        "{}",
        e[0].message
    );
    assert_eq!((e[0].span.line, e[0].span.col), (2, 18));
}

#[test]
fn b_source_functions_of_ngspice() {
    let n = ok("t\nV1 in 0 0.5\nB1 b 0 V={atan(v(in)) + sinh(v(in)) * log10(100) + nint(2.5) + floor(-v(in)) + u(v(in)) + uramp(-1)}\nR2 b 0 1\n\
                .param p = {atan(1) * 4 + acosh(1) + ceil(0.2)}\nR1 in 0 {p}\n.tran 1u 1m\n")
    .netlist;
    match elem(&n, "b1") {
        ElementKind::Behav { ops, .. } => {
            let e = emt_core::behav::Expr::new(ops.clone(), 2).unwrap();
            let want = 0.5f64.atan() + 0.5f64.sinh() * 2.0 + 2.0 - 1.0 + 1.0 + 0.0;
            assert!(close(e.eval(&[0.0, 0.5]), want), "{}", e.eval(&[0.0, 0.5]));
        }
        k => panic!("{k:?}"),
    }
    match elem(&n, "r1") {
        ElementKind::Resistor { ohm, .. } => {
            assert!(close(*ohm, std::f64::consts::PI + 1.0), "{ohm}")
        }
        k => panic!("{k:?}"),
    }
}

#[test]
fn limit_is_a_clamp_with_a_warning_that_ngspice_39_reads_it_otherwise() {
    let l = ok(
        "t\nV1 in 0 0.5\nB1 b 0 V={limit(v(in), 0, 0.3) + limit(-v(in), -0.2, 1)}\nR1 b 0 1\n\
                .param p = {limit(7, 1, 2)}\nR2 in 0 {p}\n.tran 1u 1m\n",
    );
    match elem(&l.netlist, "b1") {
        ElementKind::Behav { ops, .. } => {
            let e = emt_core::behav::Expr::new(ops.clone(), 2).unwrap();
            assert!(
                close(e.eval(&[0.0, 0.5]), 0.3 - 0.2),
                "{}",
                e.eval(&[0.0, 0.5])
            );
            assert!(close(e.eval(&[0.0, 0.1]), 0.1 - 0.1));
        }
        k => panic!("{k:?}"),
    }
    assert!(close(res(&l.netlist, "r2"), 2.0));
    let w = located(&l.diagnostics);
    assert!(
        w.iter()
            .any(|m| m.starts_with("3:11 ") && m.contains("ngspice 39 evaluates it")),
        "{w:?}"
    );
}
