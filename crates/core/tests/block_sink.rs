//! Block sinks (issue 24): a sink taking its rows in blocks gets the same rows, bit for bit, as a
//! row-by-row sink, on the plain step (R, L, C, sine sources) and on the general one (a diode
//! rectifier); it stops the run, fails it at the time of its row, and a failing run hands it
//! every row before the failing step.

use emt_core::*;

const G: NodeId = NodeId::GROUND;

/// Keeps every row it gets (time, then the values), stopping or failing at a given row.
struct Blocks {
    want: usize,
    rows: Vec<f64>,
    calls: usize,
    stop_at: Option<usize>,
    fail_at: Option<usize>,
}

impl Blocks {
    fn new(want: usize) -> Self {
        Blocks {
            want,
            rows: Vec::new(),
            calls: 0,
            stop_at: None,
            fail_at: None,
        }
    }
}

impl Sink for Blocks {
    fn record(&mut self, _t: f64, _values: &[f64]) -> Result<bool, SinkError> {
        panic!("a block sink gets blocks");
    }
    fn block_rows(&self) -> usize {
        self.want
    }
    fn record_rows(&mut self, n: usize, rows: &[f64]) -> Result<bool, RowsError> {
        self.calls += 1;
        assert!(rows.len() / (n + 1) <= self.want);
        for r in rows.chunks_exact(n + 1) {
            let k = self.rows.len() / (n + 1);
            if self.fail_at == Some(k) {
                return Err(RowsError {
                    t: r[0],
                    source: SinkError::rejected("row refused"),
                });
            }
            self.rows.extend_from_slice(r);
            if self.stop_at == Some(k) {
                return Ok(false);
            }
        }
        Ok(true)
    }
}

/// The rows of a row-by-row sink in the block layout.
fn rows_of(v: &VecSink) -> Vec<f64> {
    let mut out = Vec::new();
    for (k, &t) in v.t.iter().enumerate() {
        out.push(t);
        out.extend(v.values.iter().map(|c| c[k]));
    }
    out
}

/// A sine source behind an R-L branch into a capacitor with a resistive load (the plain step).
fn rlc() -> (Circuit, Vec<Probe>) {
    let mut c = Circuit::new();
    let (s, m, o) = (c.node("s"), c.node("m"), c.node("o"));
    let w = Waveform::Sin {
        vo: 0.0,
        va: 100.0,
        freq: 50.0,
        td: 0.0,
        theta: 0.0,
        phase_deg: 30.0,
    };
    let v1 = c.add_voltage_source("V1", s, G, w).unwrap();
    c.add_resistor("R1", s, m, 1.0).unwrap();
    let l1 = c.add_inductor("L1", m, o, 1e-3, None).unwrap();
    c.add_capacitor("C1", o, G, 100e-6, None).unwrap();
    c.add_resistor("R2", o, G, 10.0).unwrap();
    let probes = vec![Probe::Voltage(o, G), Probe::Current(l1), Probe::Current(v1)];
    (c, probes)
}

/// A half-wave diode rectifier onto an R-C load (switching: the general step).
fn rectifier() -> (Circuit, Vec<Probe>) {
    let mut c = Circuit::new();
    let (s, k) = (c.node("s"), c.node("k"));
    let w = Waveform::Sin {
        vo: 0.0,
        va: 10.0,
        freq: 50.0,
        td: 0.0,
        theta: 0.0,
        phase_deg: 0.0,
    };
    c.add_voltage_source("V1", s, G, w).unwrap();
    let dm = DiodeModel {
        ron: 1e-2,
        roff: 1e6,
        vf: 0.7,
    };
    let d1 = c.add_diode("D1", s, k, dm).unwrap();
    c.add_capacitor("C1", k, G, 100e-6, None).unwrap();
    c.add_resistor("R1", k, G, 100.0).unwrap();
    (c, vec![Probe::Voltage(k, G), Probe::Current(d1)])
}

fn sim_of(c: Circuit, probes: &[Probe]) -> Simulation {
    let mut sim = Simulation::new(c, SimOptions::new(10e-6)).unwrap();
    for &p in probes {
        sim.add_probe(p).unwrap();
    }
    sim
}

#[test]
fn block_sinks_get_the_rows_of_row_sinks() {
    for (name, net) in [("rlc", rlc as fn() -> _), ("rectifier", rectifier)] {
        for want in [2, 7, 256] {
            let (c, probes) = net();
            let mut v = VecSink::new();
            let mut row = sim_of(c, &probes);
            // two runs: the second continues the first
            row.run(0.013, &mut [], &mut v).unwrap();
            row.run(0.04, &mut [], &mut v).unwrap();
            let (c, probes) = net();
            let mut b = Blocks::new(want);
            let mut blk = sim_of(c, &probes);
            blk.run(0.013, &mut [], &mut b).unwrap();
            blk.run(0.04, &mut [], &mut b).unwrap();
            let expect = rows_of(&v);
            assert_eq!(v.t.len(), 4001, "{name}");
            assert_eq!(b.rows.len(), expect.len(), "{name} {want}");
            let same = b
                .rows
                .iter()
                .zip(&expect)
                .all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(same, "{name}, {want} rows per block: values differ");
            // one call per full block and one for each run's rest
            let w = probes.len() + 1;
            let (n1, n2): (usize, usize) = (1301, 2700);
            assert_eq!(
                b.calls,
                n1.div_ceil(want) + n2.div_ceil(want),
                "{name} {want}: {} rows",
                b.rows.len() / w
            );
            assert_eq!(blk.time(), row.time());
        }
    }
}

#[test]
fn a_block_sink_stops_the_run_at_the_end_of_its_block() {
    let (c, probes) = rlc();
    let mut b = Blocks::new(16);
    b.stop_at = Some(20);
    let mut sim = sim_of(c, &probes);
    sim.run(0.01, &mut [], &mut b).unwrap();
    let w = probes.len() + 1;
    // rows 0..=20 kept; the run went on to the end of the block of row 20 (rows 16..32)
    assert_eq!(b.rows.len(), 21 * w);
    assert_eq!(b.rows[20 * w], 20.0 * 10e-6);
    assert_eq!(sim.time(), 31.0 * 10e-6);
    assert_eq!(b.calls, 2);
}

#[test]
fn a_failing_block_sink_fails_the_run_at_its_row() {
    let (c, probes) = rectifier();
    let mut b = Blocks::new(64);
    b.fail_at = Some(100);
    let mut sim = sim_of(c, &probes);
    match sim.run(0.01, &mut [], &mut b) {
        Err(SimError::Sink { t, .. }) => assert_eq!(t, 100.0 * 10e-6),
        r => panic!("{r:?}"),
    }
    assert_eq!(b.rows.len(), 100 * (probes.len() + 1));
}

/// Sets an External source to infinity from `t_bad` on.
struct Blow(ElementId, f64);
impl Controller for Blow {
    fn update(&mut self, t: f64, io: &mut ControlIo<'_>) {
        let v = if t >= self.1 { f64::INFINITY } else { 1.0 };
        io.set_source(self.0, v);
    }
}

#[test]
fn a_failing_run_hands_a_block_sink_every_row_before_the_failure() {
    let net = || {
        let mut c = Circuit::new();
        let (a, b) = (c.node("a"), c.node("b"));
        let vx = c
            .add_voltage_source("VX", a, G, Waveform::External)
            .unwrap();
        c.add_resistor("R1", a, b, 1.0).unwrap();
        c.add_capacitor("C1", b, G, 1e-6, None).unwrap();
        (c, vx, vec![Probe::Voltage(b, G)])
    };
    let (c, vx, probes) = net();
    let mut v = VecSink::new();
    let e_row = sim_of(c, &probes)
        .run(0.01, &mut [&mut Blow(vx, 0.001)], &mut v)
        .expect_err("blows up");
    let (c, vx, probes) = net();
    let mut b = Blocks::new(256);
    let e_blk = sim_of(c, &probes)
        .run(0.01, &mut [&mut Blow(vx, 0.001)], &mut b)
        .expect_err("blows up");
    assert_eq!(e_row.to_string(), e_blk.to_string());
    assert!(matches!(e_blk, SimError::NonFinite { .. }), "{e_blk}");
    assert!(v.t.len() > 90, "{} rows", v.t.len());
    let expect = rows_of(&v);
    assert_eq!(b.rows.len(), expect.len());
    assert!(b
        .rows
        .iter()
        .zip(&expect)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
}

/// With the phase profile on (the block loop with the profiler's laps), a block sink gets the rows
/// it gets without it, bit for bit, on the plain and on the general step, and steps are sampled.
#[test]
fn a_block_sink_gets_the_same_rows_with_the_phase_profile() {
    for (name, net) in [("rlc", rlc as fn() -> _), ("rectifier", rectifier)] {
        let run = |profile: bool| {
            let (c, probes) = net();
            let mut o = SimOptions::new(1e-6);
            o.profile = profile;
            let mut sim = Simulation::new(c, o).unwrap();
            for &p in &probes {
                sim.add_probe(p).unwrap();
            }
            let mut b = Blocks::new(256);
            let st = sim.run(0.02, &mut [], &mut b).unwrap();
            (st, b.rows)
        };
        let (off, rows_off) = run(false);
        let (on, rows_on) = run(true);
        assert_eq!(rows_off.len(), rows_on.len(), "{name}");
        assert_eq!(rows_off.len() % 20_001, 0, "{name}");
        let same = rows_off
            .iter()
            .zip(&rows_on)
            .all(|(x, y)| x.to_bits() == y.to_bits());
        assert!(same, "{name}: the profile changed the rows");
        assert_eq!(off.phases.sampled_steps, 0, "{name}");
        let sampled = on.phases.sampled_steps + on.phases.dropped_samples;
        assert!(sampled > 0, "{name}: no step sampled in {}", on.steps);
        assert!(on.phases.solve_ns > 0, "{name}: {:?}", on.phases);
    }
}
