//! How a netlist run starts: from the elements' initial conditions (SPICE's `UIC`), from the
//! periodic steady state of the sources, or from the DC operating point (SPICE's start of a
//! `.tran` without `UIC`); [`Init::Auto`] gives each netlist what SPICE means by it.

use super::{core_error, Prepared, SetupError};
use crate::Netlist;
use emt_core::scan::OpStats;
use std::path::Path;

/// How a run starts (`emt sim --init`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Init {
    /// What the netlist means as SPICE reads it: the DC operating point for a `.tran` without
    /// `UIC`, the initial conditions for a `.tran` with `UIC` (or no `.tran`).
    Auto,
    /// From the elements' initial conditions (zero unless given): SPICE's `UIC`.
    Rest,
    /// From the periodic steady state of the sources.
    Steady,
    /// From the DC operating point.
    Op,
}

impl Init {
    /// `Auto` resolved for `nl`; the others as they are.
    pub fn resolve(self, nl: &Netlist) -> Init {
        match self {
            Init::Auto if nl.tran.as_ref().is_some_and(|t| !t.uic) => Init::Op,
            Init::Auto => Init::Rest,
            x => x,
        }
    }
}

/// The start a run got.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Started {
    /// From the initial conditions.
    Rest,
    /// From the periodic steady state.
    Steady,
    /// From the DC operating point, found as stated.
    Op(OpStats),
}

impl Prepared {
    /// Start as `init` says (resolved for `nl`, read from `file`). Call before the run.
    ///
    /// # Errors
    /// As [`Prepared::start_steady`] and [`Prepared::start_op`].
    pub fn start(&mut self, nl: &Netlist, file: &Path, init: Init) -> Result<Started, SetupError> {
        match init.resolve(nl) {
            Init::Rest | Init::Auto => Ok(Started::Rest),
            Init::Steady => self.start_steady(nl, file).map(|()| Started::Steady),
            Init::Op => self.start_op(nl, file).map(Started::Op),
        }
    }

    /// Start from the DC operating point (`emt sim --init op`, the default for a `.tran` without
    /// `UIC`), with what the netlist's own controller sets at t = 0 and the `.ic` node voltages
    /// held during the solution (as ngspice without `UIC`). The elements' `IC=` are not used
    /// (as ngspice without `UIC`).
    ///
    /// # Errors
    /// [`SetupError::Core`] with the element's file:line:col (or the file, for a node) when the
    /// operating point cannot be found (`emt_core::CoreError::OperatingPoint`).
    pub fn start_op(&mut self, nl: &Netlist, file: &Path) -> Result<OpStats, SetupError> {
        let (closed, inits) = match &self.control {
            Some(c) => (c.closed_at_start().to_vec(), c.initial_values().to_vec()),
            None => (Vec::new(), Vec::new()),
        };
        let circuit = self.sim.circuit();
        let forced: Vec<_> = nl
            .ic
            .iter()
            .filter_map(|(n, v)| circuit.find_node(n).map(|id| (id, *v)))
            .collect();
        self.sim
            .start_op_with(&closed, &inits, &forced)
            .map_err(|e| core_error(nl, file, e))
    }
}
