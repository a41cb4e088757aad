//! The DC operating-point start (SPICE's start of a `.tran` without `UIC`): the operating point
//! ([`OperatingPoint`], `scan/dc_op.rs`) written into the state at t = 0 as the steady start
//! writes a 0 Hz steady state (inductor, winding and line currents, capacitor voltages, node
//! voltages, the lines' past waves), and in addition the conduction states of the diodes and
//! threshold switches, the saturable inductors' segments and currents, and the nonlinear devices'
//! voltages and currents (the first step's Newton guess) and charges.

use super::api::Simulation;
use super::init::InWhole;
use super::partition::Net;
use super::Engine;
use crate::elements::{Cur, ElemRef};
use crate::scan::{OpStats, OperatingPoint};
use crate::{CoreError, ElementId, ElementKind, NodeId};

impl Engine {
    /// Write the operating point `op` of `map.whole` into the state at t = 0 of this engine
    /// (built from the whole or from a part of it, as `map` says). Call before the first step.
    pub(crate) fn start_op(
        &mut self,
        map: &InWhole<'_>,
        op: &OperatingPoint,
    ) -> Result<(), CoreError> {
        self.start_steady(map, &op.ss)?;
        for ei in 0..self.elem.len() {
            let we = map.elem[ei].index();
            match (&map.whole.elements[we].kind, &self.elem[ei]) {
                (
                    ElementKind::Diode { .. }
                    | ElementKind::VoltageSwitch { .. }
                    | ElementKind::CurrentSwitch { .. },
                    ElemRef::Switch(k),
                ) => {
                    let on = op.diode_on[we] || op.switch_on[we];
                    self.switches.set_state(*k as usize, on);
                }
                (ElementKind::IgbtDiode { .. }, ElemRef::Igbt { d, .. }) => {
                    self.switches.set_state(*d as usize, op.diode_on[we]);
                }
                (ElementKind::SaturableInductor { .. }, ElemRef::Cur(Cur::Sat(k))) => {
                    let i = op.ss.branch_current(we, 0, 0.0);
                    let k = *k as usize;
                    self.sat.start_at_current(k, i);
                    self.cur.sat_i[k] = i;
                    self.cur.sat_v[k] = 0.0;
                }
                (ElementKind::Nonlinear { a, b, .. }, ElemRef::Cur(Cur::Nl(k))) => {
                    let k = *k as usize;
                    let v = op.ss.voltage(*a, 0.0) - op.ss.voltage(*b, 0.0);
                    self.cur.nl_v[k] = v;
                    self.cur.nl_i[k] = self.nl.dev.current_at(k, v, &self.cur.x);
                    if !self.cur.nl_q.is_empty() {
                        // the charge at the operating point, no charge current
                        self.cur.nl_q[k] = self.nl.dev.charge_at(k, v);
                        self.cur.nl_iq[k] = 0.0;
                    }
                }
                _ => {}
            }
        }
        self.cur.ih_ok = false;
        self.ensure_factor()
            .map_err(|super::StepErr::Singular(nodes)| CoreError::Singular { nodes })
    }
}

impl Simulation {
    /// Start from the DC operating point (SPICE's start of a `.tran` without `UIC`): every
    /// source at its t = 0 value, capacitors open, inductors and windings shorted, the diodes and
    /// threshold switches in a consistent conduction state, the nonlinear devices solved by
    /// Newton's method; written into the state at t = 0. Call before the first step.
    ///
    /// `closed`: the gate switches and IGBTs conducting at t = 0; `external`: the
    /// controller-set sources' values at t = 0; `forced`: node voltages held during the solution
    /// (ngspice's `.ic` without `UIC`), then released.
    ///
    /// # Errors
    /// [`CoreError::OperatingPoint`] naming the node or element that prevents it,
    /// [`CoreError::Singular`], or a simulation that has already advanced. A network split at
    /// its lines gets the whole network's operating point, each part its share (node voltages,
    /// element states, both ends' waves of each cut line).
    pub fn start_op_with(
        &mut self,
        closed: &[ElementId],
        external: &[(ElementId, f64)],
        forced: &[(NodeId, f64)],
    ) -> Result<OpStats, CoreError> {
        let (net, c) = self.net_and_circuit();
        let op = OperatingPoint::solve(c, closed, external, forced)?;
        match net {
            Net::One(e) => e.start_op(&InWhole::identity(c), &op)?,
            // the whole network's operating point, each part's share written into its engine
            Net::Many(m) => {
                let maps = m.in_whole(c);
                for (e, map) in m.engines.iter_mut().zip(&maps) {
                    e.start_op(map, &op)?;
                }
            }
        }
        Ok(op.stats)
    }

    /// [`Simulation::start_op_with`] without controllers or forced nodes.
    ///
    /// # Errors
    /// As [`Simulation::start_op_with`].
    pub fn start_op(&mut self) -> Result<OpStats, CoreError> {
        self.start_op_with(&[], &[], &[])
    }
}
