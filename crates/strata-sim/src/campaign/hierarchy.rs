//! Random hierarchies for a generated robot: 1–5 levels of mixed tasks (positions,
//! orientations, poses, joints, joint sums, manipulability), tanks, clutch, set-point
//! steps, pushes and walls, written as the `[[levels]]`, `[[setpoints]]` and
//! `[[external]]` parts of a scenario file (`docs/scenario-format.md`).
//!
//! Targets, walls and rank decisions use the robot's kinematics at its initial
//! configuration. Gains are drawn from ranges a 50 Hz sampled controller holds on the
//! robots of [`super::robot`]: 10–100 N/m, 0.5–5 Nm/rad, joints 1–6 Nm/rad (prismatic
//! 10–60 N/m). A level gets a damping ratio only where its stacked Jacobian has full row
//! rank at the start (else a constant diagonal damping): a dependent task (one that
//! repeats another of the same level), a manipulability task or a singular start make it
//! constant.

use super::rng::Rng;
use super::robot::{num, JointType, RobotSpec};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6xX, Rotation3, Unit, Vector3};
use std::fmt::Write;
use strata_dynamics::{Data, Model, ReferenceFrame};

/// What a generated hierarchy contains.
#[derive(Clone, Debug, Default)]
pub struct HierarchyTraits {
    /// Number of levels.
    pub levels: usize,
    /// `Σ m_i`: the sum of the levels' task dimensions.
    pub task_dims: usize,
    /// Some task repeats another (the same frame or joints on the same or a higher level).
    pub dependent: bool,
    /// Number of pushes (wrenches or joint torques).
    pub pushes: usize,
    /// Number of walls.
    pub walls: usize,
    /// Number of set-point steps.
    pub setpoint_steps: usize,
}

/// The kinematics of the robot at its initial configuration.
pub struct Kinematics<'a> {
    /// The model (any masses: only its kinematics is used).
    pub model: &'a Model,
    /// Its data after `update_kinematics` at `q0`.
    pub data: &'a Data,
    /// The initial configuration, in the model's joint order.
    pub q0: &'a DVector<f64>,
}

impl Kinematics<'_> {
    fn frame(&self, name: &str) -> Option<usize> {
        self.model.frame_index(name).ok()
    }

    fn position(&self, frame: &str) -> Vector3<f64> {
        self.frame(frame).map_or_else(Vector3::zeros, |f| {
            strata_dynamics::frame_placement(self.model, self.data, f).translation
        })
    }

    fn rotation(&self, frame: &str) -> Matrix3<f64> {
        self.frame(frame).map_or_else(Matrix3::identity, |f| {
            strata_dynamics::frame_placement(self.model, self.data, f).rotation
        })
    }

    fn jacobian(&self, frame: &str) -> Matrix6xX<f64> {
        let mut j = Matrix6xX::zeros(self.model.nv());
        if let Some(f) = self.frame(frame) {
            let r = strata_dynamics::frame_jacobian(
                self.model,
                self.data,
                f,
                ReferenceFrame::LocalWorldAligned,
                &mut j,
            );
            if r.is_err() {
                j.fill(0.0);
            }
        }
        j
    }

    fn joint(&self, name: &str) -> usize {
        self.model.joint_index(name).unwrap_or(0)
    }
}

/// The units of one task dimension (for gains and constant damping).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Dim {
    Translation,
    Rotation,
    Revolute,
    Prismatic,
    Sum,
    Manipulability,
}

/// What a task is about (to repeat it as a dependent task).
#[derive(Clone, Debug)]
enum Subject {
    Position(String, Vec<usize>),
    Orientation(String),
    Pose(String),
    Joints(Vec<String>),
    JointSum(Vec<String>),
    Manipulability(String, Vec<usize>),
}

/// One generated task entry.
struct Task {
    subject: Subject,
    /// Its `[[levels.tasks]]` text.
    text: String,
    dims: Vec<Dim>,
    /// Jacobian rows at `q0` (none for manipulability).
    rows: Vec<Vec<f64>>,
    /// Per task of the entry (a pose is two): the target, where a set-point step may
    /// change it (Euclidean coordinates only).
    slots: Vec<Option<Vec<f64>>>,
}

const AXES: [&str; 3] = ["x", "y", "z"];
const ROWS: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

fn list(v: &[f64]) -> String {
    let s: Vec<String> = v.iter().map(|x| num(*x)).collect();
    format!("[{}]", s.join(", "))
}

fn names(v: &[String]) -> String {
    let s: Vec<String> = v.iter().map(|x| format!("\"{x}\"")).collect();
    format!("[{}]", s.join(", "))
}

/// A rotation matrix row by row, in full precision (the loader checks `RᵀR = I` to 1e-6).
fn rotation_rows(r: &Matrix3<f64>) -> String {
    let rows: Vec<String> = (0..3)
        .map(|i| format!("[{:?}, {:?}, {:?}]", r[(i, 0)], r[(i, 1)], r[(i, 2)]))
        .collect();
    format!("[{}]", rows.join(", "))
}

/// `r` turned by a random angle of up to `max` rad about a random axis.
fn turned(rng: &mut Rng, r: &Matrix3<f64>, max: f64) -> Matrix3<f64> {
    let a = rng.unit_vector();
    let axis = Unit::new_normalize(Vector3::new(a[0], a[1], a[2]));
    Rotation3::from_axis_angle(&axis, rng.range(-max, max)).into_inner() * r
}

/// The generator of one hierarchy.
struct Gen<'a, 'k> {
    rng: &'a mut Rng,
    robot: &'a RobotSpec,
    kin: &'a Kinematics<'k>,
    frames: Vec<String>,
    joints: Vec<String>,
}

impl Gen<'_, '_> {
    fn dim_of_joint(&self, name: &str) -> Dim {
        match self.robot.joint(name).map(|j| j.kind) {
            Some(JointType::Prismatic) => Dim::Prismatic,
            _ => Dim::Revolute,
        }
    }

    fn pick_frame(&mut self) -> String {
        self.frames[self.rng.below(self.frames.len())].clone()
    }

    fn pick_joints(&mut self, lo: usize, hi: usize) -> Vec<String> {
        let idx = self.rng.subset(self.joints.len(), lo, hi);
        idx.iter().map(|&i| self.joints[i].clone()).collect()
    }

    /// A new task, or (`repeat`) one about the subject of an earlier task.
    fn task(&mut self, repeat: Option<Subject>) -> Task {
        let subject = repeat.unwrap_or_else(|| self.subject());
        self.render(subject)
    }

    fn subject(&mut self) -> Subject {
        match self.rng.weighted(&[0.3, 0.1, 0.1, 0.25, 0.15, 0.1]) {
            0 => {
                let f = self.pick_frame();
                Subject::Position(f, self.rng.subset(3, 1, 3))
            }
            1 => Subject::Orientation(self.pick_frame()),
            2 => Subject::Pose(self.pick_frame()),
            3 if self.rng.chance(0.2) => Subject::Joints(self.joints.clone()),
            3 => Subject::Joints(self.pick_joints(1, 6)),
            4 => Subject::JointSum(self.pick_joints(2, 4)),
            _ => {
                let f = self.pick_frame();
                let rows = if self.rng.chance(0.5) {
                    self.rng.subset(3, 2, 3)
                } else {
                    self.rng.subset(6, 2, 4.min(self.joints.len()))
                };
                Subject::Manipulability(f, rows)
            }
        }
    }

    fn render(&mut self, subject: Subject) -> Task {
        let mut text = String::from("[[levels.tasks]]\n");
        let (dims, rows, slots) = match &subject {
            Subject::Position(f, axes) => self.position(&mut text, f, axes),
            Subject::Orientation(f) => self.orientation(&mut text, f),
            Subject::Pose(f) => self.pose(&mut text, f),
            Subject::Joints(j) => self.joints_task(&mut text, j),
            Subject::JointSum(j) => self.joint_sum(&mut text, j),
            Subject::Manipulability(f, r) => {
                let k = self.rng.range(1.0, 10.0);
                let rows: Vec<String> = r.iter().map(|&i| ROWS[i].to_string()).collect();
                let _ = writeln!(
                    text,
                    "kind = \"manipulability\"\nframe = \"{f}\"\nrows = {}\nstiffness = {}",
                    names(&rows),
                    num(k)
                );
                (vec![Dim::Manipulability], Vec::new(), vec![None])
            }
        };
        Task {
            subject,
            text,
            dims,
            rows,
            slots,
        }
    }

    /// A frame position along `axes`: bilateral (target offset by up to 6 cm, or the
    /// initial value) or, on one axis, sometimes a unilateral spring.
    fn position(&mut self, text: &mut String, f: &str, axes: &[usize]) -> TaskParts {
        let p = self.kin.position(f);
        let j = self.kin.jacobian(f);
        let x0: Vec<f64> = axes.iter().map(|&a| p[a]).collect();
        let ax: Vec<String> = axes.iter().map(|&a| AXES[a].to_string()).collect();
        let _ = writeln!(
            text,
            "kind = \"position\"\nframe = \"{f}\"\naxes = {}",
            names(&ax)
        );
        let rows = axes.iter().map(|&a| row(&j, a)).collect();
        let dims = vec![Dim::Translation; axes.len()];
        if axes.len() == 1 && self.rng.chance(0.2) {
            let active = if self.rng.chance(0.5) {
                "below"
            } else {
                "above"
            };
            let bound = x0[0] + self.rng.range(-0.03, 0.03);
            let _ = writeln!(
                text,
                "stiffness = {{ k = {}, bound = {}, active = \"{active}\" }}",
                num(self.rng.range(10.0, 100.0)),
                num(bound)
            );
            return (dims, rows, vec![None]);
        }
        let _ = writeln!(text, "stiffness = {}", self.gain(axes.len(), 10.0, 100.0));
        let target = if self.rng.chance(0.7) {
            let t: Vec<f64> = x0.iter().map(|x| x + self.rng.range(-0.06, 0.06)).collect();
            let _ = writeln!(text, "target = {}", list(&t));
            t
        } else {
            x0
        };
        (dims, rows, vec![Some(target)])
    }

    fn orientation(&mut self, text: &mut String, f: &str) -> TaskParts {
        let j = self.kin.jacobian(f);
        let _ = writeln!(
            text,
            "kind = \"orientation\"\nframe = \"{f}\"\nstiffness = {}",
            num(self.rng.range(0.5, 5.0))
        );
        if self.rng.chance(0.4) {
            let r = turned(self.rng, &self.kin.rotation(f), 0.3);
            let _ = writeln!(text, "target = {}", rotation_rows(&r));
        }
        let rows = (3..6).map(|a| row(&j, a)).collect();
        (vec![Dim::Rotation; 3], rows, vec![None])
    }

    fn pose(&mut self, text: &mut String, f: &str) -> TaskParts {
        let p = self.kin.position(f);
        let j = self.kin.jacobian(f);
        let _ = writeln!(
            text,
            "kind = \"pose\"\nframe = \"{f}\"\nstiffness = {}\nrotational_stiffness = {}",
            self.gain(3, 10.0, 100.0),
            num(self.rng.range(0.5, 5.0))
        );
        let mut target: Vec<f64> = p.iter().copied().collect();
        if self.rng.chance(0.6) {
            for t in &mut target {
                *t += self.rng.range(-0.05, 0.05);
            }
            let _ = writeln!(text, "target = {}", list(&target));
        }
        if self.rng.chance(0.3) {
            let r = turned(self.rng, &self.kin.rotation(f), 0.3);
            let _ = writeln!(text, "target_rotation = {}", rotation_rows(&r));
        }
        let mut dims = vec![Dim::Translation; 3];
        dims.extend([Dim::Rotation; 3]);
        let rows = (0..6).map(|a| row(&j, a)).collect();
        (dims, rows, vec![Some(target), None])
    }

    fn joints_task(&mut self, text: &mut String, js: &[String]) -> TaskParts {
        let all = js.len() == self.joints.len() && self.rng.chance(0.5);
        let dims: Vec<Dim> = js.iter().map(|j| self.dim_of_joint(j)).collect();
        let k: Vec<f64> = dims.iter().map(|d| self.joint_gain(*d)).collect();
        let sel = if all {
            "\"all\"".to_string()
        } else {
            names(js)
        };
        let _ = writeln!(
            text,
            "kind = \"joints\"\njoints = {sel}\nstiffness = {}",
            list(&k)
        );
        let n = self.kin.model.nv();
        let mut rows = Vec::new();
        let mut x0 = Vec::new();
        for name in js {
            let i = self.kin.joint(name);
            let mut r = vec![0.0; n];
            r[i] = 1.0;
            rows.push(r);
            x0.push(self.kin.q0[i]);
        }
        let target = if self.rng.chance(0.6) {
            let t: Vec<f64> = x0
                .iter()
                .zip(&dims)
                .map(|(x, d)| x + self.rng.range(-1.0, 1.0) * joint_step(*d))
                .collect();
            let _ = writeln!(text, "target = {}", list(&t));
            t
        } else {
            x0
        };
        (dims, rows, vec![Some(target)])
    }

    fn joint_sum(&mut self, text: &mut String, js: &[String]) -> TaskParts {
        let _ = writeln!(
            text,
            "kind = \"joint_sum\"\njoints = {}\nstiffness = {}",
            names(js),
            num(self.rng.range(1.0, 5.0))
        );
        let n = self.kin.model.nv();
        let mut r = vec![0.0; n];
        let mut s = 0.0;
        for name in js {
            let i = self.kin.joint(name);
            r[i] = 1.0;
            s += self.kin.q0[i];
        }
        if self.rng.chance(0.5) {
            s += self.rng.range(-0.3, 0.3);
            let _ = writeln!(text, "target = [{}]", num(s));
        }
        (vec![Dim::Sum], vec![r], vec![Some(vec![s])])
    }

    /// A scalar or diagonal gain of dimension `dim` in `[lo, hi)`.
    fn gain(&mut self, dim: usize, lo: f64, hi: f64) -> String {
        if dim == 1 || self.rng.chance(0.5) {
            num(self.rng.range(lo, hi))
        } else {
            let v: Vec<f64> = (0..dim).map(|_| self.rng.range(lo, hi)).collect();
            list(&v)
        }
    }

    fn joint_gain(&mut self, d: Dim) -> f64 {
        match d {
            Dim::Prismatic => self.rng.range(10.0, 60.0),
            _ => self.rng.range(1.0, 6.0),
        }
    }

    /// A constant damping for one dimension of the given units.
    fn damping(&mut self, d: Dim) -> f64 {
        match d {
            Dim::Translation | Dim::Prismatic => self.rng.range(2.0, 8.0),
            Dim::Manipulability => self.rng.range(0.5, 2.0),
            Dim::Rotation | Dim::Revolute | Dim::Sum => self.rng.range(0.1, 0.5),
        }
    }
}

/// Dimensions, Jacobian rows and set-point slots of a rendered task.
type TaskParts = (Vec<Dim>, Vec<Vec<f64>>, Vec<Option<Vec<f64>>>);

fn row(j: &Matrix6xX<f64>, r: usize) -> Vec<f64> {
    j.row(r).iter().copied().collect()
}

/// The largest step of a joint target (rad or m).
fn joint_step(d: Dim) -> f64 {
    if d == Dim::Prismatic {
        0.05
    } else {
        0.3
    }
}

/// Whether the stacked rows have full row rank with some margin (σ_min > 0.05 σ_max).
fn well_conditioned(rows: &[Vec<f64>], n: usize) -> bool {
    if rows.is_empty() || rows.len() > n {
        return false;
    }
    let m = DMatrix::from_fn(rows.len(), n, |i, j| rows[i][j]);
    let sv = m.singular_values();
    let max = sv.max();
    max > 1e-9 && sv.min() > 0.05 * max
}

/// The `[[levels]]`, `[global_tank]`, `[clutch]`, `[[setpoints]]` and `[[external]]`
/// text of a random hierarchy for `robot`, and what it contains. `duration` is the
/// scenario's.
pub fn hierarchy(
    rng: &mut Rng,
    robot: &RobotSpec,
    kin: &Kinematics,
    duration: f64,
) -> (String, HierarchyTraits) {
    let mut g = Gen {
        frames: robot.frames(),
        joints: kin.model.joint_names().map(str::to_owned).collect(),
        rng,
        robot,
        kin,
    };
    let mut out = String::new();
    let mut traits = HierarchyTraits {
        levels: g.rng.int(1, 5),
        ..Default::default()
    };
    // A single level has no local tanks to sum: the global-tank law needs its own.
    clutch_and_global_tank(g.rng, traits.levels == 1, &mut out);
    let mut subjects: Vec<Subject> = Vec::new();
    // Per level: the set-point slots of its tasks.
    let mut slots: Vec<Vec<Option<Vec<f64>>>> = Vec::new();
    for li in 0..traits.levels {
        let count = 1 + g.rng.weighted(&[0.6, 0.3, 0.1]);
        let mut tasks = Vec::new();
        let mut dependent_here = false;
        let level_start = subjects.len();
        for _ in 0..count {
            let repeat =
                (!subjects.is_empty() && g.rng.chance(0.12)).then(|| g.rng.below(subjects.len()));
            if let Some(k) = repeat {
                traits.dependent = true;
                dependent_here |= k >= level_start;
            }
            let t = g.task(repeat.map(|k| subjects[k].clone()));
            subjects.push(t.subject.clone());
            tasks.push(t);
        }
        let dims: Vec<Dim> = tasks.iter().flat_map(|t| t.dims.clone()).collect();
        let rows: Vec<Vec<f64>> = tasks.iter().flat_map(|t| t.rows.clone()).collect();
        traits.task_dims += dims.len();
        let ratio_ok = !dependent_here
            && !robot.singular_start
            && !dims.contains(&Dim::Manipulability)
            && well_conditioned(&rows, kin.model.nv());
        let _ = writeln!(out, "\n[[levels]]\nname = \"level{}\"", li + 1);
        if ratio_ok && g.rng.chance(0.7) {
            let _ = writeln!(
                out,
                "damping = {{ ratio = {} }}",
                num(g.rng.range(0.5, 1.0))
            );
        } else {
            let d: Vec<f64> = dims.iter().map(|d| g.damping(*d)).collect();
            let _ = writeln!(out, "damping = {}", list(&d));
        }
        if li > 0 {
            let drift = if g.rng.chance(0.3) {
                0.0
            } else {
                g.rng.range(1.0, 10.0)
            };
            let _ = writeln!(out, "drift_gain = {}\ntank = {}", num(drift), tank(g.rng));
        }
        for t in &tasks {
            out.push_str(&t.text);
        }
        slots.push(tasks.into_iter().flat_map(|t| t.slots).collect());
    }
    traits.setpoint_steps = setpoints(g.rng, &slots, duration, &mut out);
    traits.pushes = pushes(&mut g, duration, &mut out);
    traits.walls = walls(&mut g, duration, &mut out);
    (out, traits)
}

/// A local tank `{ initial, max, min }`: 0.2–5 J, empty, full or in between.
fn tank(rng: &mut Rng) -> String {
    let max = rng.range(0.2, 5.0);
    let initial = match rng.weighted(&[0.2, 0.3, 0.5]) {
        0 => 0.0,
        1 => max,
        _ => rng.range(0.0, max),
    };
    let min = max * rng.range(0.01, 0.2);
    format!(
        "{{ initial = {}, max = {}, min = {} }}",
        num(initial),
        num(max),
        num(min)
    )
}

fn clutch_and_global_tank(rng: &mut Rng, need_global: bool, out: &mut String) {
    if rng.chance(0.3) {
        let _ = writeln!(
            out,
            "\n[clutch]\nkind = \"smooth\"\nband = {}",
            num(rng.range(0.01, 0.2))
        );
    }
    if need_global || rng.chance(0.4) {
        let max = rng.range(0.5, 10.0);
        let initial = if rng.chance(0.3) {
            0.0
        } else {
            rng.range(0.0, max)
        };
        let _ = writeln!(
            out,
            "\n[global_tank]\ninitial = {}\nmax = {}\nmin = {}",
            num(initial),
            num(max),
            num(max * rng.range(0.01, 0.2))
        );
    }
}

/// Up to two set-point steps of tasks with Euclidean targets; returns how many.
fn setpoints(
    rng: &mut Rng,
    slots: &[Vec<Option<Vec<f64>>>],
    duration: f64,
    out: &mut String,
) -> usize {
    let candidates: Vec<(usize, usize, &Vec<f64>)> = slots
        .iter()
        .enumerate()
        .flat_map(|(l, s)| {
            s.iter()
                .enumerate()
                .filter_map(move |(t, x)| x.as_ref().map(|x| (l, t, x)))
        })
        .collect();
    if candidates.is_empty() || !rng.chance(0.4) {
        return 0;
    }
    let count = rng.int(1, 2);
    let mut times: Vec<f64> = (0..count).map(|_| rng.range(0.1, 0.7) * duration).collect();
    times.sort_by(f64::total_cmp);
    for t in times {
        let (l, k, x) = candidates[rng.below(candidates.len())];
        let target: Vec<f64> = x.iter().map(|v| v + rng.range(-0.08, 0.08)).collect();
        let _ = writeln!(
            out,
            "\n[[setpoints]]\ntime = {}\nlevel = {}\ntask = {}\ntarget = {}",
            num(t),
            l + 1,
            k + 1,
            list(&target)
        );
    }
    count
}

/// Up to two pushes: a wrench on a link or torques on joints; returns how many.
fn pushes(g: &mut Gen, duration: f64, out: &mut String) -> usize {
    if !g.rng.chance(0.35) {
        return 0;
    }
    let count = g.rng.int(1, 2);
    for _ in 0..count {
        // On the 1 ms grid of the plant's RK4 step: a load that switches inside a step
        // costs the integrator (not the controller) energy accuracy.
        let ms = |x: f64| (x * 1000.0).round() / 1000.0;
        let start = ms(g.rng.range(0.05, 0.5) * duration);
        let len = ms(g.rng.range(0.05, 0.2));
        let ramp = if g.rng.chance(0.5) {
            ms(g.rng.range(0.0, 0.5) * len)
        } else {
            0.0
        };
        let _ = writeln!(
            out,
            "\n[[external]]\nstart = {}\nend = {}\nramp = {}",
            num(start),
            num(start + len),
            num(ramp)
        );
        if g.rng.chance(0.7) {
            let f = g.pick_frame();
            let d = g.rng.unit_vector();
            let m = g.rng.range(2.0, 20.0);
            let _ = writeln!(
                out,
                "frame = \"{f}\"\nforce = {}",
                list(&[d[0] * m, d[1] * m, d[2] * m])
            );
            if g.rng.chance(0.3) {
                let d = g.rng.unit_vector();
                let _ = writeln!(out, "moment = {}", list(&[d[0], d[1], d[2]]));
            }
        } else {
            let js = g.pick_joints(1, 3);
            let parts: Vec<String> = js
                .iter()
                .map(|j| {
                    let t = g.rng.range(0.2, 2.0);
                    format!("{j} = {}", num(g.rng.sign(t)))
                })
                .collect();
            let _ = writeln!(out, "joint_torques = {{ {} }}", parts.join(", "));
        }
    }
    count
}

/// At most one wall, 0–1.5 cm from a link's initial position (sometimes touching it);
/// returns how many.
fn walls(g: &mut Gen, duration: f64, out: &mut String) -> usize {
    if !g.rng.chance(0.2) {
        return 0;
    }
    let f = g.pick_frame();
    let p = g.kin.position(&f);
    let n = g.rng.unit_vector();
    let gap = g.rng.range(-0.003, 0.015);
    let point = [p[0] - gap * n[0], p[1] - gap * n[1], p[2] - gap * n[2]];
    let _ = writeln!(
        out,
        "\n[[external]]\nstart = 0.0\nend = {}\nframe = \"{f}\"\n\
         wall = {{ point = {}, normal = {}, stiffness = {}, damping = {} }}",
        num(duration),
        list(&point),
        list(&n),
        num(g.rng.range(500.0, 3000.0)),
        num(if g.rng.chance(0.5) {
            0.0
        } else {
            g.rng.range(0.0, 20.0)
        })
    );
    1
}
