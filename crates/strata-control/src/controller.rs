//! The three controllers of the paper behind one API: classical (5), local energy tanks
//! (Section III, (13)–(22)) and one global energy tank (Section IV).
//!
//! Build once with [`Controller::new`] (validates everything, allocates everything), then
//! per cycle call [`Controller::step`] (`q`, `q̇`) → `τ`, which allocates nothing. The
//! controller state (`x̂_i`, tank energies) advances by the control period on each
//! `step`; a simulator that integrates it in continuous time uses
//! [`Controller::evaluate`] and [`Controller::write_state_derivative`] instead.
//!
//! # Tanks (SPEC §4.2)
//! `x̂̇_i = β ŵ_i + κ_i`, `ŵ_i = w_i + K_P,i (x_i ⊖ x̂_i)` (14); `F_i = −∇V_i(x̂_i) − D_i x̂̇_i`
//! (16). The tank energy `E` is integrated directly:
//! `Ė = (1 − α)(x̂̇ᵀ D x̂̇ + β ŵᵀ F)` — never divided by `s`. With `D` symmetric the flow is
//! affine in the clutch: `flow(β) = κᵀDκ + β ŵᵀ(Dκ − ∇V)`, so the largest admissible
//! `β ≤ β_clutch(E)` that keeps `E + h·flow ≥ 0` over a period `h` is explicit: the tank
//! never holds negative energy, whatever the period. The valve closes the tank at
//! `E_max` (`Ė = min(flow, 0)` there).

use crate::error::{invalid, ControlError, Result};
use crate::geometry::{rotation_difference, rotation_potential, rotation_retract};
use crate::hierarchy::{Hierarchy, DEFAULT_RANK_TOL};
use crate::task::{Geometry, Task};
use nalgebra::{DMatrix, DVector};
use strata_dynamics::{self as dynamics, Data, Model};
use strata_linalg::modal::ModalDamping;
use strata_linalg::strided::{self, MatMut, MatRef};
use strata_linalg::Op;

/// Default of [`ControllerConfig::coupling_limit`].
pub const DEFAULT_COUPLING_LIMIT: f64 = 100.0;

/// Which control law.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerKind {
    /// Eq. (5): not passive.
    Classical,
    /// One tank per level 2…r (Section III).
    LocalTanks,
    /// One tank for levels 2…r together (Section IV).
    GlobalTank,
}

/// Clutch law (15).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Clutch {
    /// `β = 0` if `E ≤ E_min`, else 1.
    Hard,
    /// `β` rises as a C¹ smoothstep from 0 at `E_min` to 1 at `E_min + band` (footnote 4).
    Smooth {
        /// Width of the transition band (J), > 0.
        band: f64,
    },
}

/// Parameters of one tank.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TankParams {
    /// Initial energy (J).
    pub initial: f64,
    /// Overflow level `E_max` (J).
    pub max: f64,
    /// Clutch level `E_min` (J).
    pub min: f64,
}

impl TankParams {
    fn validate(&self, what: &str) -> Result<()> {
        let ok = [self.initial, self.max, self.min]
            .iter()
            .all(|x| x.is_finite());
        if !ok
            || self.min < 0.0
            || self.max < self.min
            || self.initial < 0.0
            || self.initial > self.max
        {
            return Err(invalid(
                what,
                format!(
                    "need 0 ≤ E_min ≤ E_max and 0 ≤ E_init ≤ E_max (got E_init {}, E_max {}, E_min {})",
                    self.initial, self.max, self.min
                ),
            ));
        }
        Ok(())
    }
}

/// Stiffness of one task.
#[derive(Clone, Debug, PartialEq)]
pub enum Stiffness {
    /// `k·I` (the only form for rotations: potential `k (1 − cos θ)`).
    Scalar(f64),
    /// A symmetric positive definite matrix (Euclidean tasks).
    Matrix(DMatrix<f64>),
    /// Scalar one-sided spring: `½ k (x − bound)²` only where `x < bound`
    /// (`active_below`) or `x > bound`; zero elsewhere (the unilateral task of level 5).
    Unilateral {
        /// Stiffness.
        k: f64,
        /// Threshold.
        bound: f64,
        /// Active below the bound (true) or above it.
        active_below: bool,
    },
}

/// Damping of a level.
#[derive(Clone, Debug, PartialEq)]
pub enum Damping {
    /// A symmetric positive definite `m × m` matrix.
    Matrix(DMatrix<f64>),
    /// Damping ratio ζ in all modal directions of `(K_i, Λ_x,i)` (double diagonalisation,
    /// recomputed every step), with `Λ_x,i = (J_i M⁻¹ J_iᵀ)⁻¹` the level's own task
    /// inertia (equal to the hierarchy-consistent `Λ_1` on level 1 and to `M` on a
    /// joint-impedance level).
    Ratio(f64),
}

/// One task with its impedance and set-point.
#[derive(Debug)]
pub struct TaskSpec {
    /// The task.
    pub task: Box<dyn Task>,
    /// Its stiffness.
    pub stiffness: Stiffness,
    /// Set-point in the task's coordinates (`coord_len` numbers; for rotations 9, row-major).
    pub target: Vec<f64>,
}

/// One priority level.
#[derive(Debug)]
pub struct LevelSpec {
    /// Name for logs.
    pub name: String,
    /// Tasks stacked on this level.
    pub tasks: Vec<TaskSpec>,
    /// Damping.
    pub damping: Damping,
    /// Drift gain `K_P,i` (scalar times identity), used by the tank controllers.
    pub drift_gain: f64,
    /// Local tank (levels ≥ 2 of the local-tank controller).
    pub tank: Option<TankParams>,
}

/// Everything a controller is built from.
#[derive(Debug)]
pub struct ControllerConfig {
    /// Control law.
    pub kind: ControllerKind,
    /// Levels, highest priority first.
    pub levels: Vec<LevelSpec>,
    /// Global tank (global-tank controller).
    pub global_tank: Option<TankParams>,
    /// Clutch law.
    pub clutch: Clutch,
    /// Control period `h` (s): the state advances by `h` per [`Controller::step`].
    pub period: f64,
    /// Relative rank threshold of the decoupling.
    pub rank_tol: f64,
    /// Joint damping (Nms/rad) of the residual level, if the levels span < n directions.
    pub residual_damping: f64,
    /// Bound on the cross-level Coriolis feedback: `τ_μ` is scaled down uniformly so that
    /// `‖τ_μ‖ ≤ coupling_limit · (‖C q̇‖ + ‖M‖·1e-6)`. `τ_μ` does no work
    /// (`q̇ᵀ τ_μ = 0`), so a uniform scale keeps every passivity property; it only gives
    /// up exact decoupling where `τ_μ` would grow without bound — near an algorithmic
    /// singularity, where a lower level's directions approach the span of the higher ones
    /// and its null-space projector turns like `q̇/σ`. `f64::INFINITY` disables it.
    pub coupling_limit: f64,
}

impl ControllerConfig {
    /// A configuration with defaults: hard clutch, 1 kHz, default rank threshold,
    /// residual damping 1.
    pub fn new(kind: ControllerKind, levels: Vec<LevelSpec>) -> Self {
        Self {
            kind,
            levels,
            global_tank: None,
            clutch: Clutch::Hard,
            period: 1e-3,
            rank_tol: DEFAULT_RANK_TOL,
            residual_damping: 1.0,
            coupling_limit: DEFAULT_COUPLING_LIMIT,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum PotentialKind {
    Quadratic,
    Rotation(f64),
    Unilateral { k: f64, bound: f64, below: bool },
}

#[derive(Clone, Debug)]
struct Block {
    geometry: Geometry,
    coord: usize,
    vel: usize,
    dim: usize,
    potential: PotentialKind,
}

/// Per-level runtime quantities (also the per-level part of the report).
#[derive(Clone, Debug)]
pub struct LevelState {
    blocks: Vec<Block>,
    /// Task coordinates `x_i`, set-point, and the tank coordinate `x̂_i`.
    pub x: DVector<f64>,
    /// Set-point.
    pub target: DVector<f64>,
    /// `x̂_i` (equals `x_i` for levels without tank dynamics).
    pub x_hat: DVector<f64>,
    k_quad: DMatrix<f64>,
    k_design: DMatrix<f64>,
    /// Damping matrix (the given one; unused when designed from a ratio).
    damping: DMatrix<f64>,
    damping_ratio: Option<f64>,
    drift_gain: f64,
    /// `ẋ_i`, `κ_i`, `w_i`, `ŵ_i`, `x̂̇_i`, `F_i`.
    pub x_dot: DVector<f64>,
    /// Own-level velocity `κ_i`.
    pub kappa: DVector<f64>,
    /// Velocity from higher levels `w_i`.
    pub w: DVector<f64>,
    /// `ŵ_i`.
    pub w_hat: DVector<f64>,
    /// `x̂̇_i`.
    pub x_hat_dot: DVector<f64>,
    /// Task force `F_i`.
    pub force: DVector<f64>,
    /// `∂V_i/∂x` at the coordinates the force uses (tangent coordinates for rotations).
    pub grad: DVector<f64>,
    diff: DVector<f64>,
    tmp_m: DVector<f64>,
    tmp_m2: DVector<f64>,
    /// `τ_i^p`.
    pub tau_p: DVector<f64>,
    /// `V_i` at the coordinates the force uses (`x̂_i` with tanks, `x_i` otherwise).
    pub potential: f64,
    /// `‖x_i ⊖ x_i^d‖` (for unilateral blocks: the violation of the bound).
    pub error: f64,
    /// `‖x̂_i ⊖ x_i‖`.
    pub deviation: f64,
    /// Local tank energy (0 without one).
    pub tank: f64,
    tank_params: Option<TankParams>,
    /// Clutch and valve of this step.
    pub beta: f64,
    /// Overflow valve (1 open).
    pub alpha: f64,
    /// Tank flow `x̂̇ᵀDx̂̇ + βŵᵀF` and the resulting `Ė` (local).
    pub flow: f64,
    /// Rate of the local tank.
    pub tank_rate: f64,
    /// Number of clutch switches so far.
    pub beta_switches: u64,
    last_beta_on: Option<bool>,
    /// `½ v_iᵀ Λ_i v_i`.
    pub kinetic: f64,
    /// Rank kept this step.
    pub rank: usize,
    tanked: bool,
    /// One Euclidean coordinate with a quadratic or unilateral spring and a given 1 × 1
    /// damping: the control law's scalar form applies (see [`LevelState::scalar_pass_one`]).
    scalar: bool,
    latched_beta: Option<f64>,
    /// Every task of the level has a constant Jacobian ([`Task::constant_jacobian`]),
    /// and whether `J`, `J̇` in the hierarchy already hold it.
    jacobian_constant: bool,
    jacobian_held: bool,
    /// Whether the next step evaluates `J̇` (not on a level that took the remaining-space
    /// basis, which never reads it; see [`Task::evaluate_jacobian`]).
    rate_needed: bool,
    /// Modal damping design workspace, warm-started from the previous step's modes.
    damping_design: ModalDamping,
}

impl LevelState {
    /// Level energy `S_i = ½ v_iᵀΛ_iv_i + V_i + E_i` (25).
    pub fn level_energy(&self) -> f64 {
        self.kinetic + self.potential + self.tank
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

    /// Whether the scalar form of the control law applies (see [`Self::scalar`]).
    fn is_scalar(&self) -> bool {
        self.x_dot.len() == 1
            && self.blocks.len() == 1
            && self.blocks[0].geometry == Geometry::Euclidean
            && !matches!(self.blocks[0].potential, PotentialKind::Rotation(_))
            && self.damping_ratio.is_none()
            && self.k_quad.len() == 1
            && self.damping.len() == 1
    }

    /// Pass 1 of the control law for a scalar level: the general pass's operations on
    /// the single entries, in its order (its single-entry products and dots are sums
    /// from zero, kept as `0.0 + a b`), so the results are bit for bit the same without
    /// the block dispatch, the vector views and the product calls, which cost several
    /// times this arithmetic. Returns the tank-flow coefficients `(base, c)` of a tanked
    /// level.
    #[inline(always)]
    fn scalar_pass_one(
        &mut self,
        j: &DMatrix<f64>,
        qd: &[f64],
        qd_share: &[f64],
        clutch: Clutch,
        h: f64,
    ) -> Result<Option<(f64, f64)>> {
        mat_vec(j, qd, self.x_dot.as_mut_slice())?;
        mat_vec(j, qd_share, self.kappa.as_mut_slice())?;
        let (xd, kappa) = (self.x_dot[0], self.kappa[0]);
        let w = xd - kappa;
        self.w[0] = w;
        let b = &self.blocks[0];
        let (x, target) = (self.x[0], self.target[0]);
        self.error = match b.potential {
            PotentialKind::Unilateral { bound, below, .. } => {
                let e = x - bound;
                if violates(e, below) {
                    e * e
                } else {
                    0.0
                }
            }
            _ => (x - target).powi(2),
        }
        .sqrt();
        let c0 = if self.tanked { self.x_hat[0] } else { x };
        let diff = match b.potential {
            PotentialKind::Quadratic => c0 - target,
            _ => 0.0,
        };
        let mut grad = 0.0 + self.k_quad[0] * diff;
        let mut v = 0.5 * (0.0 + diff * grad);
        if let PotentialKind::Unilateral { k, bound, below } = b.potential {
            let e = c0 - bound;
            let active = violates(e, below);
            grad = if active { k * e } else { 0.0 };
            v += if active { 0.5 * k * e * e } else { 0.0 };
        }
        self.diff[0] = diff;
        self.grad[0] = grad;
        self.potential = v;
        if !self.tanked {
            self.deviation = 0.0;
            self.w_hat[0] = w;
            self.beta = 1.0;
            return Ok(None);
        }
        let dev = x - self.x_hat[0];
        self.tmp_m2[0] = dev;
        self.deviation = (0.0 + (0.0 + dev * dev)).sqrt();
        let w_hat = w + self.drift_gain * dev;
        self.w_hat[0] = w_hat;
        // flow(β) = κᵀDκ + β ŵᵀ(Dκ − ∇V)
        let dk = 0.0 + self.damping[0] * kappa;
        let base = 0.0 + kappa * dk;
        let t = dk - grad;
        self.tmp_m[0] = t;
        let c = 0.0 + w_hat * t;
        self.limit_clutch(clutch, h, base, c);
        Ok(Some((base, c)))
    }

    /// The local tank's clutch `β` for tank-flow coefficients `flow(β) = base + β c`:
    /// the latched (or current) clutch value, lowered so that one period cannot empty
    /// the tank.
    #[inline(always)]
    fn limit_clutch(&mut self, clutch: Clutch, h: f64, base: f64, c: f64) {
        if let Some(p) = self.tank_params {
            let mut beta = self
                .latched_beta
                .unwrap_or_else(|| clutch_value(clutch, self.tank, &p));
            if c < 0.0 {
                beta = beta.min(((self.tank + h * base) / (h * -c)).max(0.0));
            }
            self.beta = beta;
        }
    }

    /// The local tank's overflow valve `α` and rate `(1 − α) flow` for this step's flow.
    #[inline(always)]
    fn open_valve(&mut self) {
        if let Some(p) = self.tank_params {
            self.alpha = if self.tank >= p.max && self.flow > 0.0 {
                1.0
            } else {
                0.0
            };
            self.tank_rate = (1.0 - self.alpha) * self.flow;
        }
    }

    /// Pass 2 of the control law for a scalar level (as [`Self::scalar_pass_one`]): `x̂̇`,
    /// `F = −∇V − D x̂̇`, the tank flow and valve. Returns the flow of a tanked level.
    #[inline(always)]
    fn scalar_pass_two(&mut self) -> Option<f64> {
        let xhd = if self.tanked {
            self.kappa[0] + self.beta * self.w_hat[0]
        } else {
            self.x_dot[0]
        };
        self.x_hat_dot[0] = xhd;
        let dx = 0.0 + self.damping[0] * xhd;
        self.tmp_m[0] = dx;
        let f = -self.grad[0] - dx;
        self.force[0] = f;
        if !self.tanked {
            self.flow = 0.0;
            self.alpha = 0.0;
            self.tank_rate = 0.0;
            return None;
        }
        self.flow = (0.0 + xhd * dx) + self.beta * (0.0 + self.w_hat[0] * f);
        self.open_valve();
        Some(self.flow)
    }

    /// `tmp_m = D_i y` for `y` = `κ_i` or `x̂̇_i`.
    fn apply_damping(&mut self, which: Which) -> Result<()> {
        let y = match which {
            Which::Kappa => &self.kappa,
            Which::XHatDot => &self.x_hat_dot,
        };
        if self.damping_ratio.is_some() {
            self.damping_design
                .apply(y.as_slice(), self.tmp_m.as_mut_slice())?;
        } else {
            mat_vec(&self.damping, y.as_slice(), self.tmp_m.as_mut_slice())?;
        }
        Ok(())
    }
}

/// Whether a unilateral coordinate's offset `e = x − bound` violates the bound.
#[inline(always)]
fn violates(e: f64, below: bool) -> bool {
    (below && e < 0.0) || (!below && e > 0.0)
}

/// `y = A x`. For 1–6 rows (the products of a task: `J q̇`, `K e`, `D ẋ`) the sums are
/// formed here, in the order the product kernel uses for them (sequential, from 0),
/// without the kernel call's set-up.
#[inline(always)]
fn mat_vec(a: &DMatrix<f64>, x: &[f64], y: &mut [f64]) -> Result<()> {
    let m = a.nrows();
    if (1..=6).contains(&m) && x.len() == a.ncols() && y.len() == m {
        // A few rows (a planar or spatial position, its stiffness and damping): the
        // product kernel's column sweep at a compile-time height, its sums from 0 in the
        // same order.
        let a = a.as_slice();
        match m {
            1 => mat_vec_rows::<1>(a, x, y),
            2 => mat_vec_rows::<2>(a, x, y),
            3 => mat_vec_rows::<3>(a, x, y),
            4 => mat_vec_rows::<4>(a, x, y),
            5 => mat_vec_rows::<5>(a, x, y),
            _ => mat_vec_rows::<6>(a, x, y),
        }
        return Ok(());
    }
    strided::gemm(
        1.0,
        MatRef::from(a),
        Op::N,
        MatRef::from(x),
        Op::N,
        0.0,
        MatMut::from(y),
    )
    .map_err(Into::into)
}

/// `y = A x` for `R` rows (see [`mat_vec`]).
#[inline(always)]
fn mat_vec_rows<const R: usize>(a: &[f64], x: &[f64], y: &mut [f64]) {
    let mut acc = [0.0; R];
    for (col, &xl) in a.chunks_exact(R).zip(x) {
        for (at, &ct) in acc.iter_mut().zip(col) {
            *at += ct * xl;
        }
    }
    y.copy_from_slice(&acc);
}

/// `y ← x` on the contiguous storage (nalgebra's generic vector copy costs several times
/// the copy at a task's dimensions).
fn copy(y: &mut DVector<f64>, x: &DVector<f64>) {
    y.as_mut_slice().copy_from_slice(x.as_slice());
}

/// `y ← y + a x` on the contiguous storage (the same sums as nalgebra's
/// `y.axpy(a, x, 1.0)`).
fn add_scaled(y: &mut DVector<f64>, a: f64, x: &DVector<f64>) {
    for (yi, xi) in y.as_mut_slice().iter_mut().zip(x.as_slice()) {
        *yi += a * xi;
    }
}

/// The vector [`LevelState::apply_damping`] multiplies.
#[derive(Clone, Copy)]
enum Which {
    Kappa,
    XHatDot,
}

/// Writes the coordinates, `J` and (with `rates`) `J̇` of one level's tasks into its
/// state and decoupling slots; `held`: the level's constant Jacobians are already there.
#[allow(clippy::too_many_arguments)]
fn evaluate_level(
    model: &Model,
    data: &Data,
    tasks: &mut [Box<dyn Task>],
    lvl: &mut LevelState,
    hl: &mut crate::hierarchy::LevelDecoupling,
    held: bool,
    rates: bool,
    li: usize,
) -> Result<()> {
    for (task, b) in tasks.iter_mut().zip(&lvl.blocks) {
        let cl = task.coord_len();
        let x = &mut lvl.x.as_mut_slice()[b.coord..b.coord + cl];
        let (j, jd) = (hl.j.rows_mut(b.vel, b.dim), hl.jdot.rows_mut(b.vel, b.dim));
        if held {
            task.coordinates(model, data, x)?;
        } else if rates {
            task.evaluate(model, data, x, j, jd)?;
        } else {
            task.evaluate_jacobian(model, data, x, j, jd)?;
        }
    }
    if !lvl.x.as_slice().iter().all(|v| v.is_finite())
        || (!held && !hl.j.as_slice().iter().all(|v| v.is_finite()))
    {
        return Err(ControlError::Numerical(format!(
            "level {} task evaluation is not finite",
            li + 1
        )));
    }
    Ok(())
}

/// A hierarchical impedance controller (classical, local tanks or global tank).
#[derive(Debug)]
pub struct Controller {
    model: Model,
    data: Data,
    kind: ControllerKind,
    clutch: Clutch,
    period: f64,
    residual_damping: f64,
    coupling_limit: f64,
    coupling_scale: f64,
    specs: Vec<Vec<Box<dyn Task>>>,
    levels: Vec<LevelState>,
    hierarchy: Hierarchy,
    minv: DMatrix<f64>,
    chol: DMatrix<f64>,
    tau: DVector<f64>,
    tau_res: DVector<f64>,
    res_tmp: DVector<f64>,
    scratch_k: DVector<f64>,
    global: Option<TankParams>,
    global_energy: f64,
    global_rate: f64,
    global_alpha: f64,
    global_beta: f64,
    global_switches: u64,
    global_last_on: Option<bool>,
    global_latched: Option<f64>,
    time: f64,
    initialised: bool,
    /// Evaluate every level's `J̇`, also where the decoupling does not read it.
    unused_rates: bool,
}

fn potential_kind(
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

/// The validated `dim × dim` stiffness of one task (tangent stiffness for rotations and
/// unilateral springs, used by the damping design).
fn stiffness_block(what: &str, stiffness: &Stiffness, dim: usize) -> Result<DMatrix<f64>> {
    let mut kb = DMatrix::zeros(dim, dim);
    match stiffness {
        Stiffness::Scalar(k) => {
            if !(*k > 0.0 && k.is_finite()) {
                return Err(invalid(what, "must be positive"));
            }
            kb.fill_diagonal(*k);
        }
        Stiffness::Matrix(km) => {
            if km.nrows() != dim {
                return Err(ControlError::Dimension {
                    what: what.into(),
                    expected: dim,
                    got: km.nrows(),
                });
            }
            check_spd(what, km)?;
            kb.copy_from(km);
        }
        Stiffness::Unilateral { k, bound, .. } => {
            if !(*k > 0.0 && k.is_finite() && bound.is_finite()) {
                return Err(invalid(what, "k must be positive and the bound finite"));
            }
            kb[(0, 0)] = *k;
        }
    }
    Ok(kb)
}

/// The validated damping matrix (zeros when designed from a ratio) and the ratio.
fn damping_spec(what: &str, damping: &Damping, m: usize) -> Result<(DMatrix<f64>, Option<f64>)> {
    match damping {
        Damping::Matrix(d) => {
            if d.nrows() != m {
                return Err(ControlError::Dimension {
                    what: what.into(),
                    expected: m,
                    got: d.nrows(),
                });
            }
            check_spd(what, d)?;
            Ok((d.clone(), None))
        }
        Damping::Ratio(z) => {
            if !(*z > 0.0 && z.is_finite()) {
                return Err(invalid(format!("{what} ratio"), "must be positive"));
            }
            Ok((DMatrix::zeros(m, m), Some(*z)))
        }
    }
}

fn check_spd(what: &str, m: &DMatrix<f64>) -> Result<()> {
    if !m.is_square() || !m.iter().all(|x| x.is_finite()) {
        return Err(invalid(what, "must be a finite square matrix"));
    }
    if (m - m.transpose()).abs().max() > 1e-12 * m.abs().max().max(1.0) {
        return Err(invalid(what, "must be symmetric"));
    }
    let mut l = m.clone();
    strata_linalg::cholesky_in_place_with_tol(&mut l, 0.0)
        .map_err(|_| invalid(what, "must be positive definite"))?;
    Ok(())
}

impl Controller {
    /// Builds a controller for `model` (validates gains, tanks, dimensions).
    pub fn new(model: Model, config: ControllerConfig) -> Result<Self> {
        let n = model.nv();
        if config.levels.is_empty() {
            return Err(invalid("hierarchy", "needs at least one level"));
        }
        if !(config.period > 0.0 && config.period.is_finite()) {
            return Err(invalid("control period", "must be positive"));
        }
        if config.coupling_limit.is_nan() || config.coupling_limit <= 0.0 {
            return Err(invalid("coupling limit", "must be positive (or infinite)"));
        }
        if !(config.residual_damping >= 0.0 && config.residual_damping.is_finite()) {
            return Err(invalid("residual damping", "must be ≥ 0"));
        }
        if let Clutch::Smooth { band } = config.clutch {
            if !(band > 0.0 && band.is_finite()) {
                return Err(invalid("smooth clutch band", "must be positive"));
            }
        }
        let global = match config.kind {
            ControllerKind::GlobalTank => {
                let g = config.global_tank.ok_or_else(|| {
                    invalid("global tank", "the global-tank controller needs one")
                })?;
                g.validate("global tank")?;
                Some(g)
            }
            _ => None,
        };
        let mut levels = Vec::new();
        let mut specs = Vec::new();
        let mut dims = Vec::new();
        for (li, spec) in config.levels.into_iter().enumerate() {
            let lname = format!("level {} ({})", li + 1, spec.name);
            if spec.tasks.is_empty() {
                return Err(invalid(&lname, "has no tasks"));
            }
            let tanked = li > 0 && config.kind != ControllerKind::Classical;
            let tank_params = if li > 0 && config.kind == ControllerKind::LocalTanks {
                let t = spec.tank.ok_or_else(|| {
                    invalid(&lname, "the local-tank controller needs a tank here")
                })?;
                t.validate(&format!("{lname} tank"))?;
                Some(t)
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
            let (damping, damping_ratio) =
                damping_spec(&format!("{lname} damping"), &spec.damping, m)?;
            let damping_design = ModalDamping::new(&k_design).map_err(|e| {
                invalid(format!("{lname} stiffness"), format!("damping design: {e}"))
            })?;
            dims.push(m);
            levels.push(LevelState {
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
                error: 0.0,
                deviation: 0.0,
                tank: tank_params.map_or(0.0, |t| t.initial),
                tank_params,
                beta: 1.0,
                alpha: 0.0,
                flow: 0.0,
                tank_rate: 0.0,
                beta_switches: 0,
                last_beta_on: None,
                kinetic: 0.0,
                rank: 0,
                tanked,
                scalar: false,
                latched_beta: None,
                jacobian_constant: spec.tasks.iter().all(|t| t.task.constant_jacobian()),
                jacobian_held: false,
                rate_needed: true,
                damping_design,
            });
            if let Some(l) = levels.last_mut() {
                l.scalar = l.is_scalar();
            }
            specs.push(spec.tasks.into_iter().map(|t| t.task).collect::<Vec<_>>());
        }
        let max_m = dims.iter().copied().max().unwrap_or(1).max(n);
        let data = Data::new(&model);
        let mut c = Self {
            data,
            kind: config.kind,
            clutch: config.clutch,
            period: config.period,
            residual_damping: config.residual_damping,
            coupling_limit: config.coupling_limit,
            coupling_scale: 1.0,
            specs,
            levels,
            hierarchy: Hierarchy::new(n, &dims, config.rank_tol),
            minv: DMatrix::zeros(n, n),
            chol: DMatrix::zeros(n, n),
            tau: DVector::zeros(n),
            tau_res: DVector::zeros(n),
            res_tmp: DVector::zeros(n),
            scratch_k: DVector::zeros(max_m),
            global,
            global_energy: global.map_or(0.0, |g| g.initial),
            global_rate: 0.0,
            global_alpha: 0.0,
            global_beta: 1.0,
            global_switches: 0,
            global_last_on: None,
            global_latched: None,
            time: 0.0,
            initialised: false,
            unused_rates: false,
            model,
        };
        c.tau.fill(0.0);
        Ok(c)
    }
}

fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl Controller {
    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Control law.
    pub fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// Control period (s).
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Per-level quantities of the last evaluation.
    pub fn levels(&self) -> &[LevelState] {
        &self.levels
    }

    /// The decoupling of the last evaluation.
    pub fn hierarchy(&self) -> &Hierarchy {
        &self.hierarchy
    }

    /// Also forms every level's `Ż_i` from the next evaluation on (a diagnostic for
    /// [`LevelDecoupling::z_dot`](crate::LevelDecoupling::z_dot); see
    /// [`Hierarchy::set_z_dot`]). The torques do not depend on it.
    pub fn set_z_dot_diagnostics(&mut self, on: bool) {
        self.hierarchy.set_z_dot(on);
    }

    /// Also evaluates `J̇` on levels that take the remaining-space basis, where the
    /// decoupling does not read it (so that
    /// [`LevelDecoupling::jacobian_dot`](crate::LevelDecoupling::jacobian_dot) is current
    /// on every level, e.g. for task accelerations `J q̈ + J̇ q̇`). Off by default; the
    /// torques do not depend on it.
    pub fn set_unused_rates(&mut self, on: bool) {
        self.unused_rates = on;
    }

    /// How the step computes the coupling velocities of `τ_μ` (see
    /// [`CouplingMethod`](crate::hierarchy::CouplingMethod); the default picks by size).
    pub fn set_coupling_method(&mut self, method: crate::hierarchy::CouplingMethod) {
        self.hierarchy.set_coupling_method(method);
    }

    /// Global tank energy (0 without one).
    pub fn global_tank(&self) -> f64 {
        self.global_energy
    }

    /// Global tank `Ė`, valve and clutch of the last evaluation.
    pub fn global_tank_rate(&self) -> (f64, f64, f64) {
        (self.global_rate, self.global_alpha, self.global_beta)
    }

    /// Number of global clutch switches so far.
    pub fn global_beta_switches(&self) -> u64 {
        self.global_switches
    }

    /// Scale applied to `τ_μ` in the last evaluation (1 = exact decoupling).
    pub fn coupling_scale(&self) -> f64 {
        self.coupling_scale
    }

    /// The last torque.
    pub fn torque(&self) -> &DVector<f64> {
        &self.tau
    }

    /// The dynamics workspace of the last evaluation (M, C, g …).
    pub fn dynamics(&self) -> &Data {
        &self.data
    }

    /// Lower Cholesky factor `L` of the last evaluation's mass matrix (`M = L Lᵀ`; the
    /// strict upper triangle is unspecified). With [`Controller::dynamics`] and
    /// [`Hierarchy::coriolis_velocity`] it gives a simulator the plant's forward
    /// dynamics at the same state, `q̈ = L⁻ᵀ L⁻¹ (τ − C q̇ − g)`, without a second pass
    /// over the same model.
    pub fn mass_matrix_factor(&self) -> &DMatrix<f64> {
        &self.chol
    }

    /// Residual damping torque of the last evaluation.
    pub fn residual_torque(&self) -> &DVector<f64> {
        &self.tau_res
    }

    /// Changes the set-point of task `task` on level `level` (0-based), between steps.
    pub fn set_target(&mut self, level: usize, task: usize, target: &[f64]) -> Result<()> {
        let lvl = self
            .levels
            .get_mut(level)
            .ok_or_else(|| invalid("set_target", "no such level"))?;
        let b = lvl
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
        lvl.target.rows_mut(b.coord, len).copy_from_slice(target);
        Ok(())
    }

    /// Changes the stiffness of task `task` on level `level` (0-based) between steps.
    /// Validated as at construction; allocates (not for the real-time loop's hot path).
    pub fn set_stiffness(
        &mut self,
        level: usize,
        task: usize,
        stiffness: &Stiffness,
    ) -> Result<()> {
        let lvl = self
            .levels
            .get_mut(level)
            .ok_or_else(|| invalid("set_stiffness", "no such level"))?;
        let b = lvl
            .blocks
            .get(task)
            .ok_or_else(|| invalid("set_stiffness", "no such task"))?
            .clone();
        let what = format!("level {} task {} stiffness", level + 1, task);
        let potential = potential_kind(&what, stiffness, b.geometry, b.dim)?;
        let kb = stiffness_block(&what, stiffness, b.dim)?;
        let mut k_design = lvl.k_design.clone();
        k_design
            .view_mut((b.vel, b.vel), (b.dim, b.dim))
            .copy_from(&kb);
        lvl.damping_design
            .set_stiffness(&k_design)
            .map_err(|e| invalid(what.clone(), format!("damping design: {e}")))?;
        lvl.k_design = k_design;
        let quad = if potential == PotentialKind::Quadratic {
            kb
        } else {
            DMatrix::zeros(b.dim, b.dim)
        };
        lvl.k_quad
            .view_mut((b.vel, b.vel), (b.dim, b.dim))
            .copy_from(&quad);
        lvl.blocks[task].potential = potential;
        Ok(())
    }

    /// Changes the damping of level `level` (0-based) between steps (validated).
    pub fn set_damping(&mut self, level: usize, damping: &Damping) -> Result<()> {
        let lvl = self
            .levels
            .get_mut(level)
            .ok_or_else(|| invalid("set_damping", "no such level"))?;
        let m = lvl.x_dot.len();
        let (d, ratio) = damping_spec(&format!("level {} damping", level + 1), damping, m)?;
        lvl.damping = d;
        lvl.damping_ratio = ratio;
        Ok(())
    }

    /// Forgets `x̂` and refills the tanks to their initial energy; the next evaluation
    /// initialises `x̂_i = x_i`.
    pub fn reset(&mut self) {
        self.initialised = false;
        for l in &mut self.levels {
            l.tank = l.tank_params.map_or(0.0, |t| t.initial);
            l.beta_switches = 0;
            l.last_beta_on = None;
        }
        self.global_energy = self.global.map_or(0.0, |g| g.initial);
        self.global_switches = 0;
        self.global_last_on = None;
        self.time = 0.0;
    }

    /// Clutch value at tank energy `e` (15).
    pub fn clutch_of(&self, e: f64, p: &TankParams) -> f64 {
        clutch_value(self.clutch, e, p)
    }
}

fn clutch_value(clutch: Clutch, e: f64, p: &TankParams) -> f64 {
    {
        match clutch {
            Clutch::Hard => {
                if e <= p.min {
                    0.0
                } else {
                    1.0
                }
            }
            Clutch::Smooth { band } => smoothstep((e - p.min) / band),
        }
    }
}

impl Controller {
    /// Evaluates the control law at `(q, q̇)` and the current controller state: torque,
    /// energies, and the state derivative. Does not advance the state.
    pub fn evaluate(&mut self, q: &DVector<f64>, qd: &DVector<f64>) -> Result<&DVector<f64>> {
        let n = self.model.nv();
        for (what, v) in [("q", q), ("qd", qd)] {
            if v.len() != n {
                return Err(ControlError::Dimension {
                    what: what.into(),
                    expected: n,
                    got: v.len(),
                });
            }
            if !v.as_slice().iter().all(|x| x.is_finite()) {
                return Err(ControlError::NonFinite { what });
            }
        }
        let (model, data) = (&self.model, &mut self.data);
        // Kinematics, M, C, Ṁ and g in one pass (composite inertias computed once).
        dynamics::compute_all_terms(model, data, q, qd)?;
        self.chol
            .as_mut_slice()
            .copy_from_slice(data.mass_matrix.as_slice());
        let mass_scale = (0..n).map(|i| self.chol[(i, i)]).fold(0.0, f64::max);
        strided::cholesky_in_place(
            MatMut::from(&mut self.chol),
            n as f64 * f64::EPSILON * mass_scale,
        )
        .map_err(|e| ControlError::Numerical(format!("mass matrix: {e}")))?;
        strided::cholesky_inverse(MatRef::from(&self.chol), MatMut::from(&mut self.minv))?;
        for (li, tasks) in self.specs.iter_mut().enumerate() {
            let lvl = &mut self.levels[li];
            let hl = &mut self.hierarchy.levels[li];
            // Constant Jacobians (every task of the level) are written once.
            let held = lvl.jacobian_held;
            let rates = held || lvl.rate_needed || self.unused_rates;
            evaluate_level(model, data, tasks, lvl, hl, held, rates, li)?;
            lvl.jacobian_held = lvl.jacobian_constant;
            hl.jacobian_held = held;
            hl.rate_valid = rates;
        }
        if !self.initialised {
            for l in &mut self.levels {
                l.x_hat.copy_from(&l.x);
            }
            self.initialised = true;
        }
        for (hl, lvl) in self.hierarchy.levels.iter_mut().zip(&self.levels) {
            hl.want_phi = lvl.damping_ratio.is_some();
        }
        let (m, minv, c, mdot) = (
            &data.mass_matrix,
            &self.minv,
            &data.coriolis_matrix,
            &data.mass_matrix_dot,
        );
        if !self.hierarchy.compute_levels(m, minv, c, mdot, qd)? {
            // A level predicted to take the remaining-space basis needs a projected one
            // (a higher level lost rank): its J̇ after all, then the decoupling again.
            for (li, tasks) in self.specs.iter_mut().enumerate() {
                let (lvl, hl) = (&mut self.levels[li], &mut self.hierarchy.levels[li]);
                if !hl.rate_valid {
                    evaluate_level(model, data, tasks, lvl, hl, false, true, li)?;
                    hl.rate_valid = true;
                }
            }
            if !self.hierarchy.compute_levels(m, minv, c, mdot, qd)? {
                return Err(ControlError::Numerical(
                    "decoupling: a level's J̇ is missing".into(),
                ));
            }
        }
        for (lvl, hl) in self.levels.iter_mut().zip(&self.hierarchy.levels) {
            lvl.rate_needed = hl.basis != crate::hierarchy::BasisKind::Remaining;
        }

        // Velocities and forces level by level.
        let global_beta = match (&self.global, self.global_latched) {
            (Some(_), Some(b)) => b,
            (Some(g), None) => clutch_value(self.clutch, self.global_energy, g),
            (None, _) => 1.0,
        };
        let h = self.period;
        let m_mat = &data.mass_matrix;
        // Pass 1: velocities, damping, potentials, drift; tank-flow coefficients.
        let (mut base_sum, mut c_sum) = (0.0, 0.0);
        for (li, lvl) in self.levels.iter_mut().enumerate() {
            let hl = &self.hierarchy.levels[li];
            lvl.rank = hl.rank;
            lvl.kinetic = hl.kinetic;
            if lvl.scalar {
                let flow = lvl.scalar_pass_one(
                    &hl.j,
                    qd.as_slice(),
                    hl.qd_share.as_slice(),
                    self.clutch,
                    h,
                )?;
                if let Some((base, c)) = flow {
                    base_sum += base;
                    c_sum += c;
                }
                continue;
            }
            mat_vec(&hl.j, qd.as_slice(), lvl.x_dot.as_mut_slice())?;
            mat_vec(&hl.j, hl.qd_share.as_slice(), lvl.kappa.as_mut_slice())?;
            for ((w, xd), k) in lvl
                .w
                .as_mut_slice()
                .iter_mut()
                .zip(lvl.x_dot.as_slice())
                .zip(lvl.kappa.as_slice())
            {
                *w = xd - k;
            }
            if let Some(zeta) = lvl.damping_ratio {
                let phi = hl
                    .task_inverse_inertia()
                    .ok_or_else(|| ControlError::Numerical("task inertia not computed".into()))?;
                lvl.damping_design.design_factor(MatRef::from(phi), zeta)?;
            }
            // Error in original coordinates.
            let mut err2 = 0.0_f64;
            for b in &lvl.blocks {
                let (x, xd) = (
                    &lvl.x.as_slice()[b.coord..],
                    &lvl.target.as_slice()[b.coord..],
                );
                err2 += match (b.geometry, b.potential) {
                    (Geometry::Rotation, _) => {
                        rotation_difference(&x[..9], &xd[..9]).norm_squared()
                    }
                    (_, PotentialKind::Unilateral { bound, below, .. }) => {
                        let e = x[0] - bound;
                        if violates(e, below) {
                            e * e
                        } else {
                            0.0
                        }
                    }
                    _ => (0..b.dim).map(|a| (x[a] - xd[a]).powi(2)).sum::<f64>(),
                };
            }
            lvl.error = err2.sqrt();
            // Potential and gradient at the coordinates the force uses.
            let coords = if lvl.tanked { &lvl.x_hat } else { &lvl.x };
            lvl.diff.as_mut_slice().fill(0.0);
            for b in &lvl.blocks {
                if b.potential == PotentialKind::Quadratic {
                    for a in 0..b.dim {
                        lvl.diff[b.vel + a] = coords[b.coord + a] - lvl.target[b.coord + a];
                    }
                }
            }
            mat_vec(&lvl.k_quad, lvl.diff.as_slice(), lvl.grad.as_mut_slice())?;
            let mut v = 0.5 * lvl.diff.dot(&lvl.grad);
            for b in &lvl.blocks {
                match b.potential {
                    PotentialKind::Quadratic => {}
                    PotentialKind::Rotation(k) => {
                        let c = &coords.as_slice()[b.coord..b.coord + 9];
                        let xd = &lvl.target.as_slice()[b.coord..b.coord + 9];
                        let (vr, g) = rotation_potential(c, xd, k);
                        v += vr;
                        lvl.grad.rows_mut(b.vel, 3).copy_from(&g);
                    }
                    PotentialKind::Unilateral { k, bound, below } => {
                        let e = coords[b.coord] - bound;
                        let active = violates(e, below);
                        lvl.grad[b.vel] = if active { k * e } else { 0.0 };
                        v += if active { 0.5 * k * e * e } else { 0.0 };
                    }
                }
            }
            lvl.potential = v;
            if lvl.tanked {
                // x ⊖ x̂ and ŵ = w + K_P (x ⊖ x̂).
                for b in &lvl.blocks {
                    match b.geometry {
                        Geometry::Euclidean => {
                            for a in 0..b.dim {
                                lvl.tmp_m2[b.vel + a] = lvl.x[b.coord + a] - lvl.x_hat[b.coord + a];
                            }
                        }
                        Geometry::Rotation => {
                            let d = rotation_difference(
                                &lvl.x.as_slice()[b.coord..b.coord + 9],
                                &lvl.x_hat.as_slice()[b.coord..b.coord + 9],
                            );
                            lvl.tmp_m2.rows_mut(b.vel, 3).copy_from(&d);
                        }
                    }
                }
                lvl.deviation = lvl.tmp_m2.norm();
                copy(&mut lvl.w_hat, &lvl.w);
                add_scaled(&mut lvl.w_hat, lvl.drift_gain, &lvl.tmp_m2);
                // flow(β) = κᵀDκ + β ŵᵀ(Dκ − ∇V)
                lvl.apply_damping(Which::Kappa)?;
                let base = lvl.kappa.dot(&lvl.tmp_m);
                for (t, g) in lvl.tmp_m.as_mut_slice().iter_mut().zip(lvl.grad.as_slice()) {
                    *t -= g;
                }
                let c = lvl.w_hat.dot(&lvl.tmp_m);
                base_sum += base;
                c_sum += c;
                lvl.limit_clutch(self.clutch, h, base, c);
            } else {
                lvl.deviation = 0.0;
                copy(&mut lvl.w_hat, &lvl.w);
                lvl.beta = 1.0;
            }
        }
        if self.global.is_some() {
            let mut beta = global_beta;
            if c_sum < 0.0 {
                beta = beta.min(((self.global_energy + h * base_sum) / (h * -c_sum)).max(0.0));
            }
            self.global_beta = beta;
            for lvl in self.levels.iter_mut().filter(|l| l.tanked) {
                lvl.beta = beta;
            }
        }
        // Pass 2: x̂̇, forces, projected torques, tank flows.
        self.tau
            .as_mut_slice()
            .copy_from_slice(data.gravity_torque.as_slice());
        // Uniform, workless scaling of τ_μ near algorithmic singularities (see
        // ControllerConfig::coupling_limit).
        {
            let (tau_mu, cqv) = (
                self.hierarchy.tau_mu().as_slice(),
                self.hierarchy.coriolis_velocity().as_slice(),
            );
            let (t2, cq2) = (strided::dot(tau_mu, tau_mu), strided::dot(cqv, cqv));
            let limit = self.coupling_limit;
            // The common case, ‖τ_μ‖ ≤ limit·‖C q̇‖ ≤ bound, without square roots.
            self.coupling_scale = if t2 <= limit * limit * cq2 {
                1.0
            } else {
                let m_norm =
                    strided::dot(data.mass_matrix.as_slice(), data.mass_matrix.as_slice()).sqrt();
                let bound = limit * (cq2.sqrt() + 1e-6 * m_norm);
                let t = t2.sqrt();
                if t > bound {
                    bound / t
                } else {
                    1.0
                }
            };
            add_scaled(&mut self.tau, self.coupling_scale, self.hierarchy.tau_mu());
        }
        let mut flow_sum = 0.0;
        for (li, lvl) in self.levels.iter_mut().enumerate() {
            if lvl.scalar {
                if let Some(flow) = lvl.scalar_pass_two() {
                    flow_sum += flow;
                }
                self.hierarchy.force_slot(li)[0] = lvl.force[0];
                continue;
            }
            if lvl.tanked {
                copy(&mut lvl.x_hat_dot, &lvl.kappa);
                add_scaled(&mut lvl.x_hat_dot, lvl.beta, &lvl.w_hat);
            } else {
                copy(&mut lvl.x_hat_dot, &lvl.x_dot);
            }
            // F = −∇V − D x̂̇   (x̂̇ = ẋ without tank)
            lvl.apply_damping(Which::XHatDot)?;
            for ((f, g), dx) in lvl
                .force
                .iter_mut()
                .zip(lvl.grad.as_slice())
                .zip(lvl.tmp_m.as_slice())
            {
                *f = -g - dx;
            }
            if lvl.tanked {
                lvl.flow = lvl.x_hat_dot.dot(&lvl.tmp_m) + lvl.beta * lvl.w_hat.dot(&lvl.force);
                flow_sum += lvl.flow;
                lvl.open_valve();
            } else {
                lvl.flow = 0.0;
                lvl.alpha = 0.0;
                lvl.tank_rate = 0.0;
            }
            self.hierarchy
                .force_slot(li)
                .copy_from_slice(lvl.force.as_slice());
        }
        // τ_i^p = J̄_iᵀ Z_i J_iᵀ F_i = M X_iᵀ Z_i J_iᵀ F_i, all levels at once.
        self.hierarchy.project_forces(m_mat)?;
        for (li, lvl) in self.levels.iter_mut().enumerate() {
            lvl.tau_p
                .as_mut_slice()
                .copy_from_slice(self.hierarchy.projected(li));
            for (t, p) in self.tau.as_mut_slice().iter_mut().zip(lvl.tau_p.as_slice()) {
                *t += p;
            }
        }
        if let Some(g) = &self.global {
            self.global_alpha = if self.global_energy >= g.max && flow_sum > 0.0 {
                1.0
            } else {
                0.0
            };
            self.global_rate = (1.0 - self.global_alpha) * flow_sum;
        }
        // Residual level: damping of the remaining null-space motion, −d J̄ᵀ Z q̇_res.
        self.tau_res.as_mut_slice().fill(0.0);
        if let Some(res) = self.hierarchy.residual() {
            let k = res.rank();
            let zq = &mut self.scratch_k.as_mut_slice()[..k];
            strided::gemm(
                1.0,
                res.z_transpose_ref(),
                Op::T,
                MatRef::from(&res.qd_share),
                Op::N,
                0.0,
                MatMut::from(&mut *zq),
            )?;
            strided::gemm(
                1.0,
                res.x_transpose_ref(),
                Op::N,
                MatRef::from(&*zq),
                Op::N,
                0.0,
                MatMut::from(&mut self.res_tmp),
            )?;
            strided::gemm(
                -self.residual_damping,
                MatRef::from(m_mat),
                Op::N,
                MatRef::from(&self.res_tmp),
                Op::N,
                0.0,
                MatMut::from(&mut self.tau_res),
            )?;
            add_scaled(&mut self.tau, 1.0, &self.tau_res);
        }
        if !self.tau.as_slice().iter().all(|x| x.is_finite()) {
            return Err(ControlError::Numerical("torque is not finite".into()));
        }
        Ok(&self.tau)
    }

    fn count_switches(&mut self) {
        for l in self.levels.iter_mut().filter(|l| l.tank_params.is_some()) {
            let on = l.beta > 0.5;
            if l.last_beta_on.is_some_and(|p| p != on) {
                l.beta_switches += 1;
            }
            l.last_beta_on = Some(on);
        }
        if self.global.is_some() {
            let on = self.global_beta > 0.5;
            if self.global_last_on.is_some_and(|p| p != on) {
                self.global_switches += 1;
            }
            self.global_last_on = Some(on);
        }
    }

    /// One control cycle: evaluates the law at `(q, q̇)`, then advances `x̂` and the
    /// tanks by one period with the flows just computed (explicit Euler; the tank energy
    /// stays in `[0, E_max]`).
    pub fn step(&mut self, q: &DVector<f64>, qd: &DVector<f64>) -> Result<&DVector<f64>> {
        self.evaluate(q, qd)?;
        self.count_switches();
        let h = self.period;
        for lvl in self.levels.iter_mut().filter(|l| l.tanked) {
            Self::advance_coordinates(lvl, h);
            if let Some(p) = lvl.tank_params {
                lvl.tank = (lvl.tank + h * lvl.tank_rate).clamp(0.0, p.max.max(lvl.tank));
            }
        }
        if let Some(g) = self.global {
            self.global_energy = (self.global_energy + h * self.global_rate)
                .clamp(0.0, g.max.max(self.global_energy));
        }
        self.time += h;
        Ok(&self.tau)
    }

    fn advance_coordinates(lvl: &mut LevelState, h: f64) {
        for b in &lvl.blocks {
            match b.geometry {
                Geometry::Euclidean => {
                    for a in 0..b.dim {
                        lvl.x_hat[b.coord + a] += h * lvl.x_hat_dot[b.vel + a];
                    }
                }
                Geometry::Rotation => {
                    let w = nalgebra::Vector3::new(
                        lvl.x_hat_dot[b.vel],
                        lvl.x_hat_dot[b.vel + 1],
                        lvl.x_hat_dot[b.vel + 2],
                    ) * h;
                    rotation_retract(&mut lvl.x_hat.as_mut_slice()[b.coord..b.coord + 9], &w);
                }
            }
        }
    }
}

/// Continuous-time interface for simulators that integrate the controller state
/// (`x̂_i`, tank energies) together with the plant (the paper's idealised system).
///
/// State layout: for every level with tank dynamics, its `x̂_i` coordinates (rotations
/// as 9 row-major numbers); then every local tank energy; then the global tank energy.
impl Controller {
    /// Length of the controller state vector.
    pub fn state_len(&self) -> usize {
        let xs: usize = self
            .levels
            .iter()
            .filter(|l| l.tanked)
            .map(|l| l.x_hat.len())
            .sum();
        let tanks = self
            .levels
            .iter()
            .filter(|l| l.tank_params.is_some())
            .count();
        xs + tanks + usize::from(self.global.is_some())
    }

    /// Writes the controller state into `out` (`state_len` numbers). Before the first
    /// evaluation `x̂` is not initialised yet: call [`Controller::evaluate`] first.
    pub fn write_state(&self, out: &mut [f64]) -> Result<()> {
        self.check_state_len(out.len())?;
        let mut k = 0;
        for l in self.levels.iter().filter(|l| l.tanked) {
            out[k..k + l.x_hat.len()].copy_from_slice(l.x_hat.as_slice());
            k += l.x_hat.len();
        }
        for l in self.levels.iter().filter(|l| l.tank_params.is_some()) {
            out[k] = l.tank;
            k += 1;
        }
        if self.global.is_some() {
            out[k] = self.global_energy;
        }
        Ok(())
    }

    /// Sets the controller state from `s` (as written by [`Controller::write_state`]).
    pub fn read_state(&mut self, s: &[f64]) -> Result<()> {
        self.check_state_len(s.len())?;
        if s.iter().any(|x| !x.is_finite()) {
            return Err(ControlError::NonFinite {
                what: "controller state",
            });
        }
        let mut k = 0;
        for l in self.levels.iter_mut().filter(|l| l.tanked) {
            let len = l.x_hat.len();
            l.x_hat.as_mut_slice().copy_from_slice(&s[k..k + len]);
            k += len;
        }
        for l in self.levels.iter_mut().filter(|l| l.tank_params.is_some()) {
            l.tank = s[k];
            k += 1;
        }
        if self.global.is_some() {
            self.global_energy = s[k];
        }
        self.initialised = true;
        Ok(())
    }

    /// Writes the time derivative of the state at the last evaluation: `x̂̇_i` (for a
    /// rotation `Ṙ̂ = [ω̂] R̂`) and the tank rates `Ė = (1 − α) flow`.
    pub fn write_state_derivative(&self, out: &mut [f64]) -> Result<()> {
        self.check_state_len(out.len())?;
        let mut k = 0;
        for l in self.levels.iter().filter(|l| l.tanked) {
            for b in &l.blocks {
                match b.geometry {
                    Geometry::Euclidean => {
                        out[k..k + b.dim]
                            .copy_from_slice(&l.x_hat_dot.as_slice()[b.vel..b.vel + b.dim]);
                        k += b.dim;
                    }
                    Geometry::Rotation => {
                        let w = &l.x_hat_dot.as_slice()[b.vel..b.vel + 3];
                        let wx = nalgebra::Matrix3::new(
                            0.0, -w[2], w[1], w[2], 0.0, -w[0], -w[1], w[0], 0.0,
                        );
                        let r = crate::geometry::rot(&l.x_hat.as_slice()[b.coord..b.coord + 9]);
                        crate::geometry::write_rot(&(wx * r), &mut out[k..k + 9]);
                        k += 9;
                    }
                }
            }
        }
        for l in self.levels.iter().filter(|l| l.tank_params.is_some()) {
            out[k] = l.tank_rate;
            k += 1;
        }
        if self.global.is_some() {
            out[k] = self.global_rate;
        }
        Ok(())
    }

    fn check_state_len(&self, got: usize) -> Result<()> {
        let expected = self.state_len();
        if got != expected {
            return Err(ControlError::Dimension {
                what: "controller state".into(),
                expected,
                got,
            });
        }
        Ok(())
    }

    /// Holds every clutch `β` at its value for the current tank energies until
    /// [`Controller::release_clutch`] (the simulator's continuous mode holds β over an
    /// integration step because it is discontinuous in `E`). The valve is still evaluated
    /// in every evaluation, and the `E ≥ 0` bound on β still applies.
    pub fn latch_clutch(&mut self) {
        let clutch = self.clutch;
        for l in self.levels.iter_mut() {
            l.latched_beta = l.tank_params.map(|p| clutch_value(clutch, l.tank, &p));
        }
        self.global_latched = self
            .global
            .map(|g| clutch_value(clutch, self.global_energy, &g));
    }

    /// Ends [`Controller::latch_clutch`]; also counts clutch switches.
    pub fn release_clutch(&mut self) {
        self.count_switches();
        for l in self.levels.iter_mut() {
            l.latched_beta = None;
        }
        self.global_latched = None;
    }

    /// Clamps every tank to `[0, E_max]` after an integration step (round-off of the
    /// integrator near the bounds) and re-orthonormalises rotation coordinates of `x̂`.
    /// Returns the energy added (> 0) or removed (< 0) by the clamp, for the audit.
    pub fn clamp_state(&mut self) -> f64 {
        let mut delta = 0.0;
        for l in self.levels.iter_mut() {
            if let Some(p) = l.tank_params {
                let c = l.tank.clamp(0.0, p.max);
                delta += c - l.tank;
                l.tank = c;
            }
            for b in l.blocks.iter().filter(|b| b.geometry == Geometry::Rotation) {
                rotation_retract(
                    &mut l.x_hat.as_mut_slice()[b.coord..b.coord + 9],
                    &nalgebra::Vector3::zeros(),
                );
            }
        }
        if let Some(g) = self.global {
            let c = self.global_energy.clamp(0.0, g.max);
            delta += c - self.global_energy;
            self.global_energy = c;
        }
        delta
    }

    /// Sets the control period (also the horizon of the `E ≥ 0` bound on β).
    pub fn set_period(&mut self, period: f64) -> Result<()> {
        if !(period > 0.0 && period.is_finite()) {
            return Err(invalid("control period", "must be positive"));
        }
        self.period = period;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets;
    use nalgebra::DVector;

    /// A small deterministic generator in [-1, 1).
    fn uniform(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// The scalar form of the control law gives the general form's torques, state
    /// derivative and per-level report bit for bit, on the paper's hierarchy (four scalar
    /// levels, one of them unilateral) for all three controllers: at random states, with
    /// `x̂ ≠ x`, tanks from empty (the clutch limits β) to full (the valve opens), and
    /// configurations near the straight singular one where the unilateral spring acts.
    #[test]
    fn scalar_law_equals_the_general_law() {
        let model = strata_dynamics::builtin::paper_planar6();
        let q0 = DVector::from_column_slice(&strata_dynamics::builtin::PAPER_PLANAR6_Q0);
        let mut seed = 7u64;
        for kind in [
            ControllerKind::Classical,
            ControllerKind::LocalTanks,
            ControllerKind::GlobalTank,
        ] {
            let config = || {
                let mut cfg =
                    ControllerConfig::new(kind, presets::paper_simulation_levels(&model).unwrap());
                cfg.global_tank = Some(presets::paper_simulation_global_tank());
                cfg
            };
            let mut scalar = Controller::new(model.clone(), config()).unwrap();
            let mut general = Controller::new(model.clone(), config()).unwrap();
            for l in &mut general.levels {
                l.scalar = false;
            }
            assert_eq!(scalar.levels.iter().filter(|l| l.scalar).count(), 4);
            let ns = scalar.state_len();
            let (mut active, mut clipped, mut valve) = (0, 0, 0);
            for step in 0..200 {
                // Every other state near the straight configuration (m_kin small).
                let spread = if step % 2 == 0 { 1.0 } else { 0.15 };
                let base = if step % 2 == 0 {
                    q0.clone()
                } else {
                    DVector::from_column_slice(&[0.4, 0.0, 0.0, 0.0, 0.0, 0.0])
                };
                let q = DVector::from_fn(6, |i, _| base[i] + spread * uniform(&mut seed));
                let qd = DVector::from_fn(6, |_, _| 2.0 * uniform(&mut seed));
                if ns > 0 {
                    // x̂ a little off this state's x; tank energies from 0 to beyond E_max.
                    scalar.evaluate(&q, &qd).unwrap();
                    let mut s = Vec::with_capacity(ns);
                    for l in scalar.levels.iter().filter(|l| l.tanked) {
                        s.extend(l.x.iter().map(|x| x + 0.05 * uniform(&mut seed)));
                    }
                    for l in scalar.levels.iter().filter(|l| l.tank_params.is_some()) {
                        s.push((l.tank + 0.3 * uniform(&mut seed)).abs());
                    }
                    if scalar.global.is_some() {
                        s.push((scalar.global_energy + 0.5 * uniform(&mut seed)).abs());
                    }
                    scalar.read_state(&s).unwrap();
                    general.read_state(&s).unwrap();
                }
                let a = scalar.evaluate(&q, &qd).unwrap().clone();
                let b = general.evaluate(&q, &qd).unwrap().clone();
                assert_eq!(a, b, "{kind:?}: torques differ at q = {q}");
                let (mut da, mut db) = (vec![0.0; ns], vec![0.0; ns]);
                scalar.write_state_derivative(&mut da).unwrap();
                general.write_state_derivative(&mut db).unwrap();
                assert_eq!(da, db, "{kind:?}: state derivatives differ");
                for (la, lb) in scalar.levels.iter().zip(&general.levels) {
                    let report = |l: &LevelState| {
                        [
                            l.error,
                            l.potential,
                            l.deviation,
                            l.beta,
                            l.alpha,
                            l.flow,
                            l.tank_rate,
                            l.kinetic,
                        ]
                    };
                    assert_eq!(report(la), report(lb), "{kind:?}");
                    assert_eq!(la.force, lb.force);
                    assert_eq!(la.x_hat_dot, lb.x_hat_dot);
                    assert_eq!(la.w_hat, lb.w_hat);
                    if la.scalar && la.grad[0] != 0.0 && la.diff[0] == 0.0 {
                        active += 1;
                    }
                    if la.tanked && la.beta > 0.0 && la.beta < 1.0 {
                        clipped += 1;
                    }
                    if la.alpha == 1.0 {
                        valve += 1;
                    }
                }
            }
            assert!(active > 0, "{kind:?}: the unilateral spring never acted");
            if kind == ControllerKind::LocalTanks {
                assert!(clipped > 0 && valve > 0, "{clipped} {valve}");
            }
        }
    }
}
