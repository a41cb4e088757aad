//! The netlist's own controller: drives `.emt igbt ... ctrl=` gates from their control voltage, sets
//! the `init=` values of `.emt vext`/`iext` sources and closes `.emt switch ... closed` at t = 0.
//! Runs inside the simulation; builds nothing.

use emt_core::{ControlIo, Controller, ElementId, NodeId};

/// Drives `.emt igbt ... ctrl=cp,cn` gates from their control voltage (comparator with hysteresis,
/// evaluated every step, acting from the next step), sets the `init=` values of `.emt vext`/`iext`
/// sources and closes the `.emt switch ... closed` switches at t = 0 (from the first step on).
#[derive(Debug, Clone, Default)]
pub struct NetlistControl {
    /// The netlist-gated IGBTs.
    pub(super) gates: Vec<Gate>,
    /// Controller-set sources and their initial values (V or A).
    pub(super) inits: Vec<(ElementId, f64)>,
    /// Gate switches closed at t = 0.
    pub(super) closed: Vec<ElementId>,
    /// Whether the first step (initial values, closed switches) was done.
    started: bool,
}

/// One netlist-gated IGBT: a comparator with hysteresis on its control voltage.
#[derive(Debug, Clone)]
pub(super) struct Gate {
    /// The IGBT.
    pub(super) id: ElementId,
    /// Control node +.
    pub(super) cp: NodeId,
    /// Control node -.
    pub(super) cn: NodeId,
    /// Threshold, V.
    pub(super) vt: f64,
    /// Hysteresis half-width, V.
    pub(super) vh: f64,
    /// Current gate state.
    pub(super) on: bool,
}

impl NetlistControl {
    /// Whether there is anything to drive (otherwise the controller need not be passed to `run`).
    pub fn is_needed(&self) -> bool {
        !self.gates.is_empty() || !self.inits.is_empty() || !self.closed.is_empty()
    }
}

impl NetlistControl {
    /// The gate switches it closes at t = 0 (`.emt switch ... closed`).
    pub fn closed_at_start(&self) -> &[ElementId] {
        &self.closed
    }

    /// Its run state for a snapshot: whether it has started, then each gate's state.
    pub fn state(&self) -> Vec<bool> {
        std::iter::once(self.started)
            .chain(self.gates.iter().map(|g| g.on))
            .collect()
    }

    /// Restore [`NetlistControl::state`]; false when `s` is not a state of this controller.
    pub fn set_state(&mut self, s: &[bool]) -> bool {
        if s.len() != 1 + self.gates.len() {
            return false;
        }
        self.started = s[0];
        for (g, &on) in self.gates.iter_mut().zip(&s[1..]) {
            g.on = on;
        }
        true
    }

    /// The controller-set sources and the values it gives them at t = 0 (`init=`).
    pub fn initial_values(&self) -> &[(ElementId, f64)] {
        &self.inits
    }
}

impl Controller for NetlistControl {
    fn update(&mut self, _t: f64, io: &mut ControlIo<'_>) {
        if !self.started {
            self.started = true;
            for &(id, v) in &self.inits {
                io.set_source(id, v);
            }
            for &id in &self.closed {
                io.set_gate(id, true, None);
            }
        }
        for g in &mut self.gates {
            let v = io.voltage(g.cp, g.cn);
            let on = if g.on {
                v >= g.vt - g.vh
            } else {
                v > g.vt + g.vh
            };
            if on != g.on {
                g.on = on;
                io.set_gate(g.id, on, None);
            }
        }
    }
}
