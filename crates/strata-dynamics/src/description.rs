//! A robot as a tree of links and joints, before it is compiled into a [`Model`].
//!
//! Both the URDF loader and the in-code [`RobotBuilder`] produce a
//! [`RobotDescription`]; [`Model::from_description`] validates it, merges fixed joints,
//! locks joints if asked, resolves mimic joints and orders the degrees of freedom.
//!
//! [`Model`]: crate::Model
//! [`Model::from_description`]: crate::Model::from_description

use crate::spatial::Transform;
use nalgebra::{Matrix3, Vector3};

/// Mass properties of a link, in the link frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkInertial {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the link frame (m).
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, in link-frame axes (kg·m²).
    pub inertia: Matrix3<f64>,
}

impl LinkInertial {
    /// A point mass (no rotational inertia) at `com`.
    pub fn point_mass(mass: f64, com: Vector3<f64>) -> Self {
        Self {
            mass,
            com,
            inertia: Matrix3::zeros(),
        }
    }
}

/// A link: a rigid body, massless when `inertial` is `None` (URDF convention).
#[derive(Clone, Debug, PartialEq)]
pub struct LinkDescription {
    /// Unique link name.
    pub name: String,
    /// Mass properties; `None` for a massless link.
    pub inertial: Option<LinkInertial>,
}

/// The kind of a joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// Rotation about `axis` (joint frame), angle in rad, with limits.
    Revolute {
        /// Rotation axis in the joint frame (normalised by the model).
        axis: Vector3<f64>,
    },
    /// Unlimited rotation about `axis`; stored as an angle in `q` (Pinocchio uses cos/sin).
    Continuous {
        /// Rotation axis in the joint frame.
        axis: Vector3<f64>,
    },
    /// Translation along `axis` (joint frame), in m.
    Prismatic {
        /// Translation axis in the joint frame.
        axis: Vector3<f64>,
    },
    /// A rigid connection; merged into the parent body.
    Fixed,
}

/// Position, velocity and effort limits of a joint (infinite when unknown).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit.
    pub lower: f64,
    /// Upper position limit.
    pub upper: f64,
    /// Velocity limit (absolute).
    pub velocity: f64,
    /// Effort limit (absolute).
    pub effort: f64,
}

impl Default for JointLimits {
    fn default() -> Self {
        Self {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            velocity: f64::INFINITY,
            effort: f64::INFINITY,
        }
    }
}

/// A joint connecting `parent` to `child`.
#[derive(Clone, Debug, PartialEq)]
pub struct JointDescription {
    /// Unique joint name.
    pub name: String,
    /// Joint type and axis.
    pub kind: JointKind,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// Placement of the joint frame in the parent link frame (at zero joint position).
    pub origin: Transform,
    /// Limits.
    pub limits: JointLimits,
    /// The joint this one mimics (URDF `<mimic>`), if any: it then moves with that
    /// joint and is not a coordinate of `q`. Ignored on fixed joints.
    pub mimic: Option<Mimic>,
}

/// A mimic relation (URDF `<mimic joint=… multiplier=… offset=…/>`): the follower's
/// position is `multiplier · q_source + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mimic {
    /// Name of the source joint.
    pub joint: String,
    /// Multiplier (URDF default 1).
    pub multiplier: f64,
    /// Offset, in rad or m (URDF default 0).
    pub offset: f64,
}

/// A kinematic tree of links and joints. Joint order matters: degrees of freedom are
/// numbered depth-first from the root link, visiting the child joints of a link in
/// the order they appear in `joints` (the order of the URDF file).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobotDescription {
    /// Robot name.
    pub name: String,
    /// All links.
    pub links: Vec<LinkDescription>,
    /// All joints.
    pub joints: Vec<JointDescription>,
}

/// Builds a [`RobotDescription`] in code.
///
/// ```
/// use strata_dynamics::{Model, RobotBuilder, LinkInertial, JointKind, Transform};
/// use nalgebra::Vector3;
///
/// let desc = RobotBuilder::new("pendulum")
///     .link("base", None)
///     .link("arm", Some(LinkInertial::point_mass(1.0, Vector3::new(0.0, 0.0, -0.5))))
///     .joint("shoulder", JointKind::Revolute { axis: Vector3::y() }, "base", "arm",
///            Transform::identity())
///     .build();
/// let model = Model::from_description(&desc).unwrap();
/// assert_eq!(model.nv(), 1);
/// ```
#[derive(Clone, Debug, Default)]
pub struct RobotBuilder {
    desc: RobotDescription,
}

impl RobotBuilder {
    /// Starts a robot called `name`.
    pub fn new(name: &str) -> Self {
        Self {
            desc: RobotDescription {
                name: name.to_owned(),
                ..Default::default()
            },
        }
    }

    /// Adds a link.
    pub fn link(mut self, name: &str, inertial: Option<LinkInertial>) -> Self {
        self.desc.links.push(LinkDescription {
            name: name.to_owned(),
            inertial,
        });
        self
    }

    /// Adds a joint without limits.
    pub fn joint(
        self,
        name: &str,
        kind: JointKind,
        parent: &str,
        child: &str,
        origin: Transform,
    ) -> Self {
        self.joint_with_limits(name, kind, parent, child, origin, JointLimits::default())
    }

    /// Adds a joint with limits.
    pub fn joint_with_limits(
        mut self,
        name: &str,
        kind: JointKind,
        parent: &str,
        child: &str,
        origin: Transform,
        limits: JointLimits,
    ) -> Self {
        self.desc.joints.push(JointDescription {
            name: name.to_owned(),
            kind,
            parent: parent.to_owned(),
            child: child.to_owned(),
            origin,
            limits,
            mimic: None,
        });
        self
    }

    /// Makes the joint added last follow `source`: its position is
    /// `multiplier · q_source + offset` (URDF `<mimic>`). Without a joint it does nothing.
    pub fn mimic(mut self, source: &str, multiplier: f64, offset: f64) -> Self {
        if let Some(j) = self.desc.joints.last_mut() {
            j.mimic = Some(Mimic {
                joint: source.to_owned(),
                multiplier,
                offset,
            });
        }
        self
    }

    /// The finished description.
    pub fn build(self) -> RobotDescription {
        self.desc
    }
}
