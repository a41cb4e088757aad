//! The MPC's discrete state-space model: a model given directly or the zero-order-hold discretisation
//! of a continuous one. Pure linear algebra on the model's matrices; knows nothing of the controller.

use crate::ControlError;
use nalgebra::DMatrix;

/// A discrete-time state-space model `x[k+1] = A x[k] + B u[k]`, `y[k] = C x[k]` with sample time `ts`.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// State matrix (nx x nx).
    pub a: DMatrix<f64>,
    /// Input matrix (nx x nu).
    pub b: DMatrix<f64>,
    /// Output matrix (ny x nx).
    pub c: DMatrix<f64>,
    /// Sample time in s.
    pub ts: f64,
}

impl StateSpace {
    /// A discrete model given directly.
    pub fn discrete(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        ts: f64,
    ) -> Result<Self, ControlError> {
        let nx = a.nrows();
        if nx == 0 || a.ncols() != nx {
            return Err(ControlError::MpcModel(format!(
                "A must be square and non-empty, got {}x{}",
                a.nrows(),
                a.ncols()
            )));
        }
        if b.nrows() != nx || b.ncols() == 0 {
            return Err(ControlError::MpcModel(format!(
                "B must have {nx} rows and at least one column, got {}x{}",
                b.nrows(),
                b.ncols()
            )));
        }
        if c.ncols() != nx || c.nrows() == 0 {
            return Err(ControlError::MpcModel(format!(
                "C must have {nx} columns and at least one row, got {}x{}",
                c.nrows(),
                c.ncols()
            )));
        }
        if !(ts.is_finite() && ts > 0.0) {
            return Err(ControlError::MpcModel(format!(
                "sample time must be positive, got {ts}"
            )));
        }
        if a.iter()
            .chain(b.iter())
            .chain(c.iter())
            .any(|v| !v.is_finite())
        {
            return Err(ControlError::MpcModel(
                "non-finite entry in A, B or C".into(),
            ));
        }
        Ok(StateSpace { a, b, c, ts })
    }

    /// The zero-order-hold discretisation at `ts` (s) of the continuous model `dx/dt = A x + B u`,
    /// `y = C x`: `Ad = e^(A ts)`, `Bd = int_0^ts e^(A s) ds B`, from the exponential of the block matrix
    /// `[[A, B], [0, 0]] ts`.
    pub fn zoh(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        c: &DMatrix<f64>,
        ts: f64,
    ) -> Result<Self, ControlError> {
        // validate shapes with a placeholder discrete model first
        StateSpace::discrete(a.clone(), b.clone(), c.clone(), ts)?;
        let (nx, nu) = (a.nrows(), b.ncols());
        let mut m = DMatrix::<f64>::zeros(nx + nu, nx + nu);
        m.view_mut((0, 0), (nx, nx)).copy_from(&(a * ts));
        m.view_mut((0, nx), (nx, nu)).copy_from(&(b * ts));
        let e = m.exp();
        StateSpace::discrete(
            e.view((0, 0), (nx, nx)).into_owned(),
            e.view((0, nx), (nx, nu)).into_owned(),
            c.clone(),
            ts,
        )
    }

    /// Number of states.
    pub fn nx(&self) -> usize {
        self.a.nrows()
    }
    /// Number of inputs.
    pub fn nu(&self) -> usize {
        self.b.ncols()
    }
    /// Number of outputs.
    pub fn ny(&self) -> usize {
        self.c.nrows()
    }
}
