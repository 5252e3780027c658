//! What the task figures plot for a level, and in which unit: the unit of a coordinate
//! follows from its task (positions in m, orientations in rad, joints in rad or m by joint
//! type, manipulability without a unit), and signals of one quantity and unit share a
//! panel, at most [`PER_PANEL`] to a panel.

use crate::scenario::{LevelDef, Scenario, TaskKind};
use crate::sim::Run;
use strata_control::geometry::rotation_difference;
use strata_control::Stiffness;
use strata_dynamics::model::DofKind;

/// Most signals in one panel (each gets its own colour).
pub const PER_PANEL: usize = 7;

/// Physical unit of a coordinate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Unit {
    /// Metres.
    Metre,
    /// Radians.
    Radian,
    /// No unit (manipulability).
    None,
    /// Metres and radians in one norm.
    Mixed,
}

impl Unit {
    /// The bracketed unit of an axis label.
    pub fn bracket(self) -> &'static str {
        match self {
            Unit::Metre => "[m]",
            Unit::Radian => "[rad]",
            Unit::None => "[-]",
            Unit::Mixed => "[m, rad]",
        }
    }

    fn join(self, other: Unit) -> Unit {
        if self == other {
            self
        } else {
            Unit::Mixed
        }
    }
}

/// Unit of a joint's position.
fn joint_unit(sc: &Scenario, name: &str) -> Unit {
    match sc.model.bodies().iter().find(|b| b.joint_name == name) {
        Some(b) if b.kind == DofKind::Prismatic => Unit::Metre,
        _ => Unit::Radian,
    }
}

/// Unit of a task's coordinates.
fn task_unit(sc: &Scenario, kind: &TaskKind) -> Unit {
    match kind {
        TaskKind::Position { .. } => Unit::Metre,
        TaskKind::Orientation { .. } => Unit::Radian,
        TaskKind::Joints(j) | TaskKind::JointSum(j) => j
            .iter()
            .map(|n| joint_unit(sc, n))
            .reduce(Unit::join)
            .unwrap_or(Unit::Radian),
        TaskKind::Manipulability { .. } => Unit::None,
    }
}

/// Unit of a level's error and deviation norms.
pub fn level_unit(sc: &Scenario, l: &LevelDef) -> Unit {
    l.tasks
        .iter()
        .map(|t| task_unit(sc, &t.kind))
        .reduce(Unit::join)
        .unwrap_or(Unit::None)
}

/// How a signal is computed from a run's log (column offsets within the level's
/// coordinates `x_i_k`, `xd_i_k`, 1-based `k`).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Source {
    /// `x_k − x_k^d`.
    Component(usize),
    /// `‖x − x^d‖` over `len` coordinates from `k`.
    Norm(usize, usize),
    /// Rotation angle of `R R_dᵀ` (9 coordinates from `k`).
    Angle(usize),
    /// `x_k` itself.
    Value(usize),
}

/// One plotted signal of a level.
#[derive(Clone, Debug, PartialEq)]
pub struct Signal {
    /// Legend text.
    pub name: String,
    /// Unit.
    pub unit: Unit,
    /// The quantity, for the axis label (`position error`, `joint`, …).
    pub quantity: String,
    /// What the caption says is shown.
    pub shows: String,
    /// Signals of the same group share panels.
    pub group: String,
    /// The limb of a joint (the name without its index), the name otherwise: a group too
    /// large for one panel is split between limbs.
    pub limb: String,
    /// A unilateral bound drawn as a reference line (the signal is then a value).
    pub bound: Option<f64>,
    source: Source,
}

/// A joint name without its digits and the separators they leave at its ends
/// (`left_arm_3` → `left_arm`, `wrist_1_joint` → `wrist__joint`), so that the joints of
/// one limb share a key.
fn limb(name: &str) -> String {
    let s: String = name.chars().filter(|c| !c.is_ascii_digit()).collect();
    let t = s.trim_matches(['_', '-', ' ']);
    if t.is_empty() {
        name.to_string()
    } else {
        t.to_string()
    }
}

/// The signals of level `l`: a position task's components when the level has at most
/// three position coordinates (else its error norm), an orientation's rotation angle,
/// every joint of a joint task, a unilateral task's coordinate with its bound.
pub fn level_signals(sc: &Scenario, l: &LevelDef) -> Vec<Signal> {
    let positions: usize = l
        .tasks
        .iter()
        .map(|t| match &t.kind {
            TaskKind::Position { axes, .. } => axes.len(),
            _ => 0,
        })
        .sum();
    let mut out = Vec::new();
    let mut k = 1;
    for (ti, t) in l.tasks.iter().enumerate() {
        let unit = task_unit(sc, &t.kind);
        let sig = |name: String, quantity: &str, shows: &str, group: &str, source| Signal {
            limb: name.clone(),
            name,
            unit,
            quantity: quantity.into(),
            shows: shows.into(),
            group: group.into(),
            bound: None,
            source,
        };
        if let Stiffness::Unilateral {
            bound,
            active_below,
            ..
        } = t.stiffness
        {
            let label = t.kind.label();
            let side = if active_below { "below" } else { "above" };
            out.push(Signal {
                bound: Some(bound),
                ..sig(
                    label.clone(),
                    &label,
                    &format!("{label} (its spring acts {side} {bound}, dotted)"),
                    &label,
                    Source::Value(k),
                )
            });
            k += 1;
            continue;
        }
        match &t.kind {
            TaskKind::Position { frame, axes } if positions <= 3 => {
                for (j, a) in axes.iter().enumerate() {
                    let axis = ["x", "y", "z"][*a];
                    out.push(sig(
                        format!("{frame} {axis}"),
                        "position error",
                        "x − x_d",
                        frame,
                        Source::Component(k + j),
                    ));
                }
                k += axes.len();
            }
            TaskKind::Position { frame, axes } => {
                out.push(sig(
                    frame.clone(),
                    "position error",
                    "‖p − p_d‖",
                    "position",
                    Source::Norm(k, axes.len()),
                ));
                k += axes.len();
            }
            TaskKind::Orientation { frame } => {
                out.push(sig(
                    frame.clone(),
                    "orientation error",
                    "angle of R R_dᵀ",
                    "orientation",
                    Source::Angle(k),
                ));
                k += 9;
            }
            TaskKind::Joints(j) => {
                for (n, name) in j.iter().enumerate() {
                    out.push(Signal {
                        unit: joint_unit(sc, name),
                        limb: limb(name),
                        ..sig(
                            name.clone(),
                            "joint error",
                            "q − q_d",
                            &format!("joints {ti}"),
                            Source::Component(k + n),
                        )
                    });
                }
                k += j.len();
            }
            kind => {
                let label = kind.label();
                let quantity = match kind {
                    TaskKind::Manipulability { .. } => "manipulability error",
                    _ => "joint sum error",
                };
                out.push(sig(
                    label.clone(),
                    quantity,
                    "x − x_d",
                    &label,
                    Source::Component(k),
                ));
                k += 1;
            }
        }
    }
    out
}

/// The signals of one panel.
pub struct PanelSignals {
    /// The limb all of them belong to, when their group needed several panels.
    pub limb: Option<String>,
    /// Signals, at most [`PER_PANEL`].
    pub signals: Vec<Signal>,
}

/// `signals` grouped into panels: one quantity, unit and group per panel, in the order
/// of first appearance. A group of more than [`PER_PANEL`] signals is split between
/// limbs (consecutive limbs share a panel while they fit; a limb too large for one is
/// split evenly).
pub fn panels(signals: Vec<Signal>) -> Vec<PanelSignals> {
    let mut groups: Vec<Vec<Signal>> = Vec::new();
    for s in signals {
        let same = |g: &Vec<Signal>| {
            let f = &g[0];
            f.group == s.group && f.unit == s.unit && f.quantity == s.quantity
        };
        match groups.iter_mut().find(|g| same(g)) {
            Some(g) => g.push(s),
            None => groups.push(vec![s]),
        }
    }
    let mut out = Vec::new();
    for g in groups {
        if g.len() <= PER_PANEL {
            out.push(PanelSignals {
                limb: None,
                signals: g,
            });
            continue;
        }
        // Runs of one limb, each cut evenly into pieces that fit.
        let mut runs: Vec<Vec<Signal>> = Vec::new();
        for s in g {
            match runs.last_mut() {
                Some(r) if r[0].limb == s.limb => r.push(s),
                _ => runs.push(vec![s]),
            }
        }
        let mut pieces: Vec<Vec<Signal>> = Vec::new();
        for r in runs {
            let per = r.len().div_ceil(r.len().div_ceil(PER_PANEL));
            pieces.extend(r.chunks(per).map(<[Signal]>::to_vec));
        }
        // Consecutive pieces packed while they fit.
        let mut packed: Vec<Vec<Signal>> = Vec::new();
        for p in pieces {
            match packed.last_mut() {
                Some(last) if last.len() + p.len() <= PER_PANEL => last.extend(p),
                _ => packed.push(p),
            }
        }
        for signals in packed {
            let limb =
                Some(signals[0].limb.clone()).filter(|l| signals.iter().all(|s| &s.limb == l));
            out.push(PanelSignals { limb, signals });
        }
    }
    out
}

impl Signal {
    /// The signal's values over a run's log of level `lvl` (1-based).
    pub fn values(&self, run: &Run, lvl: usize) -> Vec<f64> {
        let col = |p: &str, k: usize| {
            run.log
                .column(&format!("{p}_{lvl}_{k}"))
                .unwrap_or_default()
        };
        match self.source {
            Source::Component(k) => {
                let (x, xd) = (col("x", k), col("xd", k));
                x.iter().zip(&xd).map(|(a, b)| a - b).collect()
            }
            Source::Value(k) => col("x", k),
            Source::Norm(k, len) => {
                let cols: Vec<(Vec<f64>, Vec<f64>)> =
                    (k..k + len).map(|c| (col("x", c), col("xd", c))).collect();
                let n = cols.first().map_or(0, |c| c.0.len());
                (0..n)
                    .map(|r| {
                        cols.iter()
                            .map(|(x, xd)| (x[r] - xd[r]).powi(2))
                            .sum::<f64>()
                            .sqrt()
                    })
                    .collect()
            }
            Source::Angle(k) => {
                let cols: Vec<(Vec<f64>, Vec<f64>)> =
                    (k..k + 9).map(|c| (col("x", c), col("xd", c))).collect();
                let n = cols
                    .iter()
                    .map(|c| c.0.len().min(c.1.len()))
                    .min()
                    .unwrap_or(0);
                (0..n)
                    .map(|r| {
                        let x: Vec<f64> = cols.iter().map(|c| c.0[r]).collect();
                        let xd: Vec<f64> = cols.iter().map(|c| c.1[r]).collect();
                        rotation_difference(&x, &xd).norm()
                    })
                    .collect()
            }
        }
    }

    /// Whether the signal is a norm (at least zero), so that its axis starts at 0.
    pub fn is_norm(&self) -> bool {
        matches!(self.source, Source::Norm(..) | Source::Angle(_))
    }
}

#[cfg(test)]
mod tests {
    use super::{limb, panels, Signal, Source, Unit, PER_PANEL};

    #[test]
    fn joints_of_a_limb_share_a_name() {
        assert_eq!(limb("left_arm_7"), "left_arm");
        assert_eq!(limb("torso_1"), "torso");
        assert_eq!(limb("joint2"), "joint");
        assert_eq!(limb("wrist_1_joint"), "wrist__joint");
        assert_eq!(limb("elbow"), "elbow");
    }

    fn joints(names: &[&str]) -> Vec<Signal> {
        names
            .iter()
            .enumerate()
            .map(|(k, n)| Signal {
                name: n.to_string(),
                unit: Unit::Radian,
                quantity: "joint error".into(),
                shows: "q − q_d".into(),
                group: "joints 0".into(),
                limb: limb(n),
                bound: None,
                source: Source::Component(k + 1),
            })
            .collect()
    }

    fn names(p: &super::PanelSignals) -> Vec<&str> {
        p.signals.iter().map(|s| s.name.as_str()).collect()
    }

    /// Up to seven joints share one panel whatever their names; more are split between
    /// limbs (torso, left arm, right arm) and a long limb evenly.
    #[test]
    fn joint_panels_follow_limbs() {
        let ur5 = [
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
        ];
        let p = panels(joints(&ur5));
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].limb, None);
        let mut body: Vec<String> = (1..=3).map(|k| format!("torso_{k}")).collect();
        for side in ["left", "right"] {
            body.extend((1..=7).map(|k| format!("{side}_arm_{k}")));
        }
        let refs: Vec<&str> = body.iter().map(String::as_str).collect();
        let p = panels(joints(&refs));
        let limbs: Vec<Option<&str>> = p.iter().map(|q| q.limb.as_deref()).collect();
        assert_eq!(limbs, [Some("torso"), Some("left_arm"), Some("right_arm")]);
        assert_eq!(names(&p[0]), ["torso_1", "torso_2", "torso_3"]);
        let long: Vec<String> = (1..=10).map(|k| format!("finger_{k}")).collect();
        let refs: Vec<&str> = long.iter().map(String::as_str).collect();
        let p = panels(joints(&refs));
        assert_eq!(
            p.iter().map(|q| q.signals.len()).collect::<Vec<_>>(),
            [5, 5]
        );
        assert!(p.iter().all(|q| q.signals.len() <= PER_PANEL));
    }
}
