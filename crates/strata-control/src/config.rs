//! What a controller is built from: the control law, the levels with their tasks, gains
//! and tanks, and the options — with the validation of each parameter.

use crate::decoupling::DEFAULT_RANK_TOL;
use crate::error::{invalid, ControlError, Result};
use crate::task::Task;
use nalgebra::DMatrix;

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
    pub(crate) fn validate(&self, what: &str) -> Result<()> {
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
    /// In a sample of the tank laws ([`Controller::sample`](crate::Controller::sample)) at
    /// most `1 / (T λ̄)`, `λ̄` a bound on `λ_max(M⁻¹)`, so that the held damper never
    /// reverses the motion it damps.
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

/// The validated `dim × dim` stiffness of one task (tangent stiffness for rotations and
/// unilateral springs, used by the damping design).
pub(crate) fn stiffness_block(
    what: &str,
    stiffness: &Stiffness,
    dim: usize,
) -> Result<DMatrix<f64>> {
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
pub(crate) fn damping_spec(
    what: &str,
    damping: &Damping,
    m: usize,
) -> Result<(DMatrix<f64>, Option<f64>)> {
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

/// Checks that `m` is a finite, symmetric, positive definite matrix.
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

impl Clutch {
    /// The clutch value `β(E)` (15) of a tank with parameters `p` at energy `e`.
    pub fn value(self, e: f64, p: &TankParams) -> f64 {
        match self {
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

/// The C¹ smoothstep `3t² − 2t³` on `[0, 1]`, clamped outside.
fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}
