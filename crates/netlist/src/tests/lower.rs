//! Lowering to `emt-core`: names, probes, core rejections and the netlist controller.

use super::*;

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
