//! Hostile input (issue 25): deep nesting, large counts, huge files and silent substitutions give
//! positioned errors naming their limit, never a stack overflow, an abort or a hang.

use super::*;

const TAIL: &str = "V1 a 0 1\nR1 a 0 1k\n.tran 1u 10u uic\n";

/// The errors of `text` as `line:col message` strings.
fn msgs(text: &str) -> Vec<String> {
    msgs_files(text, &mem(&[]))
}

fn msgs_files(text: &str, files: &MemFiles) -> Vec<String> {
    errs_files("t.cir", text, files)
        .iter()
        .map(|d| format!("{}:{} {}", d.span.line, d.span.col, d.message))
        .collect()
}

/// Whether `l` has a warning `line:col message` containing `want`.
fn warned(l: &Loaded, want: &str) -> bool {
    l.diagnostics.iter().any(|d| {
        d.severity == Severity::Warning
            && format!("{}:{} {}", d.span.line, d.span.col, d.message).contains(want)
    })
}

fn has(e: &[String], want: &str) -> bool {
    e.iter().any(|m| m.contains(want))
}

#[test]
fn deep_and_long_expressions_are_refused() {
    let n = 5000;
    let parens = format!(
        "t\n.param p={{{}1{}}}\n{TAIL}",
        "(".repeat(n),
        ")".repeat(n)
    );
    let e = msgs(&parens);
    assert!(has(&e, "MAX_EXPR_DEPTH = 100"), "{e:?}");
    assert!(e[0].starts_with("2:"), "{e:?}");
    let calls = format!(
        "t\n.param p={{{}1{}}}\n{TAIL}",
        "sin(".repeat(n),
        ")".repeat(n)
    );
    assert!(has(&msgs(&calls), "MAX_EXPR_DEPTH"));
    let minus = format!("t\n.param p={{{}1}}\n{TAIL}", "-".repeat(n));
    assert!(has(&msgs(&minus), "MAX_EXPR_DEPTH"));
    let sum = vec!["1"; 100_000].join("+");
    let e = msgs(&format!("t\n.param p={{{sum}}}\n{TAIL}"));
    assert!(has(&e, "MAX_EXPR_NODES = 1000"), "{e:?}");
    // within the limits: still fine
    let ok_sum = vec!["1"; 999].join("+");
    let l = ok(&format!("t\n.param p={{{ok_sum}}}\nR2 a 0 {{p}}\n{TAIL}"));
    assert_eq!(res(&l.netlist, "r2"), 999.0);
}

#[test]
fn long_parameter_chains_are_refused() {
    let n = 10_000;
    let mut t = String::from("t\n");
    for k in 0..n {
        t.push_str(&format!(".param p{k}={{p{}+1}}\n", k + 1));
    }
    t.push_str(&format!(".param p{n}=1\nR2 a 0 {{p0}}\n{TAIL}"));
    assert!(has(&msgs(&t), "MAX_PARAM_DEPTH = 200"));
    let mut t = String::from("t\n");
    for k in 0..150 {
        t.push_str(&format!(".param p{k}={{p{}+1}}\n", k + 1));
    }
    t.push_str(&format!(".param p150=1\nR2 a 0 {{p0}}\n{TAIL}"));
    assert_eq!(res(&ok(&t).netlist, "r2"), 151.0);
}

#[test]
fn deep_blocks_are_refused() {
    let n = 5000;
    let ifs = format!(
        "t\n.param a=1\n{}R2 a 0 1k\n{}{TAIL}",
        ".if (a == 1)\n".repeat(n),
        ".endif\n".repeat(n)
    );
    let e = msgs(&ifs);
    assert!(has(&e, "MAX_NESTING = 100"), "{e:?}");
    assert_eq!(e.len(), 1, "{e:?}");
    let mut defs = String::from("t\n");
    for k in 0..n {
        defs.push_str(&format!(".subckt s{k} p\n"));
    }
    for k in (0..n).rev() {
        defs.push_str(&format!(".ends s{k}\n"));
    }
    defs.push_str(TAIL);
    let e = msgs(&defs);
    assert!(has(&e, "MAX_NESTING"), "{e:?}");
    assert_eq!(e.len(), 1, "{e:?}");
}

#[test]
fn deep_instances_and_huge_hierarchies_are_refused() {
    let n = 3000;
    let mut t = String::from("t\n");
    for k in 0..n {
        t.push_str(&format!(".subckt s{k} p\nX1 p s{}\n.ends\n", k + 1));
    }
    t.push_str(&format!(
        ".subckt s{n} p\nR1 p 0 1k\n.ends\nX1 a s0\n{TAIL}"
    ));
    assert!(has(&msgs(&t), "MAX_INSTANCE_DEPTH = 100"));
    // 10 levels of 10 instances: 10^10 resistors, refused before expanding
    let mut t = String::from("t\n.subckt l0 p\n");
    for k in 0..10 {
        t.push_str(&format!("R{k} p 0 1k\n"));
    }
    t.push_str(".ends\n");
    for lv in 1..10 {
        t.push_str(&format!(".subckt l{lv} p\n"));
        for k in 0..10 {
            t.push_str(&format!("X{k} p l{}\n", lv - 1));
        }
        t.push_str(".ends\n");
    }
    t.push_str(&format!("X1 a l9\n{TAIL}"));
    let e = msgs(&t);
    assert!(has(&e, "MAX_ELEMENTS = 1000000"), "{e:?}");
    assert!(
        e[0].starts_with(&format!("{}:1 ", 2 + 12 + 9 * 12)),
        "{e:?}"
    );
    // 64 levels of 2: 2^64 overflows u64: still an error, no panic
    let mut t = String::from("t\n.subckt b0 p\nR1 p 0 1\nR2 p 0 1\n.ends\n");
    for lv in 1..70 {
        t.push_str(&format!(
            ".subckt b{lv} p\nX1 p b{0}\nX2 p b{0}\n.ends\n",
            lv - 1
        ));
    }
    t.push_str(&format!("X1 a b69\n{TAIL}"));
    assert!(has(&msgs(&t), "MAX_ELEMENTS"));
}

#[test]
fn include_chains_and_counts_are_bounded() {
    let n = 3000;
    let mut files: Vec<(String, String)> = (0..n)
        .map(|k| (format!("f{k}.cir"), format!(".include f{}.cir\n", k + 1)))
        .collect();
    files.push((format!("f{n}.cir"), "R2 a 0 1k\n".into()));
    let refs: Vec<(&str, &str)> = files
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    let e = msgs_files(&format!("t\n.include f0.cir\n{TAIL}"), &mem(&refs));
    assert!(has(&e, "MAX_NESTING"), "{e:?}");
    let mut top = String::from("t\n");
    for _ in 0..1001 {
        top.push_str(".include one.cir\n");
    }
    top.push_str(TAIL);
    let e = msgs_files(&top, &mem(&[("one.cir", "* nothing\n")]));
    assert!(has(&e, "MAX_INCLUDES = 1000"), "{e:?}");
    assert!(e[0].starts_with("1002:10 "), "{e:?}");
}

#[test]
fn too_many_probes_and_diagnostics_are_bounded() {
    let mut t = String::from("t\n");
    for _ in 0..100 {
        t.push_str(".save");
        t.push_str(&" v(a)".repeat(1000));
        t.push('\n');
    }
    t.push_str(TAIL);
    assert!(has(&msgs(&t), "MAX_PROBES = 10000"));
    // 5000 errors: the first MAX_DIAGNOSTICS are kept, the rest counted
    let mut t = String::from("t\n");
    for k in 0..5000 {
        t.push_str(&format!("R{k} a 0 {{nope}}\n"));
    }
    let e = msgs(&t);
    assert!(e.len() <= crate::limits::MAX_DIAGNOSTICS + 1, "{}", e.len());
    assert!(has(&e, "not shown (limit MAX_DIAGNOSTICS = 1000)"), "{e:?}");
}

#[test]
fn long_pwl_lines_lex_in_linear_time() {
    let n = 200_000;
    let mut t = String::from("t\nV1 a 0 PWL(");
    for k in 0..n {
        t.push_str(&format!("{k}u {} ", k % 3));
    }
    t.push_str("\n+ 1 {nope})\nR1 a 0 1k\n.tran 1u 10u uic\n");
    let t0 = std::time::Instant::now();
    let e = msgs(&t);
    // the last token's position is still exact (a continuation line)
    assert!(
        e.iter()
            .any(|m| m.starts_with("3:6 undefined parameter `nope`")),
        "{e:?}"
    );
    // quadratic took minutes here; linear takes well under a second even unoptimised
    assert!(t0.elapsed().as_secs() < 30, "{:?}", t0.elapsed());
}

#[test]
fn silent_substitutions_are_errors() {
    // a parameter named like a built-in constant wins, as in ngspice, with a warning
    let l = ok(&format!("t\n.param pi=3\nR2 a 0 {{pi}}\n{TAIL}"));
    assert_eq!(res(&l.netlist, "r2"), 3.0);
    assert!(warned(
        &l,
        "2:8 parameter `pi` shadows the built-in constant"
    ));
    let l = ok(&format!(
        "t\n.subckt s a params: pi=3\nR1 a 0 {{pi}}\n.ends\nX1 a s\nR2 a 0 {{pi}}\n{TAIL}"
    ));
    assert_eq!(res(&l.netlist, "x1.r1"), 3.0);
    assert_eq!(res(&l.netlist, "r2"), std::f64::consts::PI);
    assert!(warned(&l, "shadows the built-in constant"));
    let e = msgs(&format!(
        "t\nL1 a 0 1m\nL2 b 0 1m\nR2 b 0 1\nK1 L1 L2 0.5\nK2 L2 L1 0.9\n{TAIL}"
    ));
    assert!(
        has(
            &e,
            "6:1 `k2` couples `l1` and `l2` again (`k1` at t.cir:5:1"
        ),
        "{e:?}"
    );
    // names that collide with an instance path: warnings (ngspice reads them the same way)
    let sub = ".subckt s a b\nR1 a b 1k\nR2 b mid 1\n.ends\nX1 a 0 s\n";
    let l = ok(&format!("t\n{sub}Rx1.r1 a 0 2k\n{TAIL}"));
    assert!(warned(
        &l,
        "7:1 element `rx1.r1` collides with the path of instance `x1`"
    ));
    let l = ok(&format!("t\n{sub}R5 x1.mid 0 2k\n{TAIL}"));
    assert!(warned(
        &l,
        "7:4 node `x1.mid` collides with the path of instance `x1`"
    ));
    let l = ok(&format!("t\n{sub}R5 x2.mid 0 2k\n{TAIL}"));
    assert!(!warned(&l, "collides"));
    let e = msgs(&format!(
        "t\n.model dd D(Rs=-1)\nD1 a b dd\nR2 b 0 1\n{TAIL}"
    ));
    assert!(
        has(&e, "model `dd`: `rs` must be zero or positive"),
        "{e:?}"
    );
    let e = msgs(&format!(
        "t\n.model dd D(n=0 cjo=-1p)\nD1 a b dd\nR2 b 0 1\n{TAIL}"
    ));
    assert!(
        has(&e, "`n` must be positive") && has(&e, "`cjo` must be zero"),
        "{e:?}"
    );
    // Rs = 0 (the SPICE default) is still the 1 mOhm on-resistance of the two-state diode
    let l = ok(&format!(
        "t\n.model dd D(Rs=0 vf=0)\nD1 a b dd\nR2 b 0 1\n{TAIL}"
    ));
    assert!(matches!(elem(&l.netlist, "d1"), ElementKind::Diode { ron, .. } if *ron == 1e-3));
    // and no series resistance of SPICE's diode
    let l = ok(&format!(
        "t\n.model dd D(Rs=0)\nD1 a b dd\nR2 b 0 1\n{TAIL}"
    ));
    assert!(matches!(elem(&l.netlist, "d1"), ElementKind::SpiceDiode { d, .. } if d.rs == 0.0));
    // a given parameter emt does not model is a warning, never silent
    let l = ok(&format!(
        "t\n.model dd D(cjo=10p ikf=1 tt=0 cjsw=1p cjp=0 isr=1n jtun=1e-12)\nD1 a b dd\nR2 b 0 1\n{TAIL}"
    ));
    assert!(warned(&l, "`jtun` ignored: not modelled"));
    assert!(!warned(&l, "`isr` ignored"));
    assert!(!warned(&l, "`cjsw` ignored"));
    assert!(!warned(&l, "`ikf` ignored"));
    assert!(!warned(&l, "`cjo` ignored"));
    assert!(!warned(&l, "`tt` ignored"));
    assert!(!warned(&l, "`cjp` ignored"));
    // the knees (IKF alias IK, IKR) and ISR times area times m, NR; ngspice 39 disables a knee
    // below 1e-28 A (a warning); NR without ISR has no effect (a warning); negative is an error
    let l = ok(&format!(
        "t\n.model dd D(ik=0.2 ikr=3m isr=1e-10 nr=2 area=2)\nD1 a b dd m=3\nR2 b 0 1\n{TAIL}"
    ));
    let ElementKind::SpiceDiode { d, .. } = elem(&l.netlist, "d1") else {
        panic!("not a SPICE diode");
    };
    assert_eq!(
        (d.ikf, d.ikr, d.isr, d.nr),
        (Some(0.2 * 6.0), Some(3e-3 * 6.0), 1e-10 * 6.0, 2.0)
    );
    assert!(!warned(&l, "ignored") && !warned(&l, "effect"));
    let l = ok(&format!(
        "t\n.model dd D(ikf=0 ikr=1e-30 nr=2)\nD1 a b dd\nR2 b 0 1\n{TAIL}"
    ));
    let ElementKind::SpiceDiode { d, .. } = elem(&l.netlist, "d1") else {
        panic!("not a SPICE diode");
    };
    assert_eq!((d.ikf, d.ikr, d.isr), (None, None, 0.0));
    assert!(warned(&l, "`ikf` = 0 below 1e-28 A disables the knee"));
    assert!(warned(&l, "2:19 model `dd`: `ikr` = 0.0000"));
    assert!(warned(&l, "`nr` has no effect without `isr`"));
    let e = msgs(&format!(
        "t\n.model dd D(ikf=-1 nr=0)\nD1 a b dd\nR2 b 0 1\n{TAIL}"
    ));
    assert!(
        has(&e, "`ikf` must be zero or positive") && has(&e, "`nr` must be positive"),
        "{e:?}"
    );
    // the junction and diffusion charge (CJO with its aliases, VJ/PB, M/MJ, FC, TT), the area
    // scaling CJO, ngspice's limits on M, FC and VJ as warnings
    let l = ok(&format!(
        "t\n.model dd D(cj0=4p pb=0.7 mj=0.33 fc=0.6 tt=20n area=2)\nD1 a b dd\nR2 b 0 1\n{TAIL}"
    ));
    let ElementKind::SpiceDiode { d, .. } = elem(&l.netlist, "d1") else {
        panic!("not a SPICE diode");
    };
    assert_eq!(
        (d.cjo, d.vj, d.m, d.fc, d.tt),
        (8e-12, 0.7, 0.33, 0.6, 20e-9)
    );
    assert!(!warned(&l, "ignored") && !warned(&l, "limited"));
    let l = ok(&format!(
        "t\n.model dd D(cj=1p m=0.95 fc=0.99 vj=3)\nD1 a b dd\nR2 b 0 1\n{TAIL}"
    ));
    let ElementKind::SpiceDiode { d, .. } = elem(&l.netlist, "d1") else {
        panic!("not a SPICE diode");
    };
    assert_eq!((d.cjo, d.m, d.fc, d.vj), (1e-12, 0.9, 0.95, 1.0 / 0.95));
    assert!(warned(
        &l,
        "`m` = 0.95 limited to 0.9 (as ngspice limits it)"
    ));
    assert!(warned(&l, "`fc` = 0.99 limited to 0.95"));
    assert!(warned(&l, "`vj` = 3 limited to"));
    let e = msgs(&format!(
        "t\n.model dd D(m=-0.5 fc=-1)\nD1 a b dd\nR2 b 0 1\n{TAIL}"
    ));
    assert!(
        has(&e, "`m` must be zero or positive") && has(&e, "`fc` must be zero or positive"),
        "{e:?}"
    );
}

#[cfg(unix)]
#[test]
fn endless_files_fail_at_the_size_limit() {
    let t0 = std::time::Instant::now();
    let e = load(Path::new("/dev/zero")).expect_err("/dev/zero is no netlist");
    assert!(e.to_string().contains("MAX_FILE_BYTES"), "{e}");
    assert!(t0.elapsed().as_secs() < 60);
}
