//! Controller I/O: calling the controllers every control period, their gate commands and
//! External source values, and the first controller error with its time. Does not step the
//! network; reads measurements through the probes module.

use super::Engine;
use crate::elements::{Cur, ElemRef};
use crate::{ControlIo, Controller, ElementId, SimError};

/// The first controller error of a control call: when (s) and what.
#[derive(Debug, Clone)]
pub(crate) struct ControlError {
    /// Simulated time of the command, s.
    pub t: f64,
    /// What went wrong.
    pub message: String,
}

impl Engine {
    /// Call the controllers due at this step (all of them when `first`); the first controller
    /// error of the call fails the run.
    #[inline]
    pub(crate) fn call_controllers(
        &mut self,
        controllers: &mut [&mut dyn Controller],
        first: bool,
    ) -> Result<(), SimError> {
        for c in controllers.iter_mut() {
            let p = c.period_steps().max(1) as u64;
            if first || self.step % p == 0 {
                let t = self.t;
                let mut io = ControlIo::one(self);
                c.update(t, &mut io);
            }
        }
        if let Some(ControlError { t, message }) = self.ctrl_err.take() {
            return Err(SimError::Control { t, message });
        }
        Ok(())
    }

    /// Keep the first controller error.
    fn control_error(&mut self, message: String) {
        if self.ctrl_err.is_none() {
            self.ctrl_err = Some(ControlError { t: self.t, message });
        }
    }

    /// The name of element `e` (or `#index` for an id not of the circuit).
    fn elem_name(&self, e: ElementId) -> String {
        self.elem_names
            .get(e.index())
            .cloned()
            .unwrap_or_else(|| format!("#{}", e.index()))
    }

    /// A gate command: `on` from `edge_time` (s, the present time if `None` or earlier).
    pub(crate) fn set_gate(&mut self, e: ElementId, on: bool, edge_time: Option<f64>) {
        let sw = &self.switches;
        let k = match self.elem.get(e.index()) {
            Some(ElemRef::Switch(k))
                if matches!(
                    sw.kind[*k as usize],
                    crate::elements::switch::SwKind::Gate { .. }
                ) =>
            {
                *k
            }
            Some(ElemRef::Igbt { sw, .. }) => *sw,
            _ => {
                let name = self.elem_name(e);
                self.control_error(format!(
                    "set_gate on `{name}`, which is not a gate switch or IGBT"
                ));
                return;
            }
        };
        let te = edge_time.unwrap_or(self.t).max(self.t);
        self.switches.command(k as usize, on, te);
    }

    /// The value (V or A) of a source with an External waveform, from the next step.
    pub(crate) fn set_source(&mut self, e: ElementId, value: f64) {
        let src = match self.elem.get(e.index()) {
            Some(ElemRef::Cur(Cur::Isrc { src })) => Some(*src),
            Some(ElemRef::Cur(Cur::Mna(br))) => {
                self.mna.iter().find(|m| m.row == *br).map(|m| m.src)
            }
            Some(ElemRef::KnownSrc { node, .. }) => self
                .known
                .list
                .iter()
                .find(|k| k.node == *node)
                .map(|k| k.src),
            Some(ElemRef::OffSrc { k }) => Some(self.supernodes.members[*k as usize].src),
            _ => None,
        };
        match src {
            Some(s) if self.sources.ext[s as usize] => self.sources.val[s as usize] = value,
            _ => {
                let name = self.elem_name(e);
                self.control_error(format!(
                    "set_source on `{name}`, which is not a source with an External waveform"
                ));
            }
        }
    }
}
