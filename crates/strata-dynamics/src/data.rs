//! The per-evaluation workspace (Pinocchio's `Data`): everything an algorithm writes,
//! allocated once by [`Data::new`] so that evaluations allocate nothing.

use crate::model::Model;
use crate::spatial::{CoriolisFactor, SpatialInertia, Transform};
use nalgebra::{DMatrix, DVector, Vector6};

/// Preallocated results and intermediate quantities for one [`Model`].
///
/// Call [`update_kinematics`](crate::update_kinematics) with `(q, q̇)` first; the other
/// algorithms read the kinematic quantities it stores.
#[derive(Clone, Debug)]
pub struct Data {
    /// World placement of every body frame.
    pub(crate) body_placement: Vec<Transform>,
    /// Joint motion subspace `S_i` in world coordinates (motion at the world origin).
    pub(crate) motion_subspace: Vec<Vector6<f64>>,
    /// Its time derivative `Ṡ_i = v_i × S_i`.
    pub(crate) motion_subspace_dot: Vec<Vector6<f64>>,
    /// World spatial velocity of every body.
    pub(crate) velocity: Vec<Vector6<f64>>,
    /// Body inertias in world coordinates.
    pub(crate) inertia_world: Vec<SpatialInertia>,
    /// Composite (subtree) inertias in world coordinates.
    pub(crate) composite: Vec<SpatialInertia>,
    /// Composite Coriolis factors `B` of the subtrees.
    pub(crate) composite_factor: Vec<CoriolisFactor>,
    /// Scratch spatial vectors (accelerations, forces).
    pub(crate) acc: Vec<Vector6<f64>>,
    pub(crate) force: Vec<Vector6<f64>>,
    /// Joint positions and velocities of the last kinematics update.
    pub(crate) q: DVector<f64>,
    pub(crate) qd: DVector<f64>,
    /// Mass matrix `M(q)` (written by [`crba`](crate::crba)).
    pub mass_matrix: DMatrix<f64>,
    /// Coriolis matrix `C(q, q̇)` with `Ṁ = C + Cᵀ` (written by
    /// [`coriolis_matrix`](crate::coriolis_matrix)).
    pub coriolis_matrix: DMatrix<f64>,
    /// `Ṁ(q, q̇)` (written by [`mass_matrix_derivative`](crate::mass_matrix_derivative)).
    pub mass_matrix_dot: DMatrix<f64>,
    /// Generalized gravity `g(q)` (written by [`gravity_torque`](crate::gravity_torque)).
    pub gravity_torque: DVector<f64>,
    /// Joint torques of inverse dynamics (written by [`rnea`](crate::rnea)).
    pub tau: DVector<f64>,
    /// Joint accelerations of forward dynamics (written by
    /// [`forward_dynamics`](crate::forward_dynamics)).
    pub qdd: DVector<f64>,
    /// Cholesky factor of `M` used by forward dynamics.
    pub(crate) mass_cholesky: DMatrix<f64>,
    /// With mimic joints, the algorithms' results per body (one column per moving
    /// joint) before they are reduced to the coordinates of `q`; empty otherwise.
    pub(crate) ext: Extended,
}

/// Per-body (unreduced) `M`, `C`, `g` and RNEA torques of a model with mimic joints:
/// with `G` the map from `q̇` to the joint velocities of all moving joints, the model's
/// own are `Gᵀ M G`, `Gᵀ C G`, `Gᵀ g`, `Gᵀ τ`.
#[derive(Clone, Debug)]
pub(crate) struct Extended {
    pub(crate) mass_matrix: DMatrix<f64>,
    pub(crate) coriolis_matrix: DMatrix<f64>,
    pub(crate) gravity_torque: DVector<f64>,
    pub(crate) tau: DVector<f64>,
}

impl Data {
    /// Allocates the workspace for `model`.
    pub fn new(model: &Model) -> Data {
        let n = model.nv();
        let nb = model.nbodies();
        let ne = if model.has_mimic() { nb } else { 0 };
        Data {
            body_placement: vec![Transform::identity(); nb],
            motion_subspace: vec![Vector6::zeros(); nb],
            motion_subspace_dot: vec![Vector6::zeros(); nb],
            velocity: vec![Vector6::zeros(); nb],
            inertia_world: vec![SpatialInertia::zero(); nb],
            composite: vec![SpatialInertia::zero(); nb],
            composite_factor: vec![CoriolisFactor::default(); nb],
            acc: vec![Vector6::zeros(); nb],
            force: vec![Vector6::zeros(); nb],
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            mass_matrix: DMatrix::zeros(n, n),
            coriolis_matrix: DMatrix::zeros(n, n),
            mass_matrix_dot: DMatrix::zeros(n, n),
            gravity_torque: DVector::zeros(n),
            tau: DVector::zeros(n),
            qdd: DVector::zeros(n),
            mass_cholesky: DMatrix::zeros(n, n),
            ext: Extended {
                mass_matrix: DMatrix::zeros(ne, ne),
                coriolis_matrix: DMatrix::zeros(ne, ne),
                gravity_torque: DVector::zeros(ne),
                tau: DVector::zeros(ne),
            },
        }
    }

    /// World placement of body `i` (after [`update_kinematics`](crate::update_kinematics)).
    pub fn body_placement(&self, i: usize) -> &Transform {
        &self.body_placement[i]
    }

    /// World spatial velocity of body `i`: linear part is the velocity of the point at the
    /// world origin moving with the body, angular part the body's angular velocity.
    pub fn body_velocity(&self, i: usize) -> &Vector6<f64> {
        &self.velocity[i]
    }

    /// Motion subspace (joint axis twist) `S_i` of the joint of body `i` in world
    /// coordinates, taken at the world origin: `v_i = v_parent + S_i q̇_i` with `q̇_i` the
    /// joint's velocity (`multiplier · q̇[dof]` for a mimic joint, see [`Body`]).
    ///
    /// [`Body`]: crate::Body
    pub fn motion_subspace(&self, i: usize) -> &Vector6<f64> {
        &self.motion_subspace[i]
    }

    /// Time derivative `Ṡ_i = v_i × S_i` of [`Self::motion_subspace`].
    pub fn motion_subspace_dot(&self, i: usize) -> &Vector6<f64> {
        &self.motion_subspace_dot[i]
    }

    /// Joint positions of the last kinematics update.
    pub fn q(&self) -> &DVector<f64> {
        &self.q
    }

    /// Joint velocities of the last kinematics update.
    pub fn qd(&self) -> &DVector<f64> {
        &self.qd
    }
}
