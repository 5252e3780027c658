//! The dynamics algorithms. Each takes the immutable [`Model`] and writes into the
//! preallocated [`Data`]; none allocates. Quantities are propagated in world
//! coordinates (see [`spatial`](crate::spatial)).
//!
//! Typical use per control cycle:
//! ```
//! use strata_dynamics::{builtin, Data, update_kinematics, crba, coriolis_matrix, gravity_torque};
//! use nalgebra::DVector;
//! let model = builtin::paper_planar6();
//! let mut data = Data::new(&model);
//! let q = DVector::from_vec(builtin::PAPER_PLANAR6_Q0.to_vec());
//! let qd = DVector::from_element(6, 0.1);
//! update_kinematics(&model, &mut data, &q, &qd).unwrap();
//! crba(&model, &mut data);
//! coriolis_matrix(&model, &mut data);
//! gravity_torque(&model, &mut data);
//! assert!(data.mass_matrix[(0, 0)] > 0.0);
//! ```

mod bundle;
mod coriolis;
mod crba;
mod energy;
mod forward;
mod jacobians;
mod kinematics;
mod reduce;
mod rnea;

pub use bundle::compute_all_terms;
pub use coriolis::{coriolis_matrix, mass_matrix_derivative};
pub use crba::crba;
pub use energy::{kinetic_energy, potential_energy};
pub use forward::forward_dynamics;
pub use jacobians::{
    frame_jacobian, frame_jacobian_dot, point_jacobian_column, point_jacobian_column_dot,
    ReferenceFrame,
};
pub use kinematics::{frame_placement, frame_velocity, update_kinematics};
pub use rnea::{gravity_torque, rnea};

use crate::error::{DynamicsError, Result};
use nalgebra::DVector;

/// Rejects a vector argument of the wrong length or with a non-finite entry.
fn check_vec(what: &'static str, v: &DVector<f64>, n: usize) -> Result<()> {
    if v.len() != n {
        return Err(DynamicsError::Dimension {
            what,
            expected: n,
            got: v.len(),
        });
    }
    if !v.iter().all(|x| x.is_finite()) {
        return Err(DynamicsError::NonFinite { what });
    }
    Ok(())
}
