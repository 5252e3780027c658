//! # strata-dynamics
//!
//! Rigid-body dynamics of fixed-base kinematic trees (revolute, continuous and prismatic
//! joints; fixed joints merged), written for real-time control: eq. (1) of Dietrich et
//! al., *Passive Hierarchical Impedance Control Via Energy Tanks* (RA-L 2017),
//! `M(q) q̈ + C(q, q̇) q̇ + g(q) = τ + τ_ext`, with a Coriolis **matrix** satisfying
//! `Ṁ = C + Cᵀ`.
//!
//! The immutable [`Model`] (from URDF or a [`RobotBuilder`]) is separate from the
//! per-evaluation workspace [`Data`], as in Pinocchio; after `Data::new` no algorithm
//! allocates (`tests/no_alloc.rs`). Results agree with Pinocchio to ~1e-14
//! (`tests/pinocchio_fixtures.rs`, `tools/pinocchio`).
//!
//! For a control step, [`compute_all_terms`] computes the kinematics, `M`, `C`, `Ṁ` and
//! `g` in one pass (bit-for-bit the results of [`update_kinematics`], [`crba`],
//! [`mass_matrix_derivative`] and [`gravity_torque`]); frame Jacobians and their
//! derivatives are then read with [`frame_jacobian`] and [`frame_jacobian_dot`].
//!
//! ```
//! use strata_dynamics::{Model, Data, ReferenceFrame, update_kinematics, crba, frame_jacobian};
//! use nalgebra::{DVector, Matrix6xX};
//! let model = strata_dynamics::builtin::paper_planar6();
//! let mut data = Data::new(&model);
//! let q = DVector::from_vec(strata_dynamics::builtin::PAPER_PLANAR6_Q0.to_vec());
//! update_kinematics(&model, &mut data, &q, &DVector::zeros(6)).unwrap();
//! let tcp = model.frame_index("tcp").unwrap();
//! let p = strata_dynamics::frame_placement(&model, &data, tcp).translation;
//! assert!((p.x - 1.34).abs() < 1e-12 && (p.y - 2.29).abs() < 1e-12);
//! let mut j = Matrix6xX::zeros(6);
//! frame_jacobian(&model, &data, tcp, ReferenceFrame::LocalWorldAligned, &mut j).unwrap();
//! crba(&model, &mut data);
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod algorithms;
pub mod builtin;
mod construct;
pub mod data;
pub mod description;
pub mod error;
mod mimic;
pub mod model;
pub mod spatial;
pub mod urdf;
mod xml_check;

pub use algorithms::{
    compute_all_terms, coriolis_matrix, crba, forward_dynamics, frame_jacobian, frame_jacobian_dot,
    frame_placement, frame_velocity, gravity_torque, kinetic_energy, mass_matrix_derivative,
    point_jacobian_column, point_jacobian_column_dot, potential_energy, rnea, update_kinematics,
    ReferenceFrame,
};
pub use data::Data;
pub use description::{
    JointDescription, JointKind, JointLimits, LinkDescription, LinkInertial, Mimic, RobotBuilder,
    RobotDescription,
};
pub use error::{DynamicsError, Result};
pub use model::{Body, DofKind, Frame, FrameKind, Model};
pub use spatial::{SpatialInertia, Transform};
