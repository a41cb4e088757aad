//! Compile pass: the independent sources whose waveform corners the step damps. The trapezoidal
//! rule carries a jump of `di/dt` or `dv/dt` on as an undamped alternation (+-, every step) in a
//! storage element whose state the source forces: an inductor in a cutset of inductors and current
//! sources (a current source with no other path between its terminals than through inductors and
//! current sources), a capacitor in a loop of capacitors and voltage sources. Elsewhere the
//! network's resistance damps what a corner excites, and backward-Euler half steps there would
//! only add their first-order error (docs/models.md, "Corners of source waveforms"). Pure
//! function of the circuit; no values, no I/O.

use crate::circuit::ElementKind;
use crate::sim::dense::Uf;
use crate::{Circuit, Controlled, NlDevice};

/// Per independent source (voltage and current sources in element order, the order of the
/// engine's source list): whether its corners are damped. `auto_ground`: the nodes tied to
/// ground by the compile's auto-ground conductance.
pub(crate) fn damped_sources(c: &Circuit, auto_ground: &[usize]) -> Vec<bool> {
    let nn = c.node_names.len();
    // (1) inductors: join the nodes over every branch that is neither inductive nor a current
    // source; a current source whose terminals stay apart drives a cutset of inductors
    let mut l = Uf::new(nn);
    for &n in auto_ground {
        l.union(n, 0);
    }
    // (2) capacitors: the nodes joined by capacitors and the voltage sources without corners; a
    // voltage source with corners whose terminals are joined by them (and the other such
    // sources) closes a loop of capacitors and voltage sources
    let mut cv = Uf::new(nn);
    let mut corner_v: Vec<(usize, usize, usize)> = Vec::new(); // (source index, pos, neg)
    let mut sources: Vec<(usize, usize, bool, bool)> = Vec::new(); // (pos, neg, current, corners)
    for e in &c.elements {
        let Some((pa, pb)) = e.kind.branch_terminals() else {
            // each end of a line conducts to its reference (its surge impedance); windings,
            // coupled R-L groups and couplings are inductive: no join
            if let ElementKind::Line { ends, refs, .. } = &e.kind {
                for (end, r) in ends.iter().zip(refs) {
                    for n in end {
                        l.union(n.index(), r.index());
                    }
                }
            }
            continue;
        };
        let (p, q) = (pa.index(), pb.index());
        match &e.kind {
            // inductive and current-like (G, F, behavioural current sources): no join
            ElementKind::Inductor { .. }
            | ElementKind::SaturableInductor { .. }
            | ElementKind::Controlled {
                by: Controlled::Vccs { .. } | Controlled::Cccs { .. },
                ..
            }
            | ElementKind::Nonlinear {
                dev: NlDevice::Behavioural(_),
                ..
            } => {}
            ElementKind::CurrentSource { w, .. } => {
                let corners = w.next_corner(f64::NEG_INFINITY).is_finite();
                sources.push((p, q, true, corners));
            }
            ElementKind::Capacitor { .. } | ElementKind::Controlled { .. } => {
                // (the controlled sources left are E and H: voltage sources)
                l.union(p, q);
                cv.union(p, q);
            }
            ElementKind::VoltageSource { w, .. } => {
                l.union(p, q);
                let corners = w.next_corner(f64::NEG_INFINITY).is_finite();
                if corners {
                    corner_v.push((sources.len(), p, q));
                } else {
                    cv.union(p, q);
                }
                sources.push((p, q, false, corners));
            }
            // resistive: resistors, switches, diodes, IGBTs, junctions, arresters
            _ => {
                l.union(p, q);
            }
        }
    }
    let mut damped: Vec<bool> = sources
        .iter()
        .map(|&(p, q, current, corners)| corners && current && l.find(p) != l.find(q))
        .collect();
    for (k, &(s, p, q)) in corner_v.iter().enumerate() {
        let mut u = cv.clone();
        for &(_, p2, q2) in corner_v.iter().take(k).chain(corner_v.iter().skip(k + 1)) {
            u.union(p2, q2);
        }
        damped[s] = u.find(p) == u.find(q);
    }
    damped
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{NodeId, Waveform};

    fn ramp() -> Waveform {
        Waveform::Pwl {
            points: vec![(0.0, 0.0), (1e-3, 1.0), (2e-3, 1.0)],
            repeat_from: None,
        }
    }

    #[test]
    fn forced_inductors_and_capacitors_are_found() {
        // a current ramp into an inductor (behind a resistor): the inductor's current is the
        // source's; with a resistor across the inductor it is not
        let g = NodeId::GROUND;
        let mut c = Circuit::new();
        let (a, b) = (c.node("a"), c.node("b"));
        c.add_current_source("i1", a, g, ramp()).unwrap();
        c.add_resistor("r1", a, b, 1e-3).unwrap();
        c.add_inductor("l1", b, g, 1e-2, None).unwrap();
        assert_eq!(damped_sources(&c, &[]), [true]);
        c.add_resistor("r2", b, g, 10.0).unwrap();
        assert_eq!(damped_sources(&c, &[]), [false]);
        // a voltage ramp across a capacitor (a loop of the two) and one behind a resistor (none);
        // a DC source (no corners) is never damped
        let mut c = Circuit::new();
        let (a, b, d) = (c.node("a"), c.node("b"), c.node("d"));
        c.add_voltage_source("v1", a, g, ramp()).unwrap();
        c.add_capacitor("c1", a, g, 1e-6, None).unwrap();
        c.add_voltage_source("v2", b, g, ramp()).unwrap();
        c.add_resistor("r1", b, a, 1.0).unwrap();
        c.add_voltage_source("v3", d, g, Waveform::Dc(1.0)).unwrap();
        c.add_capacitor("c2", d, g, 1e-6, None).unwrap();
        assert_eq!(damped_sources(&c, &[]), [true, false, false]);
        // two ramps in series across a capacitor: the loop holds both
        let mut c = Circuit::new();
        let (a, b) = (c.node("a"), c.node("b"));
        c.add_voltage_source("v1", a, b, ramp()).unwrap();
        c.add_voltage_source("v2", b, g, ramp()).unwrap();
        c.add_capacitor("c1", a, g, 1e-6, None).unwrap();
        c.add_resistor("r1", b, g, 1.0).unwrap();
        assert_eq!(damped_sources(&c, &[]), [true, true]);
    }
}
