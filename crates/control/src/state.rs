//! Run state of blocks for snapshots: a block writes the values that change while it runs (not
//! its settings) into a flat `Vec<f64>` in a fixed order, and reads them back in the same order.
//! The values keep their bits (flags as 0/1, an absent value as a flag then 0). A consumer saves
//! the vector with the network's state (`emt_core::Snapshot`) and restores both.

/// A flat state being read back; [`StateReader::done`] checks that all of it was used.
#[derive(Debug)]
pub struct StateReader<'a> {
    v: &'a [f64],
    pos: usize,
}

/// The state did not have the values a block expected (another controller, or another version).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the controller state does not fit: {0}")]
pub struct StateError(pub String);

impl<'a> StateReader<'a> {
    /// Read `v` from its start.
    pub fn new(v: &'a [f64]) -> Self {
        StateReader { v, pos: 0 }
    }

    /// The next value.
    ///
    /// # Errors
    /// When the state ends.
    pub fn f64(&mut self) -> Result<f64, StateError> {
        let x = self
            .v
            .get(self.pos)
            .copied()
            .ok_or_else(|| StateError(format!("it ends after {} values", self.v.len())))?;
        self.pos += 1;
        Ok(x)
    }

    /// The next value as a flag.
    ///
    /// # Errors
    /// When the state ends.
    pub fn bool(&mut self) -> Result<bool, StateError> {
        self.f64().map(|x| x != 0.0)
    }

    /// The next `out.len()` values.
    ///
    /// # Errors
    /// When the state ends.
    pub fn fill(&mut self, out: &mut [f64]) -> Result<(), StateError> {
        for x in out {
            *x = self.f64()?;
        }
        Ok(())
    }

    /// An optional value (written by [`put_opt`]).
    ///
    /// # Errors
    /// When the state ends.
    pub fn opt(&mut self) -> Result<Option<f64>, StateError> {
        let some = self.bool()?;
        let x = self.f64()?;
        Ok(some.then_some(x))
    }

    /// A count (written as a value) no larger than `max`.
    ///
    /// # Errors
    /// When the state ends or the count is not a whole number up to `max`.
    pub fn count(&mut self, max: usize) -> Result<usize, StateError> {
        let n = self.f64()?;
        if n >= 0.0 && n.fract() == 0.0 && n <= max as f64 {
            Ok(n as usize)
        } else {
            Err(StateError(format!(
                "a count of {n} where at most {max} fit"
            )))
        }
    }

    /// Whether every value was read.
    ///
    /// # Errors
    /// When values are left over.
    pub fn done(&self) -> Result<(), StateError> {
        match self.v.len() - self.pos {
            0 => Ok(()),
            n => Err(StateError(format!("{n} values are left over"))),
        }
    }
}

/// Write an optional value (a flag, then the value or 0).
pub fn put_opt(out: &mut Vec<f64>, x: Option<f64>) {
    out.push(x.is_some() as u8 as f64);
    out.push(x.unwrap_or(0.0));
}

/// A block with run state.
pub trait Stateful {
    /// Append the run state to `out`.
    fn save_state(&self, out: &mut Vec<f64>);
    /// Read the run state written by [`Stateful::save_state`].
    ///
    /// # Errors
    /// When `r` does not hold such a state.
    fn load_state(&mut self, r: &mut StateReader<'_>) -> Result<(), StateError>;
}
