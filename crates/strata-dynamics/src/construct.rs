//! The public constructors of [`Model`]: a description is compiled by the model module,
//! then checked with the dynamics algorithms (a model whose mass matrix is singular at
//! `q = 0` is rejected). This module sits above both, so the model itself depends on no
//! algorithm.

use crate::algorithms::{crba, update_kinematics};
use crate::data::Data;
use crate::description::RobotDescription;
use crate::error::{DynamicsError, Result};
use crate::model::{invalid, Model};
use crate::urdf;
use nalgebra::DVector;

impl Model {
    /// Compiles a description into a model (no joints locked).
    pub fn from_description(desc: &RobotDescription) -> Result<Model> {
        Self::from_description_with_locks(desc, &[])
    }

    /// Compiles a description into a model with the named joints locked at the given
    /// positions (a reduced model, like Pinocchio's `buildReducedModel`): a locked joint
    /// becomes a fixed joint whose placement includes its motion at that position.
    ///
    /// Mimic joints move with their source joint and are not coordinates of `q` (as
    /// Pinocchio's URDF parser with `mimic=True`). Locking a source locks its followers
    /// where it puts them; locking a follower whose source is free is a
    /// [`DynamicsError::LockedFollower`] (a follower may be listed with its source if at
    /// the position the source gives it).
    pub fn from_description_with_locks(
        desc: &RobotDescription,
        locks: &[(String, f64)],
    ) -> Result<Model> {
        let model = Model::assemble(desc, locks)?;
        check_inertia_at_zero(&model)?;
        Ok(model)
    }

    /// Loads a URDF file (fixed base; no joints locked).
    ///
    /// Every problem of the file, including those of its tree (loops, several roots,
    /// unknown links, mimics of unknown joints, joints that move only massless links), is a
    /// [`DynamicsError::Urdf`] naming the file and the element.
    pub fn from_urdf_file(path: impl AsRef<std::path::Path>) -> Result<Model> {
        Self::from_urdf_file_with_locks(path, &[])
    }

    /// Loads a URDF file with the named joints locked at the given positions (an unknown
    /// joint name is a [`DynamicsError::UnknownName`]).
    pub fn from_urdf_file_with_locks(
        path: impl AsRef<std::path::Path>,
        locks: &[(String, f64)],
    ) -> Result<Model> {
        let path = path.as_ref();
        Model::from_description_with_locks(&urdf::description_from_urdf_file(path)?, locks).map_err(
            |e| match e {
                DynamicsError::InvalidModel { element, reason } => DynamicsError::Urdf {
                    file: path.display().to_string(),
                    element,
                    reason,
                },
                other => other,
            },
        )
    }
}

/// Rejects joints whose subtree has no inertia about the joint axis at q = 0
/// (e.g. all mass on the axis line): the mass matrix would be singular there.
fn check_inertia_at_zero(model: &Model) -> Result<()> {
    let n = model.nv();
    let mut data = Data::new(model);
    let q = DVector::zeros(n);
    update_kinematics(model, &mut data, &q, &q)?;
    crba(model, &mut data);
    let scale = (0..n).map(|i| data.mass_matrix[(i, i)]).fold(0.0, f64::max);
    for i in 0..n {
        if data.mass_matrix[(i, i)] <= 1e-14 * scale.max(1e-300) {
            return Err(invalid(
                format!("joint '{}'", model.joint_names().nth(i).unwrap_or("?")),
                "moves no inertia about its axis at q = 0 (mass matrix singular)",
            ));
        }
    }
    Ok(())
}
