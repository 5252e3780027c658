//! The runtime state of one priority level: its tasks' coordinates and set-points, the
//! virtual coordinates `x̂_i` of the tank laws, its gains, and what the last evaluation
//! computed (velocities, potential, force, energies).

use super::tank::Tank;
use crate::config::{
    damping_spec, stiffness_block, ControllerKind, Damping, LevelSpec, Stiffness, TankParams,
};
use crate::error::{invalid, ControlError, Result};
use crate::geometry::rotation_retract;
use crate::task::{Geometry, Task};
use nalgebra::{DMatrix, DVector};
use strata_linalg::modal::ModalDamping;
use strata_linalg::strided::MatMut;

/// The potential of one task block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum PotentialKind {
    /// `½ (x − x_d)ᵀ K (x − x_d)`.
    Quadratic,
    /// `k (1 − cos θ)` on SO(3).
    Rotation(f64),
    /// `½ k (x − bound)²` where the bound is violated, 0 elsewhere.
    Unilateral { k: f64, bound: f64, below: bool },
}

/// Where one task's numbers sit in its level's vectors.
#[derive(Clone, Debug)]
pub(crate) struct Block {
    pub(crate) geometry: Geometry,
    /// Offset in the coordinate vectors (`x`, `x̂`, target).
    pub(crate) coord: usize,
    /// Offset in the velocity vectors (`ẋ`, `F`, …).
    pub(crate) vel: usize,
    pub(crate) dim: usize,
    pub(crate) potential: PotentialKind,
}

/// One level of the last evaluation (read through [`Controller::levels`](crate::Controller::levels)).
#[derive(Clone, Debug)]
pub struct LevelState {
    pub(crate) blocks: Vec<Block>,
    pub(crate) x: DVector<f64>,
    pub(crate) target: DVector<f64>,
    pub(crate) x_hat: DVector<f64>,
    /// Stiffness of the quadratic blocks (zero elsewhere).
    pub(crate) k_quad: DMatrix<f64>,
    /// `K_i` for the damping design (tangent stiffness of rotations and unilateral springs).
    pub(crate) k_design: DMatrix<f64>,
    /// The given damping matrix (zeros when designed from a ratio).
    pub(crate) damping: DMatrix<f64>,
    pub(crate) damping_ratio: Option<f64>,
    pub(crate) drift_gain: f64,
    pub(crate) x_dot: DVector<f64>,
    pub(crate) kappa: DVector<f64>,
    pub(crate) w: DVector<f64>,
    pub(crate) w_hat: DVector<f64>,
    pub(crate) x_hat_dot: DVector<f64>,
    pub(crate) force: DVector<f64>,
    pub(crate) grad: DVector<f64>,
    pub(crate) diff: DVector<f64>,
    pub(crate) tmp_m: DVector<f64>,
    pub(crate) tmp_m2: DVector<f64>,
    pub(crate) tau_p: DVector<f64>,
    /// `γ V_i` and `V_i` of the last evaluation (`γ` the port scale).
    pub(crate) potential: f64,
    pub(crate) potential_unscaled: f64,
    /// The controller's port scale `γ` (one for all levels, [`crate::port`]), copied here
    /// for the potential and the damping.
    pub(crate) port_scale: f64,
    pub(crate) error: f64,
    pub(crate) deviation: f64,
    /// Local tank (levels 2…r of the local-tank law).
    pub(crate) tank: Option<Tank>,
    pub(crate) beta: f64,
    /// Tank flow `x̂̇ᵀDx̂̇ + βŵᵀF` of the last evaluation (0 on levels without `x̂`).
    pub(crate) flow: f64,
    pub(crate) kinetic: f64,
    pub(crate) rank: usize,
    /// Whether the level has tank dynamics (`x̂_i`, levels 2…r of the tank laws).
    pub(crate) tanked: bool,
    /// Every task of the level has a constant Jacobian ([`Task::constant_jacobian`]),
    /// and whether `J`, `J̇` in the decoupling already hold it.
    pub(crate) jacobian_constant: bool,
    pub(crate) jacobian_held: bool,
    /// Whether the next step evaluates `J̇` (not on a level that took the remaining-space
    /// basis, which never reads it; see [`Task::evaluate_jacobian`]).
    pub(crate) rate_needed: bool,
    /// Modal damping design workspace, warm-started from the previous step's modes.
    pub(crate) damping_design: ModalDamping,
}

impl LevelState {
    /// Validates level `li` (0-based) of a controller with law `kind` on `n` joints and
    /// allocates its state.
    pub(crate) fn new(li: usize, spec: &LevelSpec, kind: ControllerKind, n: usize) -> Result<Self> {
        let lname = format!("level {} ({})", li + 1, spec.name);
        if spec.tasks.is_empty() {
            return Err(invalid(&lname, "has no tasks"));
        }
        let tanked = li > 0 && kind != ControllerKind::Classical;
        let tank = if li > 0 && kind == ControllerKind::LocalTanks {
            let t = spec
                .tank
                .ok_or_else(|| invalid(&lname, "the local-tank controller needs a tank here"))?;
            t.validate(&format!("{lname} tank"))?;
            Some(Tank::new(t))
        } else {
            None
        };
        if tanked && !(spec.drift_gain >= 0.0 && spec.drift_gain.is_finite()) {
            return Err(invalid(&lname, "drift gain K_P must be ≥ 0"));
        }
        let mut blocks = Vec::new();
        let (mut nx, mut m) = (0, 0);
        for ts in &spec.tasks {
            let dim = ts.task.dim();
            let geometry = ts.task.geometry();
            let cl = ts.task.coord_len();
            if ts.target.len() != cl {
                return Err(ControlError::Dimension {
                    what: format!("{lname} task '{}' target", ts.task.name()),
                    expected: cl,
                    got: ts.target.len(),
                });
            }
            let potential = potential_kind(
                &format!("{lname} task '{}' stiffness", ts.task.name()),
                &ts.stiffness,
                geometry,
                dim,
            )?;
            blocks.push(Block {
                geometry,
                coord: nx,
                vel: m,
                dim,
                potential,
            });
            nx += cl;
            m += dim;
        }
        let mut k_quad = DMatrix::zeros(m, m);
        let mut k_design = DMatrix::zeros(m, m);
        let mut target = DVector::zeros(nx);
        for (ts, b) in spec.tasks.iter().zip(&blocks) {
            let what = format!("{lname} task '{}' stiffness", ts.task.name());
            let kb = stiffness_block(&what, &ts.stiffness, b.dim)?;
            k_design
                .view_mut((b.vel, b.vel), (b.dim, b.dim))
                .copy_from(&kb);
            if b.potential == PotentialKind::Quadratic {
                k_quad
                    .view_mut((b.vel, b.vel), (b.dim, b.dim))
                    .copy_from(&kb);
            }
            if ts.target.iter().any(|x| !x.is_finite()) {
                return Err(ControlError::NonFinite {
                    what: "task target",
                });
            }
            target
                .rows_mut(b.coord, ts.task.coord_len())
                .copy_from_slice(&ts.target);
        }
        let (damping, damping_ratio) = damping_spec(&format!("{lname} damping"), &spec.damping, m)?;
        let damping_design = ModalDamping::new(&k_design)
            .map_err(|e| invalid(format!("{lname} stiffness"), format!("damping design: {e}")))?;
        Ok(LevelState {
            blocks,
            x: DVector::zeros(nx),
            target,
            x_hat: DVector::zeros(nx),
            k_quad,
            k_design,
            damping,
            damping_ratio,
            drift_gain: spec.drift_gain,
            x_dot: DVector::zeros(m),
            kappa: DVector::zeros(m),
            w: DVector::zeros(m),
            w_hat: DVector::zeros(m),
            x_hat_dot: DVector::zeros(m),
            force: DVector::zeros(m),
            grad: DVector::zeros(m),
            diff: DVector::zeros(m),
            tmp_m: DVector::zeros(m),
            tmp_m2: DVector::zeros(m),
            tau_p: DVector::zeros(n),
            potential: 0.0,
            potential_unscaled: 0.0,
            port_scale: 1.0,
            error: 0.0,
            deviation: 0.0,
            tank,
            beta: 1.0,
            flow: 0.0,
            kinetic: 0.0,
            rank: 0,
            tanked,
            jacobian_constant: spec.tasks.iter().all(|t| t.task.constant_jacobian()),
            jacobian_held: false,
            rate_needed: true,
            damping_design,
        })
    }

    /// Task coordinates `x_i` (rotations as 9 row-major numbers).
    pub fn x(&self) -> &DVector<f64> {
        &self.x
    }
    /// Set-point `x_i^d`.
    pub fn target(&self) -> &DVector<f64> {
        &self.target
    }
    /// Virtual coordinates `x̂_i` (equal to `x_i` on levels without tank dynamics).
    pub fn x_hat(&self) -> &DVector<f64> {
        &self.x_hat
    }
    /// Task velocity `ẋ_i = J_i q̇`.
    pub fn x_dot(&self) -> &DVector<f64> {
        &self.x_dot
    }
    /// Own-level velocity `κ_i` (the part of `ẋ_i` in the level's directions).
    pub fn kappa(&self) -> &DVector<f64> {
        &self.kappa
    }
    /// Velocity from the higher levels, `w_i = ẋ_i − κ_i`.
    pub fn w(&self) -> &DVector<f64> {
        &self.w
    }
    /// `ŵ_i = w_i + K_P,i (x_i ⊖ x̂_i)` (14).
    pub fn w_hat(&self) -> &DVector<f64> {
        &self.w_hat
    }
    /// `x̂̇_i = κ_i + β ŵ_i` (14), or `ẋ_i` without tank dynamics.
    pub fn x_hat_dot(&self) -> &DVector<f64> {
        &self.x_hat_dot
    }
    /// Task force `F_i` (16).
    pub fn force(&self) -> &DVector<f64> {
        &self.force
    }
    /// `∂V_i/∂x` at the coordinates the force uses (tangent coordinates for rotations).
    pub fn grad(&self) -> &DVector<f64> {
        &self.grad
    }
    /// Projected torque `τ_i^p = J̄_iᵀ Z_i J_iᵀ F_i` (5); on level 1 `J_1ᵀ F_1`.
    pub fn tau_p(&self) -> &DVector<f64> {
        &self.tau_p
    }
    /// Potential `γ V_i` at the coordinates the force uses (`x̂_i` with tanks, `x_i`
    /// otherwise), as the controller stores it.
    pub fn potential(&self) -> f64 {
        self.potential
    }
    /// `‖x_i ⊖ x_i^d‖` (for unilateral blocks: the violation of the bound).
    pub fn error(&self) -> f64 {
        self.error
    }
    /// `‖x̂_i ⊖ x_i‖`.
    pub fn deviation(&self) -> f64 {
        self.deviation
    }
    /// Kinetic energy in the level's directions, `½ v_iᵀ Λ_i v_i`.
    pub fn kinetic(&self) -> f64 {
        self.kinetic
    }
    /// Rank the decoupling kept.
    pub fn rank(&self) -> usize {
        self.rank
    }
    /// Clutch `β` the level's force used (1 without a tank).
    pub fn beta(&self) -> f64 {
        self.beta
    }
    /// Tank flow `x̂̇ᵀDx̂̇ + βŵᵀF` (0 on levels without `x̂`).
    pub fn flow(&self) -> f64 {
        self.flow
    }
    /// Whether the level has tank dynamics (`x̂_i`).
    pub fn has_virtual_coordinates(&self) -> bool {
        self.tanked
    }
    /// The parameters of the level's local tank, if it has one.
    pub fn tank_params(&self) -> Option<TankParams> {
        self.tank.as_ref().map(|t| t.params)
    }
    /// Local tank energy `E_i` (0 without one).
    pub fn tank(&self) -> f64 {
        self.tank.as_ref().map_or(0.0, |t| t.energy)
    }
    /// Local tank rate `Ė_i` (0 without one).
    pub fn tank_rate(&self) -> f64 {
        self.tank.as_ref().map_or(0.0, |t| t.rate)
    }
    /// Local overflow valve `α_i` (1 open; 0 without a tank).
    pub fn alpha(&self) -> f64 {
        self.tank.as_ref().map_or(0.0, |t| t.alpha)
    }
    /// Local clutch switches so far.
    pub fn beta_switches(&self) -> u64 {
        self.tank.as_ref().map_or(0, |t| t.switches)
    }

    /// Level energy `S_i = ½ v_iᵀΛ_iv_i + V_i + E_i` (25).
    pub fn level_energy(&self) -> f64 {
        self.kinetic + self.potential + self.tank()
    }

    /// The stiffness the damping design uses (`K_i`, with the tangent stiffness of
    /// rotations and unilateral springs).
    pub fn design_stiffness(&self) -> &DMatrix<f64> {
        &self.k_design
    }

    /// For a damping ratio: the relative off-diagonal `‖offdiag(UᵀBU)‖_F / ‖B‖_F` of
    /// this step's modal design's warm start (see [`strata_linalg::modal`]); 0 otherwise.
    pub fn damping_design_residual(&self) -> f64 {
        if self.damping_ratio.is_some() {
            self.damping_design.last_residual()
        } else {
            0.0
        }
    }

    /// The damping matrix `D_i` of the last evaluation: the given matrix, or this step's
    /// modal design for a damping ratio. (Allocates: for reports and tests; the control
    /// step itself only applies `D_i` to vectors, through the design's factor.)
    pub fn damping(&self) -> DMatrix<f64> {
        let mut d = self.damping.clone();
        if self.damping_ratio.is_some() {
            // The factor exists once the controller has evaluated; before that, zeros.
            if self
                .damping_design
                .write_matrix(MatMut::from(&mut d))
                .is_err()
            {
                d.fill(0.0);
            }
        }
        d
    }

    /// Changes the set-point of task `task` (0-based).
    pub(crate) fn set_target(&mut self, task: usize, target: &[f64]) -> Result<()> {
        let b = self
            .blocks
            .get(task)
            .ok_or_else(|| invalid("set_target", "no such task"))?
            .clone();
        let len = match b.geometry {
            Geometry::Euclidean => b.dim,
            Geometry::Rotation => 9,
        };
        if target.len() != len {
            return Err(ControlError::Dimension {
                what: "set_target".into(),
                expected: len,
                got: target.len(),
            });
        }
        if target.iter().any(|x| !x.is_finite()) {
            return Err(ControlError::NonFinite { what: "target" });
        }
        self.target.rows_mut(b.coord, len).copy_from_slice(target);
        Ok(())
    }

    /// Changes the stiffness of task `task` (0-based), validated as at construction.
    pub(crate) fn set_stiffness(
        &mut self,
        what: &str,
        task: usize,
        stiffness: &Stiffness,
    ) -> Result<()> {
        let b = self
            .blocks
            .get(task)
            .ok_or_else(|| invalid("set_stiffness", "no such task"))?
            .clone();
        let potential = potential_kind(what, stiffness, b.geometry, b.dim)?;
        let kb = stiffness_block(what, stiffness, b.dim)?;
        let mut k_design = self.k_design.clone();
        k_design
            .view_mut((b.vel, b.vel), (b.dim, b.dim))
            .copy_from(&kb);
        self.damping_design
            .set_stiffness(&k_design)
            .map_err(|e| invalid(what, format!("damping design: {e}")))?;
        self.k_design = k_design;
        let quad = if potential == PotentialKind::Quadratic {
            kb
        } else {
            DMatrix::zeros(b.dim, b.dim)
        };
        self.k_quad
            .view_mut((b.vel, b.vel), (b.dim, b.dim))
            .copy_from(&quad);
        self.blocks[task].potential = potential;
        Ok(())
    }

    /// Changes the level's damping (validated).
    pub(crate) fn set_damping(&mut self, what: &str, damping: &Damping) -> Result<()> {
        let (d, ratio) = damping_spec(what, damping, self.x_dot.len())?;
        self.damping = d;
        self.damping_ratio = ratio;
        Ok(())
    }

    /// Advances `x̂_i` by one period `h` along `x̂̇_i` (rotations by the exponential map).
    pub(crate) fn advance_coordinates(&mut self, h: f64) {
        for b in &self.blocks {
            match b.geometry {
                Geometry::Euclidean => {
                    for a in 0..b.dim {
                        self.x_hat[b.coord + a] += h * self.x_hat_dot[b.vel + a];
                    }
                }
                Geometry::Rotation => {
                    let w = nalgebra::Vector3::new(
                        self.x_hat_dot[b.vel],
                        self.x_hat_dot[b.vel + 1],
                        self.x_hat_dot[b.vel + 2],
                    ) * h;
                    rotation_retract(&mut self.x_hat.as_mut_slice()[b.coord..b.coord + 9], &w);
                }
            }
        }
    }
}

/// The potential of a task with stiffness `stiffness` and coordinates of `geometry`.
pub(crate) fn potential_kind(
    what: &str,
    stiffness: &Stiffness,
    geometry: Geometry,
    dim: usize,
) -> Result<PotentialKind> {
    Ok(match (stiffness, geometry) {
        (Stiffness::Scalar(k), Geometry::Rotation) => PotentialKind::Rotation(*k),
        (Stiffness::Scalar(_) | Stiffness::Matrix(_), Geometry::Euclidean) => {
            PotentialKind::Quadratic
        }
        (
            Stiffness::Unilateral {
                k,
                bound,
                active_below,
            },
            Geometry::Euclidean,
        ) if dim == 1 => PotentialKind::Unilateral {
            k: *k,
            bound: *bound,
            below: *active_below,
        },
        _ => {
            return Err(invalid(
                what,
                "rotations take a scalar stiffness; unilateral springs need a 1-D task",
            ))
        }
    })
}

/// A level's tasks, taken out of its spec (the controller owns them next to the state).
pub(crate) fn take_tasks(spec: LevelSpec) -> Vec<Box<dyn Task>> {
    spec.tasks.into_iter().map(|t| t.task).collect()
}
