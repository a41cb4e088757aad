//! The crate's error type: every failure names the offending parameter or block.

/// Errors from block construction, design and analysis.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum ControlError {
    /// A parameter is out of its valid range (e.g. `lambda <= 0`, `ts <= 0`).
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name as the user spells it.
        name: String,
        /// The offending value.
        value: f64,
        /// Why it is invalid.
        reason: String,
    },
    /// A polynomial or transfer function is unusable (empty, all-zero denominator, non-proper...).
    #[error("invalid transfer function {what}: {reason}")]
    InvalidTf {
        /// Which transfer function (e.g. "plant", "controller").
        what: String,
        /// Why.
        reason: String,
    },
    /// The plant is unstable where the method needs a stable one (IMC).
    #[error("plant is unstable (pole at {re} + {im}j); {method} needs a stable plant")]
    UnstablePlant {
        /// Real part of the offending pole (1/s).
        re: f64,
        /// Imaginary part (rad/s).
        im: f64,
        /// The design method.
        method: String,
    },
    /// A case-file controller description is wrong (unknown block, bad wire, wrong arity).
    #[error("controller `{block}`: {reason}")]
    Spec {
        /// Block name in the case file.
        block: String,
        /// What is wrong.
        reason: String,
    },
    /// A numerical routine failed (eigenvalues did not converge, response never settles...).
    #[error("numerical failure in {what}: {reason}")]
    Numerical {
        /// The routine.
        what: String,
        /// Details.
        reason: String,
    },
}

impl ControlError {
    /// Shorthand for [`ControlError::InvalidParameter`].
    pub fn param(name: &str, value: f64, reason: impl Into<String>) -> Self {
        ControlError::InvalidParameter {
            name: name.to_string(),
            value,
            reason: reason.into(),
        }
    }
    /// Shorthand for [`ControlError::InvalidTf`].
    pub fn tf(what: &str, reason: impl Into<String>) -> Self {
        ControlError::InvalidTf {
            what: what.to_string(),
            reason: reason.into(),
        }
    }
}

/// Check that a sample period is finite and positive.
pub(crate) fn check_ts(ts: f64) -> Result<(), ControlError> {
    if ts.is_finite() && ts > 0.0 {
        Ok(())
    } else {
        Err(ControlError::param(
            "ts",
            ts,
            "sample period must be finite and > 0 s",
        ))
    }
}

/// Check that a value is finite (and, if `positive`, > 0).
pub(crate) fn check_pos(name: &str, v: f64) -> Result<(), ControlError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ControlError::param(name, v, "must be finite and > 0"))
    }
}

/// Check that a value is finite and >= 0.
pub(crate) fn check_nonneg(name: &str, v: f64) -> Result<(), ControlError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ControlError::param(name, v, "must be finite and >= 0"))
    }
}
