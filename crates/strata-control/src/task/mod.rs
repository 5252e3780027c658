//! Tasks: coordinates `x = f(q)`, their Jacobian `J = ∂f/∂q` and its time derivative
//! `J̇` (eq. (2)). A level of the hierarchy stacks one or more tasks.
//!
//! Built-ins: [`FramePosition`] (any subset of x, y, z of a frame; the planar TCP
//! position is the x, y subset), [`FrameOrientation`] (SO(3)), [`JointCombination`]
//! (joint-space impedance of any joint subset, and the planar orientation as the sum of
//! revolute angles), [`Manipulability`] (`sqrt(det(J Jᵀ))` of selected rows of a frame
//! Jacobian, for unilateral singularity avoidance). User tasks implement [`Task`].
//!
//! One file per task family: [`frame`] (positions and orientations of frames),
//! [`joint`] (joint combinations), [`manipulability`].

mod frame;
mod joint;
mod manipulability;

pub use frame::{FrameOrientation, FramePosition};
pub use joint::JointCombination;
pub use manipulability::Manipulability;

use crate::error::{invalid, Result};
use nalgebra::{DMatrixViewMut, Vector3, Vector6};
use strata_dynamics::{Data, Model};
/// The geometry of a task's coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Geometry {
    /// `x ∈ R^m`, velocity `ẋ = J q̇` of the same dimension.
    Euclidean,
    /// A rotation `R ∈ SO(3)` stored row-major in 9 numbers; its velocity is the
    /// angular velocity in world axes (3 numbers), `ω = J q̇`.
    Rotation,
}

/// A task of the hierarchy. `evaluate` (or `evaluate_jacobian`, when `J̇` is not needed)
/// is called once per control step after the kinematics of `data` have been updated, and
/// must not allocate. (In the rare step where a level turns out to need the `J̇` it was
/// predicted not to, `evaluate` follows `evaluate_jacobian` at the same state.)
pub trait Task: Send + std::fmt::Debug {
    /// A short name for logs.
    fn name(&self) -> &str;
    /// Velocity dimension `m` (rows of `J`).
    fn dim(&self) -> usize;
    /// Coordinate geometry.
    fn geometry(&self) -> Geometry {
        Geometry::Euclidean
    }
    /// Length of the coordinate vector (`m`, or 9 for a rotation).
    fn coord_len(&self) -> usize {
        match self.geometry() {
            Geometry::Euclidean => self.dim(),
            Geometry::Rotation => 9,
        }
    }
    /// Writes `x` (length [`coord_len`](Task::coord_len)), `J` and `J̇` (`m × n`).
    fn evaluate(
        &mut self,
        model: &Model,
        data: &Data,
        x: &mut [f64],
        jacobian: DMatrixViewMut<'_, f64>,
        jacobian_dot: DMatrixViewMut<'_, f64>,
    ) -> Result<()>;
    /// Writes `x` and `J` when the caller does not need `J̇` this step (the
    /// decoupling never reads it on a level that takes the remaining-space basis, see
    /// [`BasisKind`](crate::decoupling::BasisKind)). A task may skip computing `J̇` and
    /// leave `jacobian_dot` as it is; the default evaluates everything.
    fn evaluate_jacobian(
        &mut self,
        model: &Model,
        data: &Data,
        x: &mut [f64],
        jacobian: DMatrixViewMut<'_, f64>,
        jacobian_dot: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        self.evaluate(model, data, x, jacobian, jacobian_dot)
    }
    /// Whether `J` does not depend on the state (so `J̇ = 0`), e.g. joint tasks. The
    /// controller then takes `J` and `J̇` from the first [`evaluate`](Task::evaluate)
    /// and afterwards calls only [`coordinates`](Task::coordinates); the decoupling
    /// skips re-deriving what depends on `J` alone. A task that returns `true` must
    /// implement `coordinates`.
    fn constant_jacobian(&self) -> bool {
        false
    }
    /// Writes `x` alone, for tasks with a [constant Jacobian](Task::constant_jacobian).
    /// The default reports that the task has none.
    fn coordinates(&mut self, _model: &Model, _data: &Data, _x: &mut [f64]) -> Result<()> {
        Err(invalid(
            format!("task '{}'", self.name()),
            "declares a constant Jacobian but does not implement `coordinates`",
        ))
    }
}

/// The index of the frame `name`, as a task's parameter error otherwise.
pub(crate) fn frame(model: &Model, name: &str) -> Result<usize> {
    model
        .frame_index(name)
        .map_err(|e| invalid(format!("task frame '{name}'"), e.to_string()))
}

/// Linear part of a twist `(v, ω)`.
#[inline]
pub(crate) fn lin(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}
/// Angular part of a twist `(v, ω)`.
#[inline]
pub(crate) fn ang(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[3], v[4], v[5])
}
