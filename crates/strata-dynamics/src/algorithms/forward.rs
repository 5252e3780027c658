//! Forward dynamics: eq. (1) of Dietrich et al. solved for `q̈` with the mass matrix's
//! Cholesky factor.

use super::check_vec;
use super::crba::crba;
use super::rnea::rnea_unchecked;
use crate::data::Data;
use crate::error::{DynamicsError, Result};
use crate::model::Model;
use nalgebra::DVector;
use strata_linalg::strided::{self, MatMut, MatRef};

/// Forward dynamics: `q̈ = M⁻¹ (τ − C q̇ − g)` for the state of the last kinematics
/// update, into `data.qdd` (also leaves `M` in `data.mass_matrix` and the bias torques
/// `C q̇ + g` in `data.tau`). `M` is factorised by `strata_linalg`'s allocation-free
/// Cholesky; a failing pivot `j` (M singular at this `q`, only possible for degenerate
/// models) is [`DynamicsError::SingularMassMatrix`]` { pivot: j }`, and `data.qdd` is
/// then zero.
pub fn forward_dynamics(model: &Model, data: &mut Data, tau: &DVector<f64>) -> Result<()> {
    let n = model.nv();
    check_vec("tau", tau, n)?;
    crba(model, data);
    // Bias torques with zero acceleration: C q̇ + g.
    rnea_unchecked(model, data, None);
    let chol = data.mass_cholesky.as_mut_slice();
    chol.copy_from_slice(data.mass_matrix.as_slice());
    for ((a, t), b) in data.qdd.iter_mut().zip(tau.iter()).zip(data.tau.iter()) {
        *a = t - b;
    }
    // The relative pivot threshold of `strata_linalg::cholesky`, on the contiguous kernels.
    let max_diag = (0..n).map(|i| chol[i * (n + 1)].abs()).fold(0.0, f64::max);
    let tol = n as f64 * strata_linalg::cholesky::CHOLESKY_TOL_FACTOR * max_diag;
    let solved =
        strided::cholesky_in_place(MatMut::from(&mut data.mass_cholesky), tol).and_then(|()| {
            strided::cholesky_solve_in_place(
                MatRef::from(&data.mass_cholesky),
                MatMut::from(&mut data.qdd),
            )
        });
    let result = match solved {
        Err(strata_linalg::LinalgError::NotPositiveDefinite { pivot }) => {
            Err(DynamicsError::SingularMassMatrix { pivot })
        }
        // Shapes match by construction of `Data`, so this is not expected.
        Err(e) => Err(DynamicsError::Linalg(e)),
        // Inputs were checked finite, so this is overflow of an ill-conditioned solve.
        Ok(()) if !data.qdd.iter().all(|x| x.is_finite()) => {
            Err(DynamicsError::NonFinite { what: "qdd" })
        }
        Ok(()) => Ok(()),
    };
    if result.is_err() {
        data.qdd.fill(0.0);
    }
    result
}
