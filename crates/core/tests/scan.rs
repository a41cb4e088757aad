//! Frequency scan (`emt_core::scan`) against closed-form impedances: an RLC tank behind a shorted
//! voltage source, lossless and lossy lines open at the far end, coupled inductors, a transformer,
//! a three-phase transposed line per sequence, the controlled sources, and the error cases.

use emt_core::scan::{self, Complex};
use emt_core::{Circuit, Controlled, CoreError, LineMode, LineModel, NodeId, Waveform, Winding};
use std::f64::consts::PI;

type C = Complex<f64>;
const G: NodeId = NodeId::GROUND;

/// Relative magnitude error and angle error (degrees) of `z` against `exact`.
fn err(z: C, exact: C) -> (f64, f64) {
    let rel = (z - exact).norm() / exact.norm();
    let mut d = (z.arg() - exact.arg()).to_degrees();
    if d > 180.0 {
        d -= 360.0;
    } else if d < -180.0 {
        d += 360.0;
    }
    (rel, d.abs())
}

fn check_all(z: &[C], exact: impl Fn(usize) -> C, rel: f64, deg: f64) -> (f64, f64) {
    let (mut wr, mut wd) = (0.0f64, 0.0f64);
    for (i, &zi) in z.iter().enumerate() {
        let (r, d) = err(zi, exact(i));
        assert!(
            r < rel && d < deg,
            "point {i}: {zi} vs {} ({r:e}, {d:e} deg)",
            exact(i)
        );
        wr = wr.max(r);
        wd = wd.max(d);
    }
    (wr, wd)
}

fn jw(f: f64) -> C {
    C::new(0.0, 2.0 * PI * f)
}

/// The scan by the sparse LU, checked against the dense LU at every point and output (relative
/// 1e-9 of the larger magnitude): the exact-impedance checks below then hold for both.
fn impedances(
    c: &Circuit,
    port: (NodeId, NodeId),
    outs: &[(NodeId, NodeId)],
    f: &[f64],
) -> Result<Vec<Vec<C>>, CoreError> {
    let (dense, sparse) = both(c, port, outs, f)?;
    for (i, (d, s)) in dense.iter().zip(&sparse).enumerate() {
        for (zd, zs) in d.iter().zip(s) {
            let rel = agreement(*zd, *zs);
            assert!(rel <= 1e-9, "point {i}: dense {zd} sparse {zs} ({rel:e})");
        }
    }
    Ok(sparse)
}

/// The scan by the dense and by the sparse LU.
type Both = (Vec<Vec<C>>, Vec<Vec<C>>);
fn both(
    c: &Circuit,
    port: (NodeId, NodeId),
    outs: &[(NodeId, NodeId)],
    f: &[f64],
) -> Result<Both, CoreError> {
    Ok((
        scan::impedances_with(c, port, outs, f, &[], scan::Solver::Dense)?,
        scan::impedances_with(c, port, outs, f, &[], scan::Solver::Sparse)?,
    ))
}

/// Relative difference of two solutions of one point.
fn agreement(zd: C, zs: C) -> f64 {
    (zd - zs).norm() / zd.norm().max(zs.norm())
}

fn driving_point(c: &Circuit, port: (NodeId, NodeId), f: &[f64]) -> Result<Vec<C>, CoreError> {
    Ok(impedances(c, port, &[port], f)?
        .into_iter()
        .map(|z| z[0])
        .collect())
}

fn transfer(
    c: &Circuit,
    port: (NodeId, NodeId),
    out: (NodeId, NodeId),
    f: &[f64],
) -> Result<Vec<C>, CoreError> {
    Ok(impedances(c, port, &[out], f)?
        .into_iter()
        .map(|z| z[0])
        .collect())
}

#[test]
fn rlc_tank_matches_the_exact_impedance() {
    // port n1: (R + L) || C || Rp || (Rs to a grounded voltage source, shorted in the scan);
    // a current source across the port is open
    let mut c = Circuit::new();
    let (n1, m, s) = (c.node("n1"), c.node("m"), c.node("s"));
    c.add_resistor("r", n1, m, 0.5).unwrap();
    c.add_inductor("l", m, G, 1e-3, Some(2.0)).unwrap();
    c.add_capacitor("c", n1, G, 10e-6, None).unwrap();
    c.add_resistor("rp", n1, G, 2e3).unwrap();
    c.add_resistor("rs", n1, s, 800.0).unwrap();
    c.add_voltage_source("v", s, G, Waveform::Dc(100.0))
        .unwrap();
    c.add_current_source("i", n1, G, Waveform::Dc(1.0)).unwrap();
    let f = scan::grid(10.0, 100e3, 2001, true);
    let z = driving_point(&c, (n1, G), &f).unwrap();
    let exact = |i: usize| {
        let w = jw(f[i]);
        1.0 / (1.0 / (0.5 + w * 1e-3) + w * 10e-6 + 1.0 / 2e3 + 1.0 / 800.0)
    };
    let (r, d) = check_all(&z, exact, 1e-6, 1e-4);
    eprintln!("rlc tank: max relative error {r:e}, max angle error {d:e} deg");
    // the parallel resonance near 1/(2 pi sqrt(LC)) = 1591.5 Hz is the one maximum
    let res = scan::resonances(&f, &z);
    assert_eq!(res.len(), 1, "{res:?}");
    assert!(res[0].parallel && (res[0].freq_hz / 1591.55 - 1.0).abs() < 0.01);
    // the same port reversed is the same impedance; a transfer to m is the divider
    let zr = driving_point(&c, (G, n1), &f[..3]).unwrap();
    assert!((zr[0] - z[0]).norm() < 1e-12 * z[0].norm());
    let zt = transfer(&c, (n1, G), (m, G), &f[..3]).unwrap();
    let div = jw(f[0]) * 1e-3 / (0.5 + jw(f[0]) * 1e-3);
    assert!((zt[0] - z[0] * div).norm() < 1e-9 * z[0].norm());
}

#[test]
fn lossless_open_line_is_minus_j_z0_cot() {
    let (z0, td) = (400.0, 1e-3);
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    let mode = LineMode {
        zc: z0,
        tau: td,
        r: 0.0,
    };
    c.add_line("t", (&[a], G), (&[b], G), LineModel::single(mode))
        .unwrap();
    let f = scan::grid(10.0, 1000.0, 1981, false); // 0.5 Hz steps
    let (zd, zs) = both(&c, (a, G), &[(a, G)], &f).unwrap();
    let z: Vec<C> = zs.iter().map(|z| z[0]).collect();
    let mut worst = 0.0f64;
    for ((fi, zi), zdi) in f.iter().zip(&z).zip(&zd) {
        let exact = C::new(0.0, -z0 / (2.0 * PI * fi * td).tan());
        let rel = agreement(zdi[0], *zi);
        if exact.norm() > 1e6 * z0 {
            // the pole at w td = pi: the scan gives ~1e6 Z0 (a loss of 1e-6 neper); the matrix
            // is singular there but for that loss, so the two LUs agree only to its conditioning
            // (measured 2.1e-6 relative at 500 Hz)
            assert!(zi.norm() > 0.9e6 * z0, "{fi} Hz: {zi}");
            assert!(
                rel < 1e-5,
                "{fi} Hz: dense {} sparse {zi} ({rel:e})",
                zdi[0]
            );
            continue;
        }
        assert!(
            rel <= 1e-9,
            "{fi} Hz: dense {} sparse {zi} ({rel:e})",
            zdi[0]
        );
        let e = (zi - exact).norm() / exact.norm().max(z0);
        worst = worst.max(e);
        assert!(e < 1e-9, "{fi} Hz: {zi} vs {exact}");
    }
    eprintln!("open lossless line: max |Z - (-j Z0 cot)| / max(|Z|, Z0) = {worst:e}");
    let res = scan::resonances(&f, &z);
    let first_series = res.iter().find(|r| !r.parallel).unwrap();
    assert_eq!(first_series.freq_hz, 1.0 / (4.0 * td));
    let first_parallel = res.iter().find(|r| r.parallel).unwrap();
    assert_eq!(first_parallel.freq_hz, 1.0 / (2.0 * td));
    // the far end: V2 / I1 = -j Z0 / sin(w td)
    let zt = transfer(&c, (a, G), (b, G), &[100.0]).unwrap();
    let exact = C::new(0.0, -z0 / (2.0 * PI * 100.0 * td).sin());
    assert!((zt[0] - exact).norm() < 1e-9 * exact.norm());
}

#[test]
fn lossy_line_is_zc_coth_gamma_len() {
    // per metre r, l, c over 100 km
    let (r, l, cc, len) = (0.05e-3, 1.0e-6, 11e-12, 100e3);
    let mut c = Circuit::new();
    let (a, b, rf) = (c.node("a"), c.node("b"), c.node("rf"));
    c.add_resistor("rg", rf, G, 1.0).unwrap();
    c.add_line(
        "t",
        (&[a], rf),
        (&[b], rf),
        LineModel::single(LineMode::from_per_metre(r, l, cc, len)),
    )
    .unwrap();
    let f = scan::grid(1.0, 20e3, 400, true);
    let z = driving_point(&c, (a, rf), &f).unwrap();
    let exact = |i: usize| {
        let w = jw(f[i]);
        let (zs, ys) = (r + w * l, w * cc);
        let g = (zs * ys).sqrt() * len;
        (zs / ys).sqrt() / g.tanh()
    };
    let (e, d) = check_all(&z, exact, 1e-9, 1e-7);
    eprintln!("open lossy line: max relative error {e:e}, angle {d:e} deg");
}

#[test]
fn coupled_inductors_and_transformer() {
    let (l1, l2, k, rl) = (2e-3, 8e-3, 0.9, 30.0);
    let mut c = Circuit::new();
    let (p, s) = (c.node("p"), c.node("s"));
    let i1 = c.add_inductor("l1", p, G, l1, None).unwrap();
    let i2 = c.add_inductor("l2", s, G, l2, None).unwrap();
    c.add_coupling("k", i1, i2, k).unwrap();
    c.add_resistor("rl", s, G, rl).unwrap();
    let f = scan::grid(10.0, 10e3, 50, true);
    let z = driving_point(&c, (p, G), &f).unwrap();
    let m = k * (l1 * l2).sqrt();
    let exact = |i: usize| {
        let w = jw(f[i]);
        w * l1 - w * w * m * m / (rl + w * l2)
    };
    check_all(&z, exact, 1e-9, 1e-7);

    // transformer 1000 V : 250 V, T model, loaded by rl on winding 2
    let (r1, ll1, r2, ll2, rm, lm) = (0.4, 1e-3, 0.05, 0.1e-3, 5e3, 2.0);
    let mut c = Circuit::new();
    let (p, s, sn) = (c.node("p"), c.node("s"), c.node("sn"));
    let w1 = Winding {
        pos: p,
        neg: G,
        v_rated: 1000.0,
        r: r1,
        l_leak: ll1,
    };
    let w2 = Winding {
        pos: s,
        neg: sn,
        v_rated: 250.0,
        r: r2,
        l_leak: ll2,
    };
    c.add_transformer("t", &[w1, w2], rm, lm).unwrap();
    c.add_resistor("rl", s, sn, 2.0).unwrap();
    c.add_resistor("rn", sn, G, 1.0).unwrap();
    let z = driving_point(&c, (p, G), &f).unwrap();
    let a2 = 16.0; // (1000/250)^2
    let exact = |i: usize| {
        let w = jw(f[i]);
        let zm = 1.0 / (1.0 / rm + 1.0 / (w * lm));
        let z2 = a2 * (r2 + w * ll2 + 2.0);
        r1 + w * ll1 + 1.0 / (1.0 / zm + 1.0 / z2)
    };
    let (e, d) = check_all(&z, exact, 1e-9, 1e-7);
    eprintln!("transformer: max relative error {e:e}, angle {d:e} deg");
}

#[test]
fn transposed_line_per_sequence() {
    // a three-phase transposed line, far end open: the positive-sequence impedance seen from
    // phase a with b, c driven by -1/2 A each is not a port; instead check the zero sequence:
    // all three phases tied at both ends is the zero-sequence line of Zc0/3
    let (pos, zero, len) = (
        [0.03e-3, 0.9e-6, 12.5e-12],
        [0.3e-3, 3.0e-6, 7.5e-12],
        150e3,
    );
    let mut c = Circuit::new();
    let a: Vec<NodeId> = ["a1", "b1", "c1"].iter().map(|n| c.node(n)).collect();
    let b: Vec<NodeId> = ["a2", "b2", "c2"].iter().map(|n| c.node(n)).collect();
    let model = LineModel::transposed_three_phase(pos, zero, len);
    c.add_line("t", (&a, G), (&b, G), model).unwrap();
    for k in 1..3 {
        c.add_voltage_source(&format!("ta{k}"), a[k], a[0], Waveform::Dc(0.0))
            .unwrap();
    }
    let f = scan::grid(5.0, 5e3, 60, true);
    let z = driving_point(&c, (a[0], G), &f).unwrap();
    let exact = |i: usize| {
        let w = jw(f[i]);
        let (zs, ys) = (zero[0] + w * zero[1], w * zero[2]);
        let g = (zs * ys).sqrt() * len;
        (zs / ys).sqrt() / g.tanh() / 3.0
    };
    let (e, d) = check_all(&z, exact, 1e-9, 1e-7);
    eprintln!("transposed line, zero sequence: max relative error {e:e}, angle {d:e} deg");
}

#[test]
fn controlled_sources() {
    let f = [50.0, 1e3];
    // G: a conductance g v(n) from n to ground in parallel with R
    let mut c = Circuit::new();
    let n = c.node("n");
    c.add_resistor("r", n, G, 10.0).unwrap();
    c.add_controlled_source("g", (n, G), Controlled::Vccs { cp: n, cn: G }, 0.4)
        .unwrap();
    let z = driving_point(&c, (n, G), &f).unwrap();
    assert!((z[0] - 2.0).norm() < 1e-12, "{}", z[0]);
    // E: v(o) = 3 v(n); port n sees R; transfer to o is 3 R
    let mut c = Circuit::new();
    let (n, o) = (c.node("n"), c.node("o"));
    c.add_resistor("r", n, G, 10.0).unwrap();
    c.add_resistor("ro", o, G, 1.0).unwrap();
    c.add_controlled_source("e", (o, G), Controlled::Vcvs { cp: n, cn: G }, 3.0)
        .unwrap();
    let zt = transfer(&c, (n, G), (o, G), &f).unwrap();
    assert!((zt[0] - 30.0).norm() < 1e-12, "{}", zt[0]);
    // F and H read the current of a sensing source (shorted): 1 A into n through rs to v to
    // ground; F puts 2 i into node n (from ground through the source to n) -> Z = R / (1 + 2);
    // H makes v(o) = 5 i
    let mut c = Circuit::new();
    let (n, m, o) = (c.node("n"), c.node("m"), c.node("o"));
    c.add_resistor("rs", n, m, 6.0).unwrap();
    let v = c.add_voltage_source("v", m, G, Waveform::Dc(0.0)).unwrap();
    c.add_controlled_source("f", (G, n), Controlled::Cccs { vsrc: v }, -2.0)
        .unwrap();
    c.add_resistor("ro", o, G, 1.0).unwrap();
    c.add_controlled_source("h", (o, G), Controlled::Ccvs { vsrc: v }, 5.0)
        .unwrap();
    let zz = impedances(&c, (n, G), &[(n, G), (o, G)], &f).unwrap();
    eprintln!("F/H: {:?}", zz[0]);
    assert!((zz[0][0] - 2.0).norm() < 1e-12, "{:?}", zz[0]);
    let i_rs = zz[0][0] / 6.0;
    assert!((zz[0][1] - i_rs * 5.0).norm() < 1e-12, "{:?}", zz[0]);
}

#[test]
fn errors() {
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    c.add_resistor("r", a, G, 1.0).unwrap();
    c.add_current_source("i", b, G, Waveform::Dc(1.0)).unwrap();
    assert!(matches!(
        scan::driving_point(&c, (a, G), &[0.0]),
        Err(CoreError::InvalidOption { .. })
    ));
    assert!(matches!(
        scan::driving_point(&c, (a, G), &[f64::NAN]),
        Err(CoreError::InvalidOption { .. })
    ));
    assert!(matches!(
        scan::driving_point(&c, (a, a), &[50.0]),
        Err(CoreError::InvalidOption { what: "port", .. })
    ));
    assert!(matches!(
        scan::driving_point(&Circuit::new(), (a, G), &[50.0]),
        Err(CoreError::UnknownId { .. })
    ));
    // b hangs on a current source only: singular in either solver
    for solver in [
        scan::Solver::Auto,
        scan::Solver::Dense,
        scan::Solver::Sparse,
    ] {
        assert!(matches!(
            scan::impedances_with(&c, (a, G), &[(a, G)], &[50.0], &[], solver),
            Err(CoreError::SingularAt { freq_hz }) if freq_hz == 50.0
        ));
    }
    // a closed element not of the circuit (the fourth element of another)
    let mut other = Circuit::new();
    let x = other.node("x");
    for k in 0..3 {
        other.add_resistor(&format!("r{k}"), x, G, 1.0).unwrap();
    }
    let far = other.add_resistor("r3", x, G, 1.0).unwrap();
    assert!(matches!(
        scan::impedances_with(&c, (a, G), &[(a, G)], &[50.0], &[far], scan::Solver::Auto),
        Err(CoreError::UnknownId {
            what: "element",
            ..
        })
    ));
}
