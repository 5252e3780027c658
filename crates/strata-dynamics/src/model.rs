//! The immutable robot model: one body per moving joint, in depth-first order, fixed
//! and locked joints merged, plus named frames (every link and every joint). Each body
//! moves with one coordinate of `q`: its own, or, for a mimic joint, its source's.

use crate::description::{
    JointDescription, JointKind, JointLimits, LinkInertial, RobotDescription,
};
use crate::error::{DynamicsError, Result};
use crate::mimic::{self, Follows};
use crate::spatial::{skew, SpatialInertia, Transform};
use nalgebra::{Matrix3, SymmetricEigen, Unit, Vector3};
use std::collections::HashMap;

/// How a degree of freedom moves its body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DofKind {
    /// Rotation about the axis (revolute or continuous joint).
    Revolute,
    /// Translation along the axis.
    Prismatic,
}

/// One moving body of the tree and the joint that moves it.
///
/// The joint's position is `multiplier · q[dof] + offset`: for an independent joint
/// `dof` is its own index in `q` (1 and 0); a mimic joint moves with its source's
/// coordinate. Body indices and `q` indices are the same until the first mimic joint
/// in depth-first order.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Name of the joint that moves this body.
    pub joint_name: String,
    /// Index in `q` of the coordinate that moves this joint.
    pub dof: usize,
    /// The joint's position per unit of `q[dof]` (1 unless it mimics another joint).
    pub multiplier: f64,
    /// The joint's position at `q[dof] = 0` (0 unless it mimics another joint).
    pub offset: f64,
    /// The independent joint this one mimics (URDF `<mimic>`, chains resolved), if any.
    pub mimics: Option<String>,
    /// Name of the joint's child link (the body frame is that link's frame).
    pub link_name: String,
    /// Parent body; `None` when the parent is the fixed root.
    pub parent: Option<usize>,
    /// Joint frame in the parent body frame at zero joint position.
    pub placement: Transform,
    /// Joint axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Rotation or translation.
    pub kind: DofKind,
    /// `true` for URDF `continuous` joints (unlimited revolute).
    pub continuous: bool,
    /// Inertia of the body and of every link fixed to it, in the body frame.
    pub inertia: SpatialInertia,
    /// Joint limits.
    pub limits: JointLimits,
}

/// What a frame stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameKind {
    /// A link of the description.
    Link,
    /// A joint of the description (moving, locked or fixed).
    Joint,
}

/// A named frame rigidly attached to a body (or to the fixed root).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Frame name (link or joint name).
    pub name: String,
    /// Body it is attached to; `None` for the fixed root.
    pub body: Option<usize>,
    /// Placement in the body frame.
    pub placement: Transform,
    /// Link or joint.
    pub kind: FrameKind,
}

/// Immutable kinematic and inertial model of a robot with a fixed base (Pinocchio's
/// `Model`). The per-evaluation workspace is [`Data`](crate::Data).
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    name: String,
    bodies: Vec<Body>,
    frames: Vec<Frame>,
    /// One past the last body of the subtree rooted at each body (bodies are in
    /// depth-first order, so a subtree is the contiguous range `i..subtree_end[i]`).
    subtree_end: Vec<usize>,
    gravity: Vector3<f64>,
    /// Per body, `(P [a], P [a]²)` with `P` the rotation of the joint placement and `a`
    /// the unit axis: by Rodrigues' formula the joint's rotation in its parent body frame
    /// is `P + sin q · P[a] + (1 − cos q) · P[a]²` (unused for prismatic joints).
    rodrigues: Vec<[Matrix3<f64>; 2]>,
    /// Body `i` and its ancestors (`i` first, then towards the root) are
    /// `support[support_start[i]..support_start[i + 1]]` (Pinocchio's "supports").
    support: Vec<usize>,
    support_start: Vec<usize>,
    /// The body of each coordinate of `q` (its independent joint).
    dof_body: Vec<usize>,
    /// Whether some body mimics another joint (body and `q` indices then differ).
    has_mimic: bool,
}

const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// A [`DynamicsError::InvalidModel`] for `element`.
pub(crate) fn invalid(element: impl Into<String>, reason: impl Into<String>) -> DynamicsError {
    DynamicsError::InvalidModel {
        element: element.into(),
        reason: reason.into(),
    }
}

fn finite3(v: &Vector3<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn finite_transform(t: &Transform) -> bool {
    finite3(&t.translation) && t.rotation.iter().all(|x| x.is_finite())
}

/// Checks that a link's mass properties are physical: finite, non-negative mass,
/// positive semi-definite inertia obeying the triangle inequality of principal moments.
/// A tolerance of 1e-6 of the trace (+1e-12 kg·m²) accepts values rounded in files.
pub(crate) fn check_inertial(link: &str, inertial: &LinkInertial) -> Result<()> {
    let el = format!("link '{link}' <inertial>");
    if !inertial.mass.is_finite()
        || !finite3(&inertial.com)
        || !inertial.inertia.iter().all(|x| x.is_finite())
    {
        return Err(invalid(el, "non-finite mass, origin or inertia"));
    }
    if inertial.mass < 0.0 {
        return Err(invalid(el, format!("negative mass {}", inertial.mass)));
    }
    let i = &inertial.inertia;
    let asym = (i - i.transpose()).abs().max();
    let scale = i.trace().abs().max(f64::MIN_POSITIVE);
    if asym > 1e-9 * scale {
        return Err(invalid(el, "inertia tensor is not symmetric"));
    }
    let eig = SymmetricEigen::new(*i).eigenvalues;
    // Files round their numbers, and zero tensors come out of eigen-solvers as ±1e-35.
    let tol = 1e-6 * scale + 1e-12;
    if eig.iter().any(|&l| l < -tol) {
        return Err(invalid(
            el,
            format!(
                "inertia tensor is not positive semi-definite (principal moments {:.6e}, {:.6e}, {:.6e})",
                eig[0], eig[1], eig[2]
            ),
        ));
    }
    for k in 0..3 {
        let (a, b, c) = (eig[k], eig[(k + 1) % 3], eig[(k + 2) % 3]);
        if a + b < c - tol {
            return Err(invalid(
                el,
                format!(
                    "principal moments {a:.6e}, {b:.6e}, {c:.6e} violate the triangle inequality"
                ),
            ));
        }
    }
    Ok(())
}

/// Names and topology of a description: link and joint indices by name, the child
/// joints of every link and the root link.
struct Topology<'a> {
    link_index: HashMap<&'a str, usize>,
    joint_names: HashMap<&'a str, usize>,
    children: Vec<Vec<usize>>,
    root: usize,
}

impl<'a> Topology<'a> {
    /// Checks names, inertials, joint origins and axes, and that the links form one tree.
    fn new(desc: &'a RobotDescription) -> Result<Self> {
        let mut link_index: HashMap<&str, usize> = HashMap::new();
        for (i, l) in desc.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(invalid(format!("link '{}'", l.name), "duplicate link name"));
            }
            if let Some(inertial) = &l.inertial {
                check_inertial(&l.name, inertial)?;
            }
        }
        let mut joint_names: HashMap<&str, usize> = HashMap::new();
        let mut parent_joint: Vec<Option<usize>> = vec![None; desc.links.len()];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); desc.links.len()];
        for (j, jd) in desc.joints.iter().enumerate() {
            let el = || format!("joint '{}'", jd.name);
            if joint_names.insert(jd.name.as_str(), j).is_some() {
                return Err(invalid(el(), "duplicate joint name"));
            }
            let p = *link_index
                .get(jd.parent.as_str())
                .ok_or_else(|| invalid(el(), format!("unknown parent link '{}'", jd.parent)))?;
            let c = *link_index
                .get(jd.child.as_str())
                .ok_or_else(|| invalid(el(), format!("unknown child link '{}'", jd.child)))?;
            if let Some(other) = parent_joint[c] {
                return Err(invalid(
                    el(),
                    format!(
                        "link '{}' already has parent joint '{}': kinematic loops are not supported",
                        jd.child, desc.joints[other].name
                    ),
                ));
            }
            if !finite_transform(&jd.origin) {
                return Err(invalid(el(), "non-finite <origin>"));
            }
            match jd.kind {
                JointKind::Revolute { axis }
                | JointKind::Continuous { axis }
                | JointKind::Prismatic { axis } => {
                    if !finite3(&axis) || axis.norm() < 1e-12 {
                        return Err(invalid(el(), "axis is zero or non-finite"));
                    }
                }
                JointKind::Fixed => {}
            }
            parent_joint[c] = Some(j);
            children[p].push(j);
        }
        let roots: Vec<usize> = (0..desc.links.len())
            .filter(|&l| parent_joint[l].is_none())
            .collect();
        let root = match roots.as_slice() {
            [r] => *r,
            [] if desc.links.is_empty() => return Err(invalid("robot", "no links")),
            [] => return Err(invalid("robot", "no root link: the joints form a loop")),
            _ => {
                let names: Vec<&str> = roots.iter().map(|&l| desc.links[l].name.as_str()).collect();
                return Err(invalid(
                    "robot",
                    format!(
                        "several root links ({}); the links must form one tree",
                        names.join(", ")
                    ),
                ));
            }
        };
        Ok(Topology {
            link_index,
            joint_names,
            children,
            root,
        })
    }
}

/// The lock values by joint name, checked against the description.
fn lock_values<'a>(
    desc: &RobotDescription,
    joint_names: &HashMap<&str, usize>,
    locks: &'a [(String, f64)],
) -> Result<HashMap<&'a str, f64>> {
    let mut lock_map: HashMap<&str, f64> = HashMap::new();
    for (name, value) in locks {
        let j = *joint_names
            .get(name.as_str())
            .ok_or_else(|| DynamicsError::UnknownName {
                kind: "joint",
                name: name.clone(),
            })?;
        if matches!(desc.joints[j].kind, JointKind::Fixed) {
            return Err(invalid(
                format!("joint '{name}'"),
                "cannot lock a fixed joint",
            ));
        }
        if !value.is_finite() {
            return Err(invalid(format!("joint '{name}'"), "non-finite lock value"));
        }
        lock_map.insert(name.as_str(), *value);
    }

    Ok(lock_map)
}

/// Bodies and frames in depth-first order from the root: every moving joint a body,
/// fixed and locked joints merged into their parent body.
fn traverse(
    desc: &RobotDescription,
    topo: &Topology<'_>,
    lock_map: &HashMap<&str, f64>,
    follows: &[Option<Follows>],
) -> Result<(Vec<Body>, Vec<Frame>)> {
    let Topology {
        link_index,
        children,
        root,
        ..
    } = topo;
    let root = *root;
    let mut bodies: Vec<Body> = Vec::new();
    let mut frames: Vec<Frame> = vec![Frame {
        name: desc.links[root].name.clone(),
        body: None,
        placement: Transform::identity(),
        kind: FrameKind::Link,
    }];
    // (link, body it belongs to, placement of the link in that body)
    let mut link_attach: Vec<Option<(Option<usize>, Transform)>> = vec![None; desc.links.len()];
    link_attach[root] = Some((None, Transform::identity()));
    let mut stack: Vec<usize> = children[root].iter().rev().copied().collect();
    let mut visited = 1usize;
    while let Some(j) = stack.pop() {
        let jd = &desc.joints[j];
        let p = link_index[jd.parent.as_str()];
        let c = link_index[jd.child.as_str()];
        let (pbody, pplace) = link_attach[p].expect("parent visited before child");
        let joint_frame = pplace.compose(&jd.origin);
        let lock = lock_map.get(jd.name.as_str()).copied();
        let follows = follows[j].map(|f| (desc.joints[f.source].name.as_str(), f));
        link_attach[c] = Some(attach_joint(
            jd,
            pbody,
            joint_frame,
            (lock, follows),
            &mut bodies,
            &mut frames,
        ));
        let (cbody, cplace) = link_attach[c].expect("just attached");
        frames.push(Frame {
            name: jd.child.clone(),
            body: cbody,
            placement: cplace,
            kind: FrameKind::Link,
        });
        if let (Some(b), Some(inertial)) = (cbody, &desc.links[c].inertial) {
            let local = SpatialInertia::from_com(inertial.mass, inertial.com, inertial.inertia);
            bodies[b].inertia.add_assign(&local.transformed(&cplace));
        }
        visited += 1;
        stack.extend(children[c].iter().rev().copied());
    }
    if visited != desc.links.len() {
        return Err(invalid("robot", "some links are not connected to the root"));
    }
    if bodies.is_empty() {
        return Err(invalid(
            "robot",
            "no moving joints (every joint is fixed or locked)",
        ));
    }

    Ok((bodies, frames))
}

/// Adds joint `jd` (attached to body `pbody` at `joint_frame`; locked at `lock` if
/// given; following the named source joint if it mimics one) to the bodies and frames,
/// and returns where its child link attaches: the body it belongs to and its placement
/// in that body. The coordinates of `q` are assigned later ([`assign_dofs`]).
fn attach_joint(
    jd: &JointDescription,
    pbody: Option<usize>,
    joint_frame: Transform,
    (lock, follows): (Option<f64>, Option<(&str, Follows)>),
    bodies: &mut Vec<Body>,
    frames: &mut Vec<Frame>,
) -> (Option<usize>, Transform) {
    let mut attached = None;
    let moving = match (jd.kind, lock) {
        (JointKind::Fixed, _) => None,
        (kind, Some(value)) => {
            let motion = match kind {
                JointKind::Revolute { axis } | JointKind::Continuous { axis } => {
                    Transform::from_axis_angle(&Unit::new_normalize(axis), value)
                }
                JointKind::Prismatic { axis } => {
                    Transform::from_translation(axis.normalize() * value)
                }
                JointKind::Fixed => unreachable!(),
            };
            attached = Some((pbody, joint_frame.compose(&motion)));
            None
        }
        (kind, None) => Some(kind),
    };
    match moving {
        Some(kind) => {
            let (axis, dof, continuous) = match kind {
                JointKind::Revolute { axis } => (axis, DofKind::Revolute, false),
                JointKind::Continuous { axis } => (axis, DofKind::Revolute, true),
                JointKind::Prismatic { axis } => (axis, DofKind::Prismatic, false),
                JointKind::Fixed => unreachable!(),
            };
            let limits = if continuous {
                JointLimits {
                    lower: f64::NEG_INFINITY,
                    upper: f64::INFINITY,
                    ..jd.limits
                }
            } else {
                jd.limits
            };
            bodies.push(Body {
                joint_name: jd.name.clone(),
                dof: 0,
                multiplier: follows.map_or(1.0, |(_, f)| f.multiplier),
                offset: follows.map_or(0.0, |(_, f)| f.offset),
                mimics: follows.map(|(name, _)| name.to_owned()),
                link_name: jd.child.clone(),
                parent: pbody,
                placement: joint_frame,
                axis: Unit::new_normalize(axis),
                kind: dof,
                continuous,
                inertia: SpatialInertia::zero(),
                limits,
            });
            let b = bodies.len() - 1;
            attached = Some((Some(b), Transform::identity()));
            frames.push(Frame {
                name: jd.name.clone(),
                body: Some(b),
                placement: Transform::identity(),
                kind: FrameKind::Joint,
            });
        }
        None => {
            attached.get_or_insert((pbody, joint_frame));
            frames.push(Frame {
                name: jd.name.clone(),
                body: pbody,
                placement: joint_frame,
                kind: FrameKind::Joint,
            });
        }
    }
    attached.expect("every joint attaches its child")
}

/// Numbers the coordinates of `q`: the independent joints in body order, and every
/// follower takes its source's. Returns the body of each coordinate.
fn assign_dofs(bodies: &mut [Body]) -> Vec<usize> {
    let mut dof_body = Vec::new();
    let mut by_name: HashMap<String, usize> = HashMap::new();
    for (b, body) in bodies.iter_mut().enumerate() {
        if body.mimics.is_none() {
            body.dof = dof_body.len();
            by_name.insert(body.joint_name.clone(), body.dof);
            dof_body.push(b);
        }
    }
    for body in bodies.iter_mut() {
        if let Some(source) = &body.mimics {
            // The source is an independent moving joint: locked sources lock their
            // followers, so a free follower's source is a body.
            body.dof = by_name[source.as_str()];
        }
    }
    dof_body
}

/// Subtree ranges, the coordinates of `q`, the rejection of coordinates that move only
/// massless links, and the precomputed tables: the finished model.
fn finish(desc: &RobotDescription, mut bodies: Vec<Body>, frames: Vec<Frame>) -> Result<Model> {
    let n = bodies.len();
    let mut subtree_end: Vec<usize> = (1..=n).collect();
    for i in (0..n).rev() {
        if let Some(p) = bodies[i].parent {
            subtree_end[p] = subtree_end[p].max(subtree_end[i]);
        }
    }
    let dof_body = assign_dofs(&mut bodies);
    let massless_subtree = |i: usize| {
        bodies[i..subtree_end[i]]
            .iter()
            .all(|b| b.inertia.mass == 0.0 && b.inertia.rotational.norm() == 0.0)
    };
    for (d, &b) in dof_body.iter().enumerate() {
        let moved = (0..n).filter(|&i| bodies[i].dof == d && bodies[i].multiplier != 0.0);
        if moved.clone().all(massless_subtree) {
            let followers = moved.filter(|&i| i != b).count();
            let what = if followers > 0 {
                "moves (with its mimic joints) only massless links"
            } else {
                "moves only massless links"
            };
            return Err(invalid(
                format!("joint '{}'", bodies[b].joint_name),
                format!("{what}, so the mass matrix would be singular"),
            ));
        }
    }
    let rodrigues = bodies
        .iter()
        .map(|b| {
            let pa = b.placement.rotation * skew(b.axis.as_ref());
            [pa, pa * skew(b.axis.as_ref())]
        })
        .collect();
    let mut support = Vec::new();
    let mut support_start = vec![0];
    for i in 0..n {
        let mut j = Some(i);
        while let Some(b) = j {
            support.push(b);
            j = bodies[b].parent;
        }
        support_start.push(support.len());
    }
    let has_mimic = bodies.iter().any(|b| b.mimics.is_some());
    let model = Model {
        name: desc.name.clone(),
        dof_body,
        has_mimic,
        bodies,
        frames,
        subtree_end,
        gravity: Vector3::from(DEFAULT_GRAVITY),
        rodrigues,
        support,
        support_start,
    };
    Ok(model)
}

impl Model {
    /// Compiles a description into a model with the named joints locked at the given
    /// positions. Checks everything that needs no dynamics algorithm; the public
    /// constructors ([`Model::from_description_with_locks`]) add the checks that do.
    pub(crate) fn assemble(desc: &RobotDescription, locks: &[(String, f64)]) -> Result<Model> {
        let topo = Topology::new(desc)?;
        let follows = mimic::resolve(desc, &topo.joint_names)?;
        let user_locks = lock_values(desc, &topo.joint_names, locks)?;
        let lock_map = mimic::effective_locks(desc, &follows, &user_locks)?;
        let (bodies, frames) = traverse(desc, &topo, &lock_map, &follows)?;
        finish(desc, bodies, frames)
    }

    /// Robot name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of degrees of freedom (`q`, `q̇` and `τ` all have this length): the moving
    /// joints that mimic no other.
    pub fn nv(&self) -> usize {
        self.dof_body.len()
    }

    /// Number of moving bodies: [`Model::nv`] plus the mimic joints.
    pub fn nbodies(&self) -> usize {
        self.bodies.len()
    }

    /// Whether some moving joint mimics another (then body indices, as in
    /// [`Model::support`], are not indices of `q`; see [`Body::dof`]).
    pub fn has_mimic(&self) -> bool {
        self.has_mimic
    }

    /// The moving bodies in depth-first order (the order of `q` when no joint mimics
    /// another).
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// Joint names in the order of `q` (mimic joints are not coordinates).
    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.dof_body
            .iter()
            .map(|&b| self.bodies[b].joint_name.as_str())
    }

    /// The mimic joints: `(name, source, multiplier, offset)`, with the joint's position
    /// `multiplier · q_source + offset`.
    pub fn mimic_joints(&self) -> impl Iterator<Item = (&str, &str, f64, f64)> {
        self.bodies.iter().filter_map(|b| {
            let s = b.mimics.as_deref()?;
            Some((b.joint_name.as_str(), s, b.multiplier, b.offset))
        })
    }

    /// Index in `q` of the named joint (a mimic joint is a [`DynamicsError::MimicJoint`]).
    pub fn joint_index(&self, name: &str) -> Result<usize> {
        match self.bodies.iter().find(|b| b.joint_name == name) {
            Some(b) => match &b.mimics {
                None => Ok(b.dof),
                Some(s) => Err(DynamicsError::MimicJoint {
                    joint: name.to_owned(),
                    source_joint: s.clone(),
                }),
            },
            None => Err(DynamicsError::UnknownName {
                kind: "joint",
                name: name.to_owned(),
            }),
        }
    }

    /// All frames (links first where a joint and a link share a name).
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// Index of the named frame; link frames take precedence over joint frames.
    pub fn frame_index(&self, name: &str) -> Result<usize> {
        let find = |kind| {
            self.frames
                .iter()
                .position(|f| f.name == name && f.kind == kind)
        };
        find(FrameKind::Link)
            .or_else(|| find(FrameKind::Joint))
            .ok_or_else(|| DynamicsError::UnknownName {
                kind: "frame",
                name: name.to_owned(),
            })
    }

    /// One past the last body of the subtree of body `i` (subtrees are contiguous).
    #[inline]
    pub fn subtree_end(&self, i: usize) -> usize {
        self.subtree_end[i]
    }

    /// Gravity acceleration in world coordinates (default (0, 0, −9.81) m/s²).
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Sets the gravity vector.
    pub fn set_gravity(&mut self, g: Vector3<f64>) -> Result<()> {
        if !finite3(&g) {
            return Err(DynamicsError::NonFinite { what: "gravity" });
        }
        self.gravity = g;
        Ok(())
    }

    /// Returns the model with another gravity vector.
    pub fn with_gravity(mut self, g: Vector3<f64>) -> Result<Self> {
        self.set_gravity(g)?;
        Ok(self)
    }

    /// Body `i` followed by its ancestors up to the root (body indices, decreasing; see
    /// [`Body::dof`] for their coordinates of `q`).
    #[inline]
    pub fn support(&self, i: usize) -> &[usize] {
        &self.support[self.support_start[i]..self.support_start[i + 1]]
    }

    /// `(P [a], P [a]²)` of body `i` (see the field).
    #[inline]
    pub(crate) fn rodrigues(&self, i: usize) -> &[Matrix3<f64>; 2] {
        &self.rodrigues[i]
    }

    /// Total mass of the moving bodies.
    pub fn moving_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertia.mass).sum()
    }
}
