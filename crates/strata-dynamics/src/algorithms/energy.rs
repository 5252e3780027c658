//! Kinetic and potential energy of the state of the last kinematics update.

use crate::data::Data;
use crate::model::Model;

/// Kinetic energy `½ q̇ᵀ M q̇` of the last kinematics update.
pub fn kinetic_energy(model: &Model, data: &Data) -> f64 {
    (0..model.nbodies())
        .map(|i| data.inertia_world[i].kinetic_energy(&data.velocity[i]))
        .sum()
}

/// Potential energy of gravity, `−Σ m_i gᵀ c_i` (zero at the world origin height).
pub fn potential_energy(model: &Model, data: &Data) -> f64 {
    let g = model.gravity();
    -(0..model.nbodies())
        .map(|i| g.dot(&data.inertia_world[i].first_moment))
        .sum::<f64>()
}
