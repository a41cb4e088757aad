//! The crate's error type: every failure names the offending parameter or block.

/// Errors from block construction, design and analysis.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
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
    /// A computation would exceed a stated size limit (samples of a step response...): the input
    /// is refused rather than evaluated partially.
    #[error("{what} beyond its limit: {reason}")]
    Limit {
        /// The computation.
        what: String,
        /// What it needs and the limit.
        reason: String,
    },
    /// MPC: the model matrices are inconsistent or not finite.
    #[error("MPC model: {0}")]
    MpcModel(String),
    /// MPC: a configuration value is out of range.
    #[error("MPC setting `{key}`: {message}")]
    MpcConfig {
        /// The setting's name.
        key: &'static str,
        /// What is wrong.
        message: String,
    },
    /// MPC: the steady-state Kalman filter could not be computed.
    #[error("MPC observer: {0}")]
    MpcObserver(String),
    /// MPC: the hard input constraints cannot be met from the previous input within the rate bounds.
    #[error("MPC sample {sample}: the input bounds cannot be reached from u = {u_prev:?} within the rate bounds")]
    MpcInfeasible {
        /// The sample index.
        sample: u64,
        /// The previous input.
        u_prev: Vec<f64>,
    },
    /// MPC: the QP solver failed at a sample (`source` is one of the `Qp*` variants).
    #[error("MPC sample {sample}: {source}")]
    MpcQp {
        /// The sample index.
        sample: u64,
        /// The solver's error.
        source: Box<ControlError>,
    },
    /// MPC: a measurement or set point has the wrong length or is not finite.
    #[error("MPC sample {sample}: {message}")]
    MpcInput {
        /// The sample index.
        sample: u64,
        /// What is wrong.
        message: String,
    },
    /// QP: `H` is not symmetric positive definite (the Cholesky pivot at `index` is not positive).
    #[error("the QP Hessian is not positive definite (Cholesky pivot {index} = {pivot:e})")]
    QpNotPositiveDefinite {
        /// Row of the failing pivot.
        index: usize,
        /// Its value.
        pivot: f64,
    },
    /// QP: a vector or matrix has the wrong size.
    #[error("QP dimension mismatch: {what} has length {got}, expected {expected}")]
    QpDimension {
        /// Which argument.
        what: &'static str,
        /// Its size.
        got: usize,
        /// The size required.
        expected: usize,
    },
    /// QP: the starting point violates constraint `constraint` by `violation`.
    #[error("the QP starting point violates constraint {constraint} by {violation:e}")]
    QpInfeasibleStart {
        /// Index of the most violated constraint.
        constraint: usize,
        /// By how much (`a_i'x - b_i`).
        violation: f64,
    },
    /// QP: a constraint blocks the step while as many constraints as variables are active.
    #[error(
        "the QP is degenerate: a further constraint blocks with {active} already active (conflicting bounds?)"
    )]
    QpDegenerate {
        /// Active constraints (the number of variables).
        active: usize,
    },
    /// QP: no optimum within the iteration limit (cycling on a degenerate problem).
    #[error("the QP active-set method did not converge in {iterations} iterations")]
    QpIterationLimit {
        /// Iterations made.
        iterations: usize,
    },
    /// QP: a non-finite number in the data or during the solve.
    #[error("non-finite number in the QP ({what})")]
    QpNonFinite {
        /// Where it appeared.
        what: &'static str,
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
