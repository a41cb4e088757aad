//! Diagnostics: every error of a file with its position, ignored directives and options, garbage input.

use super::*;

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
