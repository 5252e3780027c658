//! Shared helpers of the integration tests: a generator of random kinematic chains and
//! branched trees, random states, finite differences, and a property runner that reports
//! the largest residual it saw.
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6xX, Rotation3, Vector3};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};
use std::cell::Cell;
use strata_dynamics::{
    JointDescription, JointKind, JointLimits, LinkDescription, LinkInertial, Model,
    RobotDescription, Transform,
};

/// Cases per property and tree shape (kept modest so `cargo test` stays quick).
pub const CASES: u32 = 48;
/// Largest number of links (besides the root) of a random robot.
pub const MAX_LINKS: usize = 22;
/// Longest random state vector (at least the largest possible number of dof).
pub const MAX_DOF: usize = MAX_LINKS;

/// Joint type of a random link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RandJoint {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
}

/// Mass properties of a random link.
#[derive(Clone, Copy, Debug)]
pub enum RandInertia {
    Massless,
    PointMass,
    Full,
}

/// One random link and the joint that attaches it to its parent.
#[derive(Clone, Debug)]
pub struct LinkSpec {
    pub parent: Index,
    pub joint: RandJoint,
    pub axis: Vector3<f64>,
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
    pub inertia: RandInertia,
    pub mass: f64,
    pub com: Vector3<f64>,
    pub moments: [f64; 3],
    pub inertia_rpy: [f64; 3],
}

/// A random robot: links 1..=n attached to earlier links (link 0 is the fixed root).
#[derive(Clone, Debug)]
pub struct TreeSpec {
    pub chain: bool,
    pub links: Vec<LinkSpec>,
}

fn axis_strategy() -> impl Strategy<Value = Vector3<f64>> {
    prop_oneof![
        // Axis-aligned axes, as in most real robots (exact zeros in the axis).
        2 => (0usize..3, prop::bool::ANY).prop_map(|(k, neg)| {
            let mut a = Vector3::zeros();
            a[k] = if neg { -1.0 } else { 1.0 };
            a
        }),
        3 => (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64).prop_map(|(x, y, z)| {
            let a = Vector3::new(x, y, z);
            if a.norm() < 0.2 { Vector3::z() } else { a }
        }),
    ]
}

fn joint_strategy() -> impl Strategy<Value = RandJoint> {
    prop_oneof![
        4 => Just(RandJoint::Revolute),
        1 => Just(RandJoint::Continuous),
        2 => Just(RandJoint::Prismatic),
        2 => Just(RandJoint::Fixed),
    ]
}

fn inertia_strategy() -> impl Strategy<Value = RandInertia> {
    prop_oneof![
        1 => Just(RandInertia::Massless),
        1 => Just(RandInertia::PointMass),
        3 => Just(RandInertia::Full),
    ]
}

fn coord(r: f64) -> impl Strategy<Value = f64> {
    -r..r
}

fn link_strategy() -> impl Strategy<Value = LinkSpec> {
    (
        any::<Index>(),
        joint_strategy(),
        axis_strategy(),
        [coord(0.4), coord(0.4), coord(0.4)],
        [coord(3.2), coord(3.2), coord(3.2)],
        inertia_strategy(),
        0.1..3.0f64,
        [coord(0.2), coord(0.2), coord(0.2)],
        (0.002..0.06f64, 0.002..0.06f64, 0.0..1.0f64),
        [coord(3.2), coord(3.2), coord(3.2)],
    )
        .prop_map(
            |(parent, joint, axis, xyz, rpy, inertia, mass, com, (a, b, t), inertia_rpy)| {
                // Principal moments obeying the triangle inequality: c in [|a−b|, a+b].
                let c = (a - b).abs() + t * (a + b - (a - b).abs());
                LinkSpec {
                    parent,
                    joint,
                    axis,
                    xyz,
                    rpy,
                    inertia,
                    mass,
                    com: Vector3::from(com),
                    moments: [a, b, c.max(1e-4)],
                    inertia_rpy,
                }
            },
        )
}

/// Random chains (`chain = true`) or branched trees of 1..=`MAX_LINKS` links.
pub fn tree_strategy(chain: bool) -> impl Strategy<Value = TreeSpec> {
    prop::collection::vec(link_strategy(), 1..=MAX_LINKS)
        .prop_map(move |links| TreeSpec { chain, links })
}

impl TreeSpec {
    /// Index of the parent link of link `i` (1-based; 0 is the root).
    pub fn parent_of(&self, i: usize) -> usize {
        if self.chain || i == 1 {
            i - 1
        } else {
            self.links[i - 1].parent.index(i)
        }
    }

    /// The robot description, repaired so that the model is valid and its mass matrix
    /// well conditioned everywhere: every moving joint moves a body with full inertia
    /// (a link whose subtree has none gets its full inertia), there is at least one
    /// moving joint, and no path has more than two prismatic joints in a row (four in a
    /// row would make M singular, three may be nearly dependent).
    pub fn description(&self) -> RobotDescription {
        let n = self.links.len();
        let mut joint: Vec<RandJoint> = self.links.iter().map(|l| l.joint).collect();
        if joint.iter().all(|&j| j == RandJoint::Fixed) {
            joint[0] = RandJoint::Revolute;
        }
        // Prismatic runs along each path (link indices are topologically sorted).
        let mut run = vec![0usize; n + 1];
        for i in 1..=n {
            let p = self.parent_of(i);
            run[i] = match joint[i - 1] {
                RandJoint::Prismatic if run[p] >= 2 => {
                    joint[i - 1] = RandJoint::Revolute;
                    0
                }
                RandJoint::Prismatic => run[p] + 1,
                RandJoint::Fixed => run[p],
                _ => 0,
            };
        }
        let mut kind: Vec<RandInertia> = self.links.iter().map(|l| l.inertia).collect();
        // Every moving joint must move a body with full (positive definite) rotational
        // inertia, else M may be singular (all mass on the axis) or badly conditioned.
        // Leaves first: `full[i]` says the subtree of link i has such a body.
        let mut full = vec![false; n + 1];
        for i in (1..=n).rev() {
            if matches!(kind[i - 1], RandInertia::Full) {
                full[i] = true;
            }
            if joint[i - 1] != RandJoint::Fixed && !full[i] {
                kind[i - 1] = RandInertia::Full;
                full[i] = true;
            }
            let p = self.parent_of(i);
            full[p] |= full[i];
        }
        let mut desc = RobotDescription {
            name: if self.chain {
                "random_chain"
            } else {
                "random_tree"
            }
            .to_owned(),
            links: vec![LinkDescription {
                name: "root".to_owned(),
                inertial: None,
            }],
            joints: Vec::new(),
        };
        for i in 1..=n {
            let l = &self.links[i - 1];
            let inertial = match kind[i - 1] {
                RandInertia::Massless => None,
                RandInertia::PointMass => Some(LinkInertial::point_mass(l.mass, l.com)),
                RandInertia::Full => {
                    let r = Rotation3::from_euler_angles(
                        l.inertia_rpy[0],
                        l.inertia_rpy[1],
                        l.inertia_rpy[2],
                    );
                    let d = Matrix3::from_diagonal(&Vector3::from(l.moments));
                    let i = r.matrix() * d * r.matrix().transpose();
                    Some(LinkInertial {
                        mass: l.mass,
                        com: l.com,
                        inertia: (i + i.transpose()) * 0.5,
                    })
                }
            };
            desc.links.push(LinkDescription {
                name: format!("l{i}"),
                inertial,
            });
            let kind = match joint[i - 1] {
                RandJoint::Revolute => JointKind::Revolute { axis: l.axis },
                RandJoint::Continuous => JointKind::Continuous { axis: l.axis },
                RandJoint::Prismatic => JointKind::Prismatic { axis: l.axis },
                RandJoint::Fixed => JointKind::Fixed,
            };
            desc.joints.push(JointDescription {
                name: format!("j{i}"),
                kind,
                parent: if self.parent_of(i) == 0 {
                    "root".to_owned()
                } else {
                    format!("l{}", self.parent_of(i))
                },
                child: format!("l{i}"),
                origin: Transform::from_xyz_rpy(l.xyz, l.rpy),
                limits: JointLimits::default(),
                mimic: None,
            });
        }
        desc
    }

    /// The compiled model (panics if the generator produced an invalid robot).
    pub fn model(&self) -> Model {
        Model::from_description(&self.description()).expect("random robot is valid")
    }
}

/// A random robot with a random state (`q`, `q̇`, `q̈`, each `MAX_DOF` long: use the first
/// `nv` entries), a random frame selector and a random gravity vector.
#[derive(Clone, Debug)]
pub struct Case {
    pub tree: TreeSpec,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub qdd: Vec<f64>,
    pub frame: Index,
    pub gravity: [f64; 3],
}

pub fn case_strategy(chain: bool) -> impl Strategy<Value = Case> {
    (
        tree_strategy(chain),
        prop::collection::vec(-3.2..3.2f64, MAX_DOF),
        prop::collection::vec(-1.0..1.0f64, MAX_DOF),
        prop::collection::vec(-2.0..2.0f64, MAX_DOF),
        any::<Index>(),
        [coord(10.0), coord(10.0), coord(10.0)],
    )
        .prop_map(|(tree, q, qd, qdd, frame, gravity)| Case {
            tree,
            q,
            qd,
            qdd,
            frame,
            gravity,
        })
}

impl Case {
    /// Model (with the random gravity) and the state truncated to its dof.
    pub fn setup(&self) -> (Model, DVector<f64>, DVector<f64>, DVector<f64>) {
        let model = self
            .tree
            .model()
            .with_gravity(Vector3::from(self.gravity))
            .unwrap();
        let n = model.nv();
        let mut q = DVector::from_column_slice(&self.q[..n]);
        // Prismatic joints: keep displacements moderate.
        for (i, b) in model.bodies().iter().enumerate() {
            if b.kind == strata_dynamics::DofKind::Prismatic {
                q[i] *= 0.15;
            }
        }
        (
            model,
            q,
            DVector::from_column_slice(&self.qd[..n]),
            DVector::from_column_slice(&self.qdd[..n]),
        )
    }
}

/// Largest absolute entry.
pub fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// Relative difference `max|a − b| / max(1, max|b|)`.
pub fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    max_abs(&(a - b)) / max_abs(b).max(1.0)
}

/// Relative difference of vectors, as [`rel`].
pub fn rel_v(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).amax() / b.amax().max(1.0)
}

/// Relative difference of 6×n matrices, as [`rel`].
pub fn rel6(a: &Matrix6xX<f64>, b: &Matrix6xX<f64>) -> f64 {
    (a - b).amax() / b.amax().max(1.0)
}

/// Runs `check` on `CASES` random cases of chains and of trees; `check` returns the
/// residual of the identity, which must not exceed `tol`. Prints the largest residual.
/// A fixed RNG seed, so that every run (CI included) tests the same random cases;
/// `PROPTEST_RNG_SEED=<u64>` explores others.
pub fn fixed_seed() -> RngSeed {
    match Config::default().rng_seed {
        RngSeed::Random => RngSeed::Fixed(0x5354_5241_5441),
        chosen => chosen,
    }
}

pub fn check_identity(name: &str, tol: f64, check: impl Fn(&Case) -> f64) {
    for chain in [true, false] {
        let worst = Cell::new(0.0f64);
        let mut runner = TestRunner::new(Config {
            cases: CASES,
            failure_persistence: None,
            rng_seed: fixed_seed(),
            ..Config::default()
        });
        let result = runner.run(&case_strategy(chain), |case| {
            let r = check(&case);
            worst.set(worst.get().max(r));
            if r.is_finite() && r <= tol {
                Ok(())
            } else {
                Err(TestCaseError::fail(format!(
                    "{name}: residual {r:.3e} exceeds {tol:.1e}"
                )))
            }
        });
        let shape = if chain { "chains" } else { "trees" };
        eprintln!(
            "[residual] {name:<40} {shape:<6}: max {:.3e} over {CASES} cases (tol {tol:.0e})",
            worst.get()
        );
        if let Err(e) = result {
            panic!("{name} on random {shape}: {e}");
        }
    }
}
