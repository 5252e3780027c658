//! The damping `D_i` of a level applied to a velocity: the given matrix, or the modal
//! design `D = 2ζ (Λ # K)` for a damping ratio, redesigned every step from the level's
//! task inertia (warm-started, fixed cost; see [`strata_linalg::modal`]).

use super::level::LevelState;
use crate::error::Result;
use nalgebra::DMatrix;
use strata_linalg::strided::{self, MatMut, MatRef};
use strata_linalg::Op;

/// The velocity [`LevelState::apply_damping`] multiplies.
#[derive(Clone, Copy)]
pub(crate) enum Which {
    /// `κ_i`.
    Kappa,
    /// `x̂̇_i` (`ẋ_i` on levels without tank dynamics).
    XHatDot,
}

impl LevelState {
    /// `tmp_m = γ D_i y` for `y` = `κ_i` or `x̂̇_i` (`γ` the port guard's scale).
    pub(crate) fn apply_damping(&mut self, which: Which) -> Result<()> {
        let y = match which {
            Which::Kappa => &self.kappa,
            Which::XHatDot => &self.x_hat_dot,
        };
        if self.damping_ratio.is_some() {
            self.damping_design
                .apply(y.as_slice(), self.tmp_m.as_mut_slice())?;
        } else {
            mat_vec(&self.damping, y.as_slice(), self.tmp_m.as_mut_slice())?;
        }
        if self.port_scale != 1.0 {
            for t in self.tmp_m.iter_mut() {
                *t *= self.port_scale;
            }
        }
        Ok(())
    }
}

/// `y = A x`.
pub(crate) fn mat_vec(a: &DMatrix<f64>, x: &[f64], y: &mut [f64]) -> Result<()> {
    strided::gemm(
        1.0,
        MatRef::from(a),
        Op::N,
        MatRef::from(x),
        Op::N,
        0.0,
        MatMut::from(y),
    )
    .map_err(Into::into)
}
