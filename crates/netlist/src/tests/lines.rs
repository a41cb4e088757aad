//! Transmission lines: SPICE `T` and `O`/LTRA, `.emt line` (one conductor, three-phase, pi),
//! their probes and their bad input.

use super::*;
use emt_core::{LineMode, Probe};

fn line_model(n: &Netlist, name: &str) -> (emt_core::LineModel, bool) {
    match elem(n, name) {
        ElementKind::Line { model, pi, .. } => (model.clone(), pi.is_some()),
        k => panic!("{name} is {k:?}"),
    }
}

#[test]
fn spice_t_and_ltra_lines_read_as_ngspice_does() {
    let l = ok("t
T1 a 0 b 0 Z0=50 TD=1u
T2 a 0 c 0 zo=75 f=1meg nl=0.5
T3 a 0 d 0 Z0=100 F=10meg
O1 a 0 e 0 lmod
.model lmod LTRA R=0.03 L=0.9u C=12.7p LEN=300k nosteplimit
R1 b 0 1
R2 c 0 1
R3 d 0 1
R4 e 0 1
");
    let m = |name| line_model(&l.netlist, name).0.modes[0];
    assert_eq!(
        m("t1"),
        LineMode {
            zc: 50.0,
            tau: 1e-6,
            r: 0.0
        }
    );
    // TD = NL / F, NL = 0.25 by default
    assert!(close(m("t2").tau, 0.5e-6) && close(m("t2").zc, 75.0));
    assert!(close(m("t3").tau, 0.025e-6));
    let o = m("o1");
    assert!(close(o.zc, (0.9e-6f64 / 12.7e-12).sqrt()));
    assert!(close(o.tau, 300e3 * (0.9e-6f64 * 12.7e-12).sqrt()));
    assert!(close(o.r, 0.03 * 300e3));
    // the ignored LTRA flag is a warning
    assert!(l
        .diagnostics
        .iter()
        .any(|d| d.message.contains("LTRA flag `nosteplimit` ignored")));
}

#[test]
fn emt_lines_and_their_probes() {
    let l = ok("t
V1 s 0 1
.emt line L1 s b r=1e-5 l=1u c=10p length=1k
.emt line L3 s s s x y z r1=3e-5 l1=0.9u c1=12p r0=3e-4 l0=3u c0=8p length=100k
.emt line LP s s s u v w r1=3e-5 l1=0.9u c1=12p r0=3e-4 l0=3u c0=8p length=100k model=pi sections=4
R1 b 0 1
");
    let (m3, pi3) = line_model(&l.netlist, "l3");
    assert!(!pi3 && m3.modes.len() == 3);
    // the ground mode has the zero-sequence data, the aerial modes the positive-sequence data
    assert!(close(m3.modes[0].zc, (3e-6f64 / 8e-12).sqrt()));
    assert!(close(m3.modes[1].zc, (0.9e-6f64 / 12e-12).sqrt()));
    assert!(line_model(&l.netlist, "lp").1);
    let b = build(&l.netlist).unwrap_or_else(|e| panic!("{e}"));
    let id = |n: &str| b.element(n).unwrap_or_else(|| panic!("{n}"));
    assert_eq!(
        b.probe(&ProbeWhat::I("l1".into())),
        Ok(Probe::Current(id("l1")))
    );
    assert_eq!(
        b.probe(&ProbeWhat::I("l1.2".into())),
        Ok(Probe::LineCurrent(id("l1"), 1))
    );
    assert_eq!(
        b.probe(&ProbeWhat::I("l3.b2".into())),
        Ok(Probe::LineCurrent(id("l3"), 4))
    );
    // the pi cascade: 4 series groups, inner nodes lp.n1.1 .. lp.n3.3
    assert!(b.element("lp.z4").is_some() && b.element("lp.z5").is_none());
    assert!(b.find_node("lp.n3.2").is_some());
}

#[test]
fn a_zero_length_ltra_line_connects_its_ends() {
    // Xyce's `zero_length_rc_rg_line.cir`: LEN = 0 whatever R, L, G and C (here an RG line,
    // which emt refuses at non-zero length): 0 V sources for both conductors, the reference's
    // only when the ends' references differ; a warning names it
    let l = ok(
        "t\nV1 1 0 1\nO1 1 0 out 0 rg\n.model rg ltra r=0.05 g=20 LEN=0\n\
                O2 1 0 x y rc\n.model rc ltra r=0.05 C=20pF LEN=0\nR1 out 0 10\nR2 x y 10\n\
                R3 y 0 1\n.tran 1n 10n\n",
    );
    let src = |name: &str| match elem(&l.netlist, name) {
        ElementKind::Vsource { pos, neg, wave, .. } => {
            assert_eq!(*wave, emt_core::Waveform::Dc(0.0));
            (pos.clone(), neg.clone())
        }
        k => panic!("{k:?}"),
    };
    assert_eq!(src("o1"), ("1".into(), "out".into()));
    assert!(l.netlist.elements.iter().all(|e| e.name != "o1#ref"));
    assert_eq!(src("o2"), ("1".into(), "x".into()));
    assert_eq!(src("o2#ref"), ("0".into(), "y".into()));
    let w = located(&l.diagnostics);
    assert!(
        w.iter()
            .any(|m| m.starts_with("3:1 ") && m.contains("LEN = 0")),
        "{w:?}"
    );
    let e =
        errs("t\nV1 1 0 1\nO1 1 0 1 2 z\n.model z ltra L=1u C=1p LEN=0\nR1 2 0 1\n.tran 1n 10n\n");
    assert!(
        located(&e)
            .iter()
            .any(|m| m.starts_with("3:1 ") && m.contains("connects nothing")),
        "{e:?}"
    );
}

#[test]
fn bad_lines_are_errors_at_their_position() {
    let e = errs(
        "t
T1 a 0 b b Z0=50 TD=1u
T2 a 0 b 0 Z0=-50 TD=1u
T3 a 0 b 0 TD=1u
T4 a 0 b 0 Z0=50
T5 a 0 b 0 Z0=50 TD=1u XX=3
O1 a 0 b 0 gmod
.model gmod LTRA R=1 L=1u G=1u C=1p LEN=10
O2 a 0 b 0 nomod
O3 a 0 b 0 lmod
.model lmod LTRA R=1 C=1p LEN=10
.emt line L1 a b r=0 l=1u c=1p length=0
.emt line L2 a b r=0 l=1u c=1p length=1 model=foo
.emt line L3 a b c x y z r1=0 l1=1u c1=1p r0=0 l0=-1u c0=1p length=1
.emt line L4 a b c x y z r1=0 l1=1u c1=1p r0=0 l0=3u c0=2p length=1 model=pi
.emt line L5 a b r=0 l=1u c=1p length=1 model=pi sections=0.5
R1 a 0 1
",
    );
    let msgs = located(&e);
    let has = |s: &str| msgs.iter().any(|m| m.contains(s));
    assert!(has("2:1 port 2 of line `t1` is shorted"), "{msgs:?}");
    assert!(has("3:1 Z0 of `t2` must be positive"), "{msgs:?}");
    assert!(has("4:1 line `t3` needs `Z0=`"), "{msgs:?}");
    assert!(has("5:1 line `t4` needs `TD=`"), "{msgs:?}");
    assert!(has("6:24 unknown parameter `xx` of line `t5`"), "{msgs:?}");
    assert!(
        has("8:8 model `gmod`: G = 0.000001 is not supported"),
        "{msgs:?}"
    );
    assert!(has("unknown model `nomod`"), "{msgs:?}");
    assert!(has("model `lmod` needs `L=`"), "{msgs:?}");
    assert!(has("12:11 length of `l1` must be positive"), "{msgs:?}");
    assert!(has("`model=` of `l2` is `bergeron` or `pi`"), "{msgs:?}");
    assert!(has("14:11 `l0=` of line `l3` must be positive"), "{msgs:?}");
    assert!(
        has("15:11 line `l4`: c0 > c1 (a positive off-diagonal capacitance)"),
        "{msgs:?}"
    );
    assert!(
        has("16:11 `sections=` of `l5` must be a whole number"),
        "{msgs:?}"
    );
}

#[test]
fn phase_matrix_lines() {
    // two conductors from full matrices and from their lower triangles: the same model
    let l = ok("t
V1 s 0 1
.emt line LA s s x y rmat=3e-5,1e-5,1e-5,3e-5 lmat=1u,0.3u,0.3u,1.1u cmat=10p,-2p,-2p,11p length=10k
.emt line LB s s u w rmat=3e-5,1e-5,3e-5 lmat=1u,0.3u,1.1u cmat=10p,-2p,11p length=10k model=pi sections=3
.emt line LC s s p q lmat=1u,0.3u,1.1u cmat=10p,-2p,11p length=10k
");
    let (ma, _) = line_model(&l.netlist, "la");
    assert_eq!(ma.modes.len(), 2);
    assert!(ma
        .modes
        .iter()
        .all(|m| m.zc > 0.0 && m.tau > 0.0 && m.r > 0.0));
    let (mc, _) = line_model(&l.netlist, "lc");
    assert!(mc.modes.iter().all(|m| m.r == 0.0));
    assert!(line_model(&l.netlist, "lb").1);
    let e = errs(
        "t
V1 s 0 1
.emt line L1 s s x y rmat=1,2 lmat=1u,0,1u cmat=1p,0,1p length=1
.emt line L2 s s x y lmat=1u,2u,1u cmat=1p,0,1p length=1
.emt line L3 s s x y r=1 lmat=1u,0,1u cmat=1p,0,1p length=1
.emt line L4 s s x y l=1u c=1p length=1
.emt line L5 s s x y lmat=1u,0,1u length=1
",
    );
    let msgs = located(&e);
    let has = |s: &str| msgs.iter().any(|m| m.contains(s));
    assert!(
        has("3:11 `rmat=` of line `l1` needs 4 values (2 x 2) or 3"),
        "{msgs:?}"
    );
    assert!(
        has("4:11 line `l2`: the matrix l is not positive definite"),
        "{msgs:?}"
    );
    assert!(has("5:22 `r=` does not apply to line `l3`"), "{msgs:?}");
    assert!(
        has("6:11 line `l4` of 2 conductors needs its phase matrices"),
        "{msgs:?}"
    );
    assert!(
        has("7:11 line `l5` needs both `lmat=` and `cmat=`"),
        "{msgs:?}"
    );
}

/// Run `text` (a netlist) to `t_stop` at `dt`, recording `v(node)` of `nodes`.
fn simulate(text: &str, nodes: &[&str], dt: f64, t_stop: f64) -> Vec<Vec<f64>> {
    use emt_core::{NodeId, SimOptions, Simulation, VecSink};
    let l = ok(text);
    let b = build(&l.netlist).unwrap_or_else(|e| panic!("{e}"));
    let ids: Vec<NodeId> = nodes.iter().map(|n| b.find_node(n).unwrap()).collect();
    let mut sim = Simulation::new(b.circuit, SimOptions::new(dt)).unwrap_or_else(|e| panic!("{e}"));
    for &n in &ids {
        sim.add_probe(Probe::Voltage(n, NodeId::GROUND)).unwrap();
    }
    let mut sink = VecSink::new();
    sim.run(t_stop, &mut [], &mut sink).unwrap();
    sink.values
}

#[test]
fn untransposed_line_matches_a_converged_pi_cascade() {
    // a flat 150 km line (phase b in the middle) from its per-metre phase matrices, energised by
    // a balanced source behind 1 ohm + 50 mH (a 10 GVA network), open at the far end: the
    // Bergeron line (real lossless modal transformation, modal resistances from the diagonal)
    // against pi cascades of 100 and 200 sections of the same matrices. (Behind a resistance
    // alone the energisation is a step, and a lossless pi cascade overshoots a step by a margin
    // that does not shrink with the section count: no reference for peaks.)
    let data = "rmat=0.08m,0.05m,0.05m,0.05m,0.08m,0.05m,0.05m,0.05m,0.08m \
        lmat=1.6u,0.75u,0.6u,0.75u,1.6u,0.75u,0.6u,0.75u,1.6u \
        cmat=9.5p,-1.6p,-0.6p,-1.6p,9.8p,-1.6p,-0.6p,-1.6p,9.5p length=150k";
    let net = |model: &str| {
        format!(
            "t
.emt vsrc3 VS sa sb sc 0 vll=400k f=50 phase=30
RA sa ma 1
RB sb mb 1
RC sc mc 1
LA ma a1 50m
LB mb b1 50m
LC mc c1 50m
.emt line L a1 b1 c1 a2 b2 c2 {data} {model}
"
        )
    };
    let (dt, t_stop) = (1e-6, 20e-3);
    let far = ["a2", "b2", "c2"];
    let berg = simulate(&net(""), &far, dt, t_stop);
    let pi100 = simulate(&net("model=pi sections=100"), &far, dt, t_stop);
    let pi200 = simulate(&net("model=pi sections=200"), &far, dt, t_stop);
    let peak = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let rms_diff = |a: &[f64], b: &[f64]| {
        let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>();
        let r: f64 = b.iter().map(|y| y * y).sum::<f64>();
        (d / r).sqrt()
    };
    let mut worst_peak = 0.0f64;
    let mut worst_rms = 0.0f64;
    for k in 0..3 {
        let (pb, p200) = (peak(&berg[k]), peak(&pi200[k]));
        let conv = (peak(&pi100[k]) - p200).abs() / p200;
        let dpk = (pb - p200).abs() / p200;
        let drms = rms_diff(&berg[k], &pi200[k]);
        println!(
            "phase {}: peak Bergeron {:.1} kV, pi200 {:.1} kV ({:+.2} %; pi100 to pi200 {:.2} %), RMS difference {:.2} %",
            far[k],
            pb / 1e3,
            p200 / 1e3,
            100.0 * (pb - p200) / p200,
            100.0 * conv,
            100.0 * drms
        );
        worst_peak = worst_peak.max(dpk);
        worst_rms = worst_rms.max(drms);
    }
    assert!(
        worst_peak < 0.03,
        "peaks differ by {:.2} %",
        100.0 * worst_peak
    );
    assert!(
        worst_rms < 0.05,
        "waveforms differ by {:.2} % RMS",
        100.0 * worst_rms
    );
}

#[test]
fn the_automatic_step_takes_a_tenth_of_the_shortest_travel_time() {
    use crate::setup;
    // a 1 ns TSTEP with no TMAX over a 1 ns line: 0.1 ns, said with the line's name
    let text = "t\nV1 a 0 PULSE(0 1 0 10n 10n 1u 2u)\nR1 a b 50\nT1 b 0 c 0 Z0=50 TD=1n\n\
                R2 c 0 50\n";
    let n = ok(&format!("{text}.tran 1n 20n\n")).netlist;
    let c = crate::choose_step(&n, n.tran.as_ref().unwrap());
    assert_eq!((c.every, c.dt), (10, 1e-9 / 10.0));
    assert!(c.reason.contains("travel time of line t1"), "{}", c.reason);
    let t = setup::times(&n, None, None, setup::DEFAULT_MAX_STEPS).unwrap();
    assert!(t.note.unwrap().contains("travel time of line t1"));
    // TMAX and --dt still fix the step
    let n = ok(&format!("{text}.tran 1n 20n 0 1n\n")).netlist;
    let t = setup::times(&n, None, None, setup::DEFAULT_MAX_STEPS).unwrap();
    assert_eq!((t.dt, t.every), (1e-9, 1));
    let t = setup::times(&n, None, Some(0.5e-9), setup::DEFAULT_MAX_STEPS).unwrap();
    assert_eq!(t.dt, 0.5e-9);
    // the shortest mode of a three-phase line sets it (the aerial mode, 100 us against 147 us)
    let n = ok(
        "t\nV1 a 0 SIN(0 1 50)\n.emt line L1 a b c d e f r1=0 l1=1u c1=11.1p r0=0 l0=3u \
                c0=8p length=30k\nR1 d 0 1k\nR2 e 0 1k\nR3 f 0 1k\nR4 b 0 1k\nR5 c 0 1k\n\
                .tran 100u 1m\n",
    )
    .netlist;
    let (m, _) = line_model(&n, "l1");
    let tau = m.modes.iter().map(|m| m.tau).fold(f64::INFINITY, f64::min);
    let c = crate::choose_step(&n, n.tran.as_ref().unwrap());
    assert!(c.dt <= tau / 10.0 && c.dt > tau / 11.0, "{} {tau}", c.dt);
    // built as 4 pi sections: a 200th of a section's period 2 pi tau / 4 (tau / 127, 0.787 us)
    let n = ok(
        "t\nV1 a 0 SIN(0 1 50)\n.emt line L1 a b r=0 l=1u c=11.1p length=30k model=pi \
                sections=4\nR1 b 0 1k\n.tran 100u 1m\n",
    )
    .netlist;
    let c = crate::choose_step(&n, n.tran.as_ref().unwrap());
    assert!(
        c.reason.contains("section resonance of line l1"),
        "{}",
        c.reason
    );
    assert_eq!(c.every, 128);
}
