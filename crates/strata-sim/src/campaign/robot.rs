//! Random robots: kinematic chains and trees of 3–20 joints, written as URDF text.
//!
//! Link `l<k>` is the child of joint `j<k>`; `base` is the root. Joints are revolute,
//! continuous or prismatic about axis-aligned or arbitrary axes, with random origins;
//! some are followed by a fixed joint to a massless link (`f<k>`, merged into its
//! parent by the model). Every moving link has a mass of 0.5–2 kg and a rotational
//! inertia of 0.03–0.05 kg·m² about each principal axis, so that the gains of
//! [`super::hierarchy`] stay well inside what a 50 Hz sampled controller can hold. A few
//! robots on purpose end in a massless moving link (a singular mass matrix, rejected
//! when the scenario is loaded), and "singular starts" are straight planar chains at
//! `q = 0`.

use super::rng::Rng;
use std::fmt::Write;

/// A joint type of the generated URDF.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointType {
    /// `revolute` (with limits far outside the motion).
    Revolute,
    /// `continuous`.
    Continuous,
    /// `prismatic`.
    Prismatic,
    /// `fixed` (to a massless link).
    Fixed,
}

/// One joint of the generated robot.
#[derive(Clone, Debug)]
pub struct JointSpec {
    /// Joint name.
    pub name: String,
    /// Type.
    pub kind: JointType,
    /// Parent link.
    pub parent: String,
    /// Child link.
    pub child: String,
    /// Origin translation (m).
    pub xyz: [f64; 3],
    /// Origin roll, pitch, yaw (rad).
    pub rpy: [f64; 3],
    /// Axis (unit).
    pub axis: [f64; 3],
    /// Initial position.
    pub q0: f64,
    /// Initial velocity.
    pub qd0: f64,
}

/// Mass properties of a generated link: mass (kg), centre of mass (m), principal
/// inertias (kg·m²) and the roll, pitch, yaw of their axes.
pub type Inertial = (f64, [f64; 3], [f64; 3], [f64; 3]);

/// One link: its name and mass properties (`None`: massless).
#[derive(Clone, Debug)]
pub struct LinkSpec {
    /// Link name.
    pub name: String,
    /// `(mass, centre of mass, principal inertias, inertial rpy)`.
    pub inertial: Option<Inertial>,
}

/// A generated robot.
#[derive(Clone, Debug)]
pub struct RobotSpec {
    /// Links, `base` first.
    pub links: Vec<LinkSpec>,
    /// Joints in file order (moving and fixed).
    pub joints: Vec<JointSpec>,
    /// A branched tree (else a chain).
    pub tree: bool,
    /// A straight planar chain started at `q = 0`, where its tip's position Jacobian
    /// loses rank.
    pub singular_start: bool,
    /// The gravity vector the scenario sets (`None`: the URDF default, −9.81 m/s² in z).
    pub gravity: Option<[f64; 3]>,
    /// Whether the scenario gives a non-zero initial velocity.
    pub moving_start: bool,
    /// The last moving link has no mass (the loader rejects the mass matrix).
    pub massless_leaf: bool,
}

impl RobotSpec {
    /// The moving joints, in file order.
    pub fn moving(&self) -> impl Iterator<Item = &JointSpec> {
        self.joints.iter().filter(|j| j.kind != JointType::Fixed)
    }

    /// The moving joint called `name`.
    pub fn joint(&self, name: &str) -> Option<&JointSpec> {
        self.moving().find(|j| j.name == name)
    }

    /// The names of the links a task may use as its frame (every moving link).
    pub fn frames(&self) -> Vec<String> {
        self.moving().map(|j| j.child.clone()).collect()
    }
}

/// A random robot with `n` moving joints.
pub fn robot(rng: &mut Rng, n: usize) -> RobotSpec {
    let tree = rng.chance(0.4);
    let singular_start = rng.chance(0.15);
    let mut links = vec![LinkSpec {
        name: "base".into(),
        inertial: Some((5.0, [0.0, 0.0, 0.05], [0.1, 0.1, 0.1], [0.0; 3])),
    }];
    let mut joints = Vec::new();
    let mut prismatic = 0;
    // Links a joint may hang from (moving links and the base).
    let mut parents = vec!["base".to_string()];
    let planar_axis = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]][rng.below(2)];
    for k in 1..=n {
        let parent = if !tree || rng.chance(0.5) {
            parents.last().cloned().unwrap_or_default()
        } else {
            parents[rng.below(parents.len())].clone()
        };
        let kind = if singular_start {
            JointType::Revolute
        } else {
            match rng.weighted(&[0.75, 0.1, 0.15]) {
                2 if prismatic < 3 => JointType::Prismatic,
                1 => JointType::Continuous,
                _ => JointType::Revolute,
            }
        };
        prismatic += usize::from(kind == JointType::Prismatic);
        let length = rng.range(0.12, 0.35);
        let (xyz, rpy, axis) = if singular_start {
            let first = parent == "base";
            let l = if first { 0.1 } else { length };
            ([0.0, 0.0, l], [0.0; 3], planar_axis)
        } else {
            let d = rng.unit_vector();
            let rpy = if rng.chance(0.5) {
                [
                    rng.range(-1.5, 1.5),
                    rng.range(-1.5, 1.5),
                    rng.range(-1.5, 1.5),
                ]
            } else {
                [0.0; 3]
            };
            (
                [d[0] * length, d[1] * length, d[2] * length],
                rpy,
                axis(rng),
            )
        };
        let (q0, qd0) = match kind {
            _ if singular_start => (0.0, 0.0),
            JointType::Prismatic => (rng.range(-0.1, 0.1), rng.range(-0.05, 0.05)),
            _ => (rng.range(-1.2, 1.2), rng.range(-0.4, 0.4)),
        };
        let child = format!("l{k}");
        joints.push(JointSpec {
            name: format!("j{k}"),
            kind,
            parent,
            child: child.clone(),
            xyz,
            rpy,
            axis,
            q0,
            qd0,
        });
        links.push(LinkSpec {
            name: child.clone(),
            inertial: Some(inertial(rng)),
        });
        parents.push(child.clone());
        if !singular_start && rng.chance(0.15) {
            // A massless link on a fixed joint: merged into `l<k>` by the model.
            let f = format!("f{k}");
            joints.push(JointSpec {
                name: format!("fixed{k}"),
                kind: JointType::Fixed,
                parent: child,
                child: f.clone(),
                xyz: [0.0, 0.0, rng.range(0.05, 0.2)],
                rpy: [rng.range(-1.0, 1.0), 0.0, 0.0],
                axis: [1.0, 0.0, 0.0],
                q0: 0.0,
                qd0: 0.0,
            });
            links.push(LinkSpec {
                name: f.clone(),
                inertial: None,
            });
            parents.push(f);
        }
    }
    // Rarely, a massless moving leaf: the mass matrix is singular and the loader says
    // which joint to lock.
    let last = format!("l{n}");
    let massless_leaf = rng.chance(0.02);
    if massless_leaf {
        if let Some(l) = links.iter_mut().find(|l| l.name == last) {
            l.inertial = None;
        }
    }
    let gravity = match rng.weighted(&[0.5, 0.25, 0.25]) {
        0 => None,
        1 => Some([0.0; 3]),
        _ => {
            let d = rng.unit_vector();
            Some([d[0] * 9.81, d[1] * 9.81, d[2] * 9.81])
        }
    };
    RobotSpec {
        links,
        joints,
        tree,
        singular_start,
        gravity,
        moving_start: !singular_start && rng.chance(0.3),
        massless_leaf,
    }
}

/// A joint axis: ±x, ±y, ±z, or an arbitrary unit vector.
fn axis(rng: &mut Rng) -> [f64; 3] {
    if rng.chance(0.7) {
        let mut a = [0.0; 3];
        a[rng.below(3)] = rng.sign(1.0);
        a
    } else {
        rng.unit_vector()
    }
}

/// Mass, centre of mass, principal inertias and their orientation of a moving link.
fn inertial(rng: &mut Rng) -> Inertial {
    let m = rng.range(0.5, 2.0);
    let c = [
        rng.range(-0.1, 0.1),
        rng.range(-0.1, 0.1),
        rng.range(-0.1, 0.1),
    ];
    // Each in [0.03, 0.05]: the triangle inequalities of a physical inertia hold.
    let i = [
        rng.range(0.03, 0.05),
        rng.range(0.03, 0.05),
        rng.range(0.03, 0.05),
    ];
    let rpy = if rng.chance(0.3) {
        [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 0.0]
    } else {
        [0.0; 3]
    };
    (m, c, i, rpy)
}

/// A number for the generated files: six decimals, no exponent.
pub(crate) fn num(x: f64) -> String {
    let s = format!("{x:.6}");
    if s == "-0.000000" {
        "0.000000".into()
    } else {
        s
    }
}

fn triple(v: &[f64; 3]) -> String {
    format!("{} {} {}", num(v[0]), num(v[1]), num(v[2]))
}

/// The robot as URDF text.
pub fn urdf(spec: &RobotSpec, name: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>\n<robot name=\"{name}\">");
    for l in &spec.links {
        let _ = writeln!(s, "  <link name=\"{}\">", l.name);
        if let Some((m, c, i, rpy)) = &l.inertial {
            let _ = writeln!(
                s,
                "    <inertial>\n      <origin xyz=\"{}\" rpy=\"{}\"/>\n      <mass value=\"{}\"/>\n      \
                 <inertia ixx=\"{}\" ixy=\"0\" ixz=\"0\" iyy=\"{}\" iyz=\"0\" izz=\"{}\"/>\n    </inertial>",
                triple(c),
                triple(rpy),
                num(*m),
                num(i[0]),
                num(i[1]),
                num(i[2])
            );
        }
        let _ = writeln!(s, "  </link>");
    }
    for j in &spec.joints {
        let kind = match j.kind {
            JointType::Revolute => "revolute",
            JointType::Continuous => "continuous",
            JointType::Prismatic => "prismatic",
            JointType::Fixed => "fixed",
        };
        let _ = writeln!(
            s,
            "  <joint name=\"{}\" type=\"{kind}\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    \
             <origin xyz=\"{}\" rpy=\"{}\"/>",
            j.name,
            j.parent,
            j.child,
            triple(&j.xyz),
            triple(&j.rpy)
        );
        if j.kind != JointType::Fixed {
            let _ = writeln!(s, "    <axis xyz=\"{}\"/>", triple(&j.axis));
        }
        if matches!(j.kind, JointType::Revolute | JointType::Prismatic) {
            let _ = writeln!(
                s,
                "    <limit lower=\"-10\" upper=\"10\" effort=\"1000\" velocity=\"100\"/>"
            );
        }
        let _ = writeln!(s, "  </joint>");
    }
    s.push_str("</robot>\n");
    s
}
