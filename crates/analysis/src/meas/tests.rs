//! The measurements against hand-computed values.

use super::*;

/// Feed `(t, [x, y])` rows and return the results.
fn run(kinds: &[Kind<usize>], rows: &[(f64, [f64; 2])]) -> Vec<Result<f64, String>> {
    let mut m = Measurer::new(kinds, vec!["v(x)".into(), "v(y)".into()]);
    for (t, v) in rows {
        m.step(*t, v);
    }
    m.results()
}

/// x = t, y = 0, at t = 0, 0.1, ..., 1.
fn ramp() -> Vec<(f64, [f64; 2])> {
    (0..=10)
        .map(|k| (k as f64 / 10.0, [k as f64 / 10.0, 0.0]))
        .collect()
}

/// x = 0 1 2 1 0 1 2 1 0 at t = 0..8, y = 10 t.
fn triangle() -> Vec<(f64, [f64; 2])> {
    [0.0, 1.0, 2.0, 1.0, 0.0, 1.0, 2.0, 1.0, 0.0]
        .iter()
        .enumerate()
        .map(|(k, &x)| (k as f64, [x, 10.0 * k as f64]))
        .collect()
}

fn stat(stat: Stat, from: f64, to: Option<f64>) -> Kind<usize> {
    Kind::Stat {
        stat,
        signal: 0,
        from,
        to,
    }
}

fn cond(val: f64, edge: Edge, nth: Nth) -> Cond<usize> {
    Cond {
        signal: 0,
        val,
        edge,
        nth,
        from: 0.0,
        to: None,
    }
}

fn close(r: &Result<f64, String>, want: f64) {
    let v = *r.as_ref().expect("a value");
    assert!((v - want).abs() < 1e-12, "{v} != {want}");
}

#[test]
fn statistics_of_a_ramp() {
    let kinds = [
        stat(Stat::Max, 0.0, None),
        stat(Stat::Min, 0.0, None),
        stat(Stat::Pp, 0.0, None),
        stat(Stat::Avg, 0.0, None),
        stat(Stat::Integ, 0.0, None),
        stat(Stat::Rms, 0.0, None),
    ];
    let r = run(&kinds, &ramp());
    close(&r[0], 1.0);
    close(&r[1], 0.0);
    close(&r[2], 1.0);
    close(&r[3], 0.5);
    close(&r[4], 0.5);
    // trapezoids of t^2, h = 0.1: 0.1 (sum t_k^2 - (0 + 1) / 2) = 0.1 (3.85 - 0.5)
    close(&r[5], 0.335f64.sqrt());
}

#[test]
fn windows_interpolate_the_integrals_only() {
    let kinds = [
        stat(Stat::Integ, 0.25, Some(0.75)),
        stat(Stat::Rms, 0.25, Some(0.75)),
        // samples 0.3 .. 0.7: no interpolation (as ngspice)
        stat(Stat::Avg, 0.25, Some(0.75)),
        stat(Stat::Max, 0.25, Some(0.75)),
        stat(Stat::Min, 0.25, Some(0.75)),
        stat(Stat::Max, 0.2, Some(0.2)),
        stat(Stat::Avg, 0.2, Some(0.2)),
        stat(Stat::Max, 2.0, None),
    ];
    let r = run(&kinds, &ramp());
    close(&r[0], 0.5 * (0.75f64.powi(2) - 0.25f64.powi(2)));
    // trapezoids of t^2 on 0.25 0.3 ... 0.7 0.75
    let mut s = 0.5 * (0.0625 + 0.09) * 0.05 + 0.5 * (0.49 + 0.5625) * 0.05;
    for k in 3..7 {
        let (a, b) = (k as f64 / 10.0, (k + 1) as f64 / 10.0);
        s += 0.5 * (a * a + b * b) * 0.1;
    }
    close(&r[1], (s / 0.5).sqrt());
    close(&r[2], 0.5);
    close(&r[3], 0.7);
    close(&r[4], 0.3);
    close(&r[5], 0.2);
    assert!(r[6].as_ref().unwrap_err().contains("one sample"));
    assert!(r[7]
        .as_ref()
        .unwrap_err()
        .contains("no sample after FROM=2"));
}

#[test]
fn crossings_are_counted_and_interpolated() {
    let kinds = [
        Kind::When(cond(1.5, Edge::Cross, Nth::N(1))),
        Kind::When(cond(1.5, Edge::Cross, Nth::N(3))),
        Kind::When(cond(1.5, Edge::Rise, Nth::N(2))),
        Kind::When(cond(1.5, Edge::Fall, Nth::N(1))),
        Kind::When(cond(1.5, Edge::Cross, Nth::Last)),
        Kind::When(cond(1.5, Edge::Rise, Nth::Last)),
        Kind::When(cond(1.5, Edge::Rise, Nth::N(3))),
        Kind::When(Cond {
            from: 3.0,
            ..cond(1.5, Edge::Cross, Nth::N(1))
        }),
        // a sample on the level: rise at 1, fall at 3 (at or below), rise at 5
        Kind::When(cond(1.0, Edge::Cross, Nth::N(2))),
        Kind::When(cond(1.0, Edge::Rise, Nth::N(2))),
        Kind::When(Cond {
            to: Some(4.0),
            ..cond(1.5, Edge::Cross, Nth::Last)
        }),
    ];
    let r = run(&kinds, &triangle());
    close(&r[0], 1.5);
    close(&r[1], 5.5);
    close(&r[2], 5.5);
    close(&r[3], 2.5);
    close(&r[4], 6.5);
    close(&r[5], 5.5);
    let e = r[6].as_ref().unwrap_err();
    assert!(e.contains("v(x) has no rising crossing 3 of 1.5"), "{e}");
    assert!(e.contains("rose 2 and fell 2"), "{e}");
    close(&r[7], 5.5);
    close(&r[8], 3.0);
    close(&r[9], 5.0);
    close(&r[10], 2.5);
}

#[test]
fn find_at_when_and_trig_targ() {
    let kinds = [
        Kind::FindAt {
            signal: 0,
            at: 2.25,
        },
        Kind::FindAt { signal: 1, at: 0.0 },
        Kind::FindAt { signal: 0, at: 9.0 },
        Kind::FindWhen {
            signal: 1,
            when: cond(1.5, Edge::Rise, Nth::N(2)),
        },
        Kind::TrigTarg {
            trig: Trig::When(cond(1.5, Edge::Rise, Nth::N(1))),
            targ: Trig::When(cond(1.5, Edge::Fall, Nth::N(2))),
        },
        Kind::TrigTarg {
            trig: Trig::At(1.0),
            targ: Trig::When(cond(0.5, Edge::Fall, Nth::N(1))),
        },
        Kind::TrigTarg {
            trig: Trig::At(1.0),
            targ: Trig::When(cond(5.0, Edge::Fall, Nth::N(1))),
        },
    ];
    let r = run(&kinds, &triangle());
    close(&r[0], 1.75);
    close(&r[1], 0.0);
    assert!(r[2].as_ref().unwrap_err().contains("before AT=9"));
    close(&r[3], 55.0);
    close(&r[4], 5.0);
    close(&r[5], 2.5);
    assert!(r[6].as_ref().unwrap_err().starts_with("TARG: v(x) has no"));
}

#[test]
fn signals_and_map() {
    let k: Kind<&str> = Kind::FindWhen {
        signal: "a",
        when: Cond {
            signal: "b",
            val: 1.0,
            edge: Edge::Rise,
            nth: Nth::Last,
            from: 0.0,
            to: None,
        },
    };
    assert_eq!(k.signals(), vec![&"a", &"b"]);
    let m = k.map(&mut |s| if *s == "a" { 0usize } else { 1 });
    assert_eq!(m.signals(), vec![&0, &1]);
}

#[test]
fn max_at_and_min_at_are_the_first_times_of_the_extremes() {
    // x = 0 1 2 1 0 1 2 1 0 at t = 0..8: the maximum 2 first at t = 2, the minimum 0 at t = 0
    // (over the whole run) and at t = 4 (from t = 3 to 7)
    let kinds = [
        stat(Stat::MaxAt, 0.0, None),
        stat(Stat::MinAt, 0.0, None),
        stat(Stat::MaxAt, 3.0, Some(7.0)),
        stat(Stat::MinAt, 3.0, Some(7.0)),
        stat(Stat::MaxAt, 9.0, None),
    ];
    let r = run(&kinds, &triangle());
    close(&r[0], 2.0);
    close(&r[1], 0.0);
    close(&r[2], 6.0);
    close(&r[3], 4.0);
    assert!(r[4].is_err());
}
