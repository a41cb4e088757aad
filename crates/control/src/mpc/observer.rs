//! The MPC's observer: the steady-state Kalman gain of the model augmented with an integrating output
//! disturbance. Design-time only (run once by `Mpc::new`); holds no state.

use super::{ObserverWeights, StateSpace};
use crate::ControlError;
use nalgebra::DMatrix;

/// Steady-state Kalman gain (filter form, `z+ = z- + K (y - C z-)`) of the model augmented with an
/// integrating output disturbance, from the discrete Riccati equation iterated to convergence.
pub(super) fn kalman_gain(
    model: &StateSpace,
    w: ObserverWeights,
) -> Result<DMatrix<f64>, ControlError> {
    let (nx, ny) = (model.nx(), model.ny());
    let nz = nx + ny;
    let mut az = DMatrix::<f64>::identity(nz, nz);
    az.view_mut((0, 0), (nx, nx)).copy_from(&model.a);
    let mut cz = DMatrix::<f64>::zeros(ny, nz);
    cz.view_mut((0, 0), (ny, nx)).copy_from(&model.c);
    cz.view_mut((0, nx), (ny, ny))
        .copy_from(&DMatrix::identity(ny, ny));
    let q = DMatrix::from_fn(nz, nz, |i, j| {
        if i != j {
            0.0
        } else if i < nx {
            w.process
        } else {
            w.disturbance
        }
    });
    let r = DMatrix::<f64>::identity(ny, ny) * w.measurement;
    let mut p = q.clone();
    for _ in 0..200_000 {
        let s = &cz * &p * cz.transpose() + &r;
        let s_inv = s
            .try_inverse()
            .ok_or_else(|| ControlError::MpcObserver("innovation covariance is singular".into()))?;
        let k = &p * cz.transpose() * &s_inv;
        let p_post = &p - &k * &cz * &p;
        let p_next = &az * &p_post * az.transpose() + &q;
        let delta = (&p_next - &p).amax();
        let scale = p_next.amax().max(1e-300);
        p = p_next;
        if !delta.is_finite() {
            return Err(ControlError::MpcObserver(
                "the Riccati iteration diverged (is the model detectable?)".into(),
            ));
        }
        if delta <= 1e-13 * scale {
            let s = &cz * &p * cz.transpose() + &r;
            let s_inv = s.try_inverse().ok_or_else(|| {
                ControlError::MpcObserver("innovation covariance is singular".into())
            })?;
            return Ok(&p * cz.transpose() * s_inv);
        }
    }
    Err(ControlError::MpcObserver("the Riccati iteration did not converge (an eigenvalue of A at 1 makes the disturbance unobservable)".into()))
}
