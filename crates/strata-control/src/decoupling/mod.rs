//! Hierarchical (dynamically consistent) decoupling, Section II-A and eqs. (3)–(4), (7),
//! (8), for any number of levels, with rank handling and the cross-level Coriolis
//! feedback `τ_μ`.
//!
//! # Construction
//! With `N_1 = M⁻¹` and, recursively, `N_{i+1} = N_i − Z_iᵀ Λ_i⁻¹ Z_i`
//! (`N_i = P_i M⁻¹`, the dynamically consistent projector of the higher levels applied
//! to `M⁻¹`), level `i` uses a basis `Z_i` of the row space of `W_i = J_i N_i`
//! (`= J_i P_i M⁻¹`). Its rank is decided by a diagonally pivoted Cholesky factorisation
//! of the Gram matrix `G_i = W_i M W_iᵀ` (`= W_i J_iᵀ`, since `N M N = N`): pivots at or
//! below `rank_tol · max_a ‖J_i,a‖² · max diag(M⁻¹)` are dropped (directions already taken
//! by higher levels, or a singular task). The kept rows `J_p` of `J_i` give
//! `Z_i = J_p N_i`, the leading Cholesky block gives `Λ_i = Z_i M Z_iᵀ = J_p N_i J_pᵀ =
//! L_i L_iᵀ` directly, and `Z_i M Z_jᵀ = 0` for `j ≠ i`, `J_j Z_iᵀ = 0` for `j < i` hold
//! by construction.
//!
//! When the higher levels leave exactly the directions the last level can get (its
//! `m_r` is at least the remaining dimension), the raw rows `J_r N_r` are ill-conditioned
//! wherever `J_r` is nearly orthogonal to the self-motion, so the last level takes a
//! basis of the remaining space itself: pivoted rows of `N_r` (= rows `E_p N_r` of the
//! M-metric projector onto `null(J^aug_{r−1})`), i.e. the same construction with unit
//! rows `J_p = E_p`. If the levels together span fewer than `n` directions, a residual
//! level built the same way takes the rest and is only damped.
//!
//! With the batched coupling (below) `N_i` is never formed: it is kept as `M⁻¹` minus the
//! low-rank terms `Z_jᵀ X_j` (`X_j = Λ_j⁻¹ Z_j`) of the higher levels, so a level of
//! dimension `m` costs `O(m n² + m n Σ_j k_j)` instead of `O(n³)`. Where the per-level
//! `Ż_i` are formed, `N_i` and `Ṅ_i` are kept explicitly (`O(n² (m + k))` per level,
//! see `Projector`).
//!
//! # Derivatives
//! `τ_μ = J̄ᵀ μ_off v` with `μ = Z (C Zᵀ + M Żᵀ)` needs `Ż` only through the coupling
//! velocities `u_i = Ż_iᵀ v_i` (block row `i` of `μ_off v` is
//! `Z_i [C (q̇ − q̇_i) + M (u − u_i)]`, `q̇_i = Z_iᵀ v_i`, `u = Σ u_i`). Two exact ways
//! (pivot selections held), chosen by [`CouplingMethod`]:
//!
//! - **Per level:** `Ż_i = J̇_p N_i + J_p Ṅ_i`, `Ṅ_1 = −M⁻¹ Ṁ M⁻¹`,
//!   `Ṅ_{i+1} = Ṅ_i − (Ż_iᵀ X_i + X_iᵀ Ż_i − X_iᵀ Λ̇_i X_i)`, `Λ̇_i = Ż_i J_pᵀ + Z_i J̇_pᵀ`,
//!   with `N_i` and `Ṅ_i` formed explicitly.
//! - **Batched, without any `Ż_i`:** stack the kept rows of all levels, `B = J_p`. Then
//!   `B M⁻¹ Bᵀ = U Λ Uᵀ` (block LDL: `U` block unit lower triangular with
//!   `U_ij = B_i X_jᵀ`, `Λ` block diagonal) and `Z = U⁻¹ A`, `A = B M⁻¹`. Differentiating,
//!   `Ż = U⁻¹ Ȧ − S Z` with `S = U⁻¹ U̇` strictly block lower; from
//!   `Ψ = U⁻¹ (d/dt B M⁻¹ Bᵀ) U⁻ᵀ = S Λ + Λ̇ + Λ Sᵀ` its blocks are
//!   `S_ij = Ψ_ij Λ_j⁻¹`, and `Ψ = Ĵ_d Zᵀ + Z Ĵ_dᵀ − Z Ṁ Zᵀ` with `Ĵ_d = U⁻¹ Ḃ`. So
//!   `u_i = M⁻¹ (Ḃᵀ w − Ṁ M⁻¹ Bᵀ w) − Σ_{j<i} X_jᵀ [Z_j (Ĵ_d,iᵀ v_i − Ṁ q̇_i) + Ĵ_d,j q̇_i]`
//!   with `w = U⁻ᵀ (0, …, v_i, …, 0)`: about a dozen products of `n × L` matrices for
//!   all `L` levels together, instead of several `n × n × k_i` products per level.
//!
//! All analytic, exact to rounding (the random-hierarchy test checks both against each
//! other and the torque against eq. (5) with finite-difference `Ż`); `Ṁ = C + Cᵀ` and
//! `J̇_i` come from the dynamics.
//!
//! # Storage
//! Row-stacked matrices (`J`, `Z`, `Ż`, `X`, …) are stored transposed (`n × k`,
//! column-major), so every row is contiguous and every product runs in the contiguous
//! kernels of [`strata_linalg::strided`].
//!
//! # Missing `J̇`
//! A level whose `J̇` was not evaluated (see [`Hierarchy::compute`] and the controller's
//! prediction of the remaining-space basis) is reported before anything reads it.

//!
//! | file | contents |
//! |---|---|
//! | [`level`] | one level's quantities (`J`, `Z`, `Λ`, `v`, …) |
//! | `basis` | the rank-revealing basis of a level and of the remaining space |
//! | `projector` | the explicit `N_i`, `Ṅ_i` of the per-level recursion |
//! | `batched` | the batched block-LDL coupling velocities |
//! | `forces` | the projection of the task forces, `τ_i^p` |

mod basis;
mod batched;
mod forces;
pub mod level;
mod projector;

pub use basis::DEFAULT_RANK_TOL;
pub use level::LevelDecoupling;

use crate::error::Result;
use basis::level_basis;
use batched::{block_diagonal_dots, block_diagonal_product, Stack};
use nalgebra::{DMatrix, DVector};
use projector::Projector;
use strata_linalg::strided::{self, gemm, MatMut, MatRef};
use strata_linalg::Op;

/// How a step gets the coupling velocities `u_i = Ż_iᵀ v_i` of `τ_μ`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
// The fixed methods are chosen only by the in-crate agreement test.
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) enum CouplingMethod {
    /// [`CouplingMethod::Batched`] when the levels have two or more directions each on
    /// average (`n ≥ 2 (r + 1)`), else [`CouplingMethod::PerLevel`]: many rank-one levels
    /// make the per-level products matrix–vector sized, where call overhead decides.
    #[default]
    Auto,
    /// All levels at once from the block-LDL factor, without any `Ż_i` (module doc).
    Batched,
    /// Every level's `Ż_i` by the recursion of the module doc, then `Ż_iᵀ v_i`.
    PerLevel,
}

/// How a level chose its basis this step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BasisKind {
    /// Rows of `J_i P_i M⁻¹` (rank-revealing pivoted selection).
    Projected,
    /// A basis of everything the higher levels left (last level or residual).
    Remaining,
}

/// The decoupling of a whole hierarchy (workspace and results of one step).
#[derive(Clone, Debug)]
pub struct Hierarchy {
    n: usize,
    pub(crate) levels: Vec<LevelDecoupling>,
    /// The residual (damping-only) level, used when the task levels span < n directions.
    pub(crate) residual: LevelDecoupling,
    pub(crate) residual_active: bool,
    stack: Stack,
    /// Whether the per-level `Ż_i` (and `Λ̇_i`) are formed: a diagnostic (the control step
    /// gets `Ż_iᵀ v_i` without them).
    want_zdot: bool,
    coupling: CouplingMethod,
    /// `W = U⁻ᵀ V` and the `K × L` / `n × L` products of the coupling velocities.
    w_blk: DMatrix<f64>,
    g_blk: DMatrix<f64>,
    p1: DMatrix<f64>,
    p2: DMatrix<f64>,
    /// Small products with the higher levels' bases (`k_j × k`).
    s1: DMatrix<f64>,
    /// Explicit `N_i`, `Ṅ_i` for the per-level `Ż_i`.
    proj: Projector,
    tmp_n: DVector<f64>,
    pm: DVector<f64>,
    /// Stacked `y` (then `r`), the stacked `v_i`, their block matrix `V` (batched
    /// coupling only), and the `n × L` products of
    /// [`Hierarchy::velocities_and_coupling`].
    y_all: DVector<f64>,
    v_all: DVector<f64>,
    v_blk: DMatrix<f64>,
    qd_all: DMatrix<f64>,
    u_all: DMatrix<f64>,
    a_all: DMatrix<f64>,
    b_all: DMatrix<f64>,
    t_all: DMatrix<f64>,
    /// Task forces `F_i` (column i) and the products of [`Hierarchy::project_forces`].
    f_all: DMatrix<f64>,
    s_all: DMatrix<f64>,
    p_all: DMatrix<f64>,
    cq: DVector<f64>,
    acc: DVector<f64>,
    /// `τ_μ`.
    pub(crate) tau_mu: DVector<f64>,
    rank_tol: f64,
}

impl Hierarchy {
    /// Workspace for `n` joints and levels of the given task dimensions.
    pub fn new(n: usize, level_dims: &[usize], rank_tol: f64) -> Self {
        let cap = level_dims.iter().copied().max().unwrap_or(0).max(n);
        Self {
            n,
            levels: level_dims
                .iter()
                .map(|&m| LevelDecoupling::new(m, n))
                .collect(),
            residual: LevelDecoupling::new(0, n),
            residual_active: false,
            stack: Stack::new(n, level_dims.len()),
            want_zdot: false,
            coupling: CouplingMethod::Auto,
            w_blk: DMatrix::zeros(n, level_dims.len() + 1),
            g_blk: DMatrix::zeros(n, level_dims.len() + 1),
            p1: DMatrix::zeros(n, level_dims.len() + 1),
            p2: DMatrix::zeros(n, level_dims.len() + 1),
            s1: DMatrix::zeros(n, cap),
            proj: Projector::new(n),
            tmp_n: DVector::zeros(n),
            pm: DVector::zeros(n),
            y_all: DVector::zeros(n),
            v_all: DVector::zeros(n),
            v_blk: DMatrix::zeros(n, level_dims.len() + 1),
            qd_all: DMatrix::zeros(n, level_dims.len() + 1),
            u_all: DMatrix::zeros(n, level_dims.len() + 1),
            a_all: DMatrix::zeros(n, level_dims.len() + 1),
            b_all: DMatrix::zeros(n, level_dims.len() + 1),
            t_all: DMatrix::zeros(n, level_dims.len() + 1),
            f_all: DMatrix::zeros(cap, level_dims.len().max(1)),
            s_all: DMatrix::zeros(n, level_dims.len().max(1)),
            p_all: DMatrix::zeros(n, level_dims.len().max(1)),
            cq: DVector::zeros(n),
            acc: DVector::zeros(n),
            tau_mu: DVector::zeros(n),
            rank_tol,
        }
    }

    /// The task levels.
    pub fn levels(&self) -> &[LevelDecoupling] {
        &self.levels
    }

    /// The residual level, if active this step.
    pub fn residual(&self) -> Option<&LevelDecoupling> {
        self.residual_active.then_some(&self.residual)
    }

    /// `C q̇` of the last step (computed for `τ_μ`; reused by the controller).
    pub fn coriolis_velocity(&self) -> &DVector<f64> {
        &self.cq
    }

    /// `τ_μ` of the last step.
    pub fn tau_mu(&self) -> &DVector<f64> {
        &self.tau_mu
    }
    /// Computes every level's basis, `Λ_i`, `v_i` and `τ_μ` from `M`, its inverse,
    /// `C`, `Ṁ`, `q̇` and the `J_i`, `J̇_i` already stored in the levels.
    pub fn compute(
        &mut self,
        m: &DMatrix<f64>,
        minv: &DMatrix<f64>,
        c: &DMatrix<f64>,
        mdot: &DMatrix<f64>,
        qd: &DVector<f64>,
    ) -> Result<()> {
        for lvl in &mut self.levels {
            lvl.rate_valid = true;
        }
        self.compute_levels(m, minv, c, mdot, qd).map(|_| ())
    }

    /// [`Hierarchy::compute`] for levels whose `J̇` may be missing (`rate_valid`
    /// false): returns `Ok(false)`, with the step's results incomplete, as soon as such a
    /// level needs a projected basis (which reads `J̇`), so that the caller evaluates
    /// its `J̇` and computes again.
    pub(crate) fn compute_levels(
        &mut self,
        m: &DMatrix<f64>,
        minv: &DMatrix<f64>,
        c: &DMatrix<f64>,
        mdot: &DMatrix<f64>,
        qd: &DVector<f64>,
    ) -> Result<bool> {
        let n = self.n;
        let per_level = match self.coupling {
            CouplingMethod::Batched => false,
            CouplingMethod::PerLevel => true,
            CouplingMethod::Auto => n < 2 * (self.levels.len() + 1),
        };
        // The per-level `Ż_i` are formed for per-level coupling or as diagnostics.
        let form_zdot = self.want_zdot || per_level;
        let ctx = Context {
            minv: MatRef::from(minv),
            mdot: MatRef::from(mdot),
            batched: !per_level,
            minv_scale: (0..n).map(|i| minv[(i, i)]).fold(0.0, f64::max),
            rank_tol: self.rank_tol,
        };
        let mut remaining = n;
        let r = self.levels.len();
        self.stack.clear(form_zdot, !per_level);
        if form_zdot {
            self.proj.start(ctx.minv, ctx.mdot)?;
        }
        for (idx, lvl) in self.levels.iter_mut().enumerate() {
            let kind = if idx + 1 == r && lvl.m >= remaining {
                BasisKind::Remaining
            } else {
                BasisKind::Projected
            };
            if kind == BasisKind::Projected && !lvl.rate_valid {
                return Ok(false);
            }
            level_basis(
                lvl,
                &self.stack,
                kind,
                &ctx,
                remaining,
                &mut self.s1,
                form_zdot.then_some(&mut self.proj),
            )?;
            self.stack.push(lvl);
            remaining -= lvl.rank;
        }
        self.residual_active = remaining > 0;
        if self.residual_active {
            level_basis(
                &mut self.residual,
                &self.stack,
                BasisKind::Remaining,
                &ctx,
                remaining,
                &mut self.s1,
                form_zdot.then_some(&mut self.proj),
            )?;
        } else {
            self.residual.rank = 0;
        }
        if self.residual_active {
            self.stack.push(&self.residual);
        }
        self.velocities_and_coupling(m, c, qd, ctx.minv, ctx.mdot, per_level)?;
        Ok(true)
    }

    /// `v_i = Λ_i⁻¹ Z_i M q̇`, the shares `q̇_i = Z_iᵀ v_i`, `u_i = Ż_iᵀ v_i`, and
    /// `τ_μ = M Σ_i X_iᵀ Z_i [C (q̇ − q̇_i) + M (u − u_i)]` (block row i of `μ_off v`), with
    /// all levels at once through the stacked bases: column `i` of the `n × L` products
    /// belongs to level `i`.
    fn velocities_and_coupling(
        &mut self,
        m: &DMatrix<f64>,
        c: &DMatrix<f64>,
        qd: &DVector<f64>,
        minv: MatRef<'_>,
        mdot: MatRef<'_>,
        per_level: bool,
    ) -> Result<()> {
        self.level_velocities(m, qd, per_level)?;
        // Q̇ = Zᵀ V (shares q̇_i = Z_iᵀ v_i), U = Żᵀ V (u_i = Ż_iᵀ v_i).
        let (n, kk) = (self.n, self.stack.k);
        let nl = self.levels.len() + usize::from(self.residual_active);
        let offsets = &self.stack.offsets[..nl];
        block_diagonal_product(
            n,
            self.stack.zt.as_slice(),
            offsets,
            &self.v_all.as_slice()[..kk],
            self.qd_all.as_mut_slice(),
        );
        if per_level {
            block_diagonal_product(
                n,
                self.stack.zdt.as_slice(),
                offsets,
                &self.v_all.as_slice()[..kk],
                self.u_all.as_mut_slice(),
            );
        } else {
            self.coupling_velocities(minv, mdot, kk, nl)?;
        }
        self.coupling_torque(m, c, qd)
    }

    /// `y = Zᵀ M q̇` for all stacked rows, then per level `v_i = Λ_i⁻¹ y_i` and the kinetic
    /// energy `½ v_iᵀ y_i`; the batched coupling also gets them as the block matrix `V`
    /// (`K × L`, `v_i` in its rows of column `i`).
    fn level_velocities(
        &mut self,
        m: &DMatrix<f64>,
        qd: &DVector<f64>,
        per_level: bool,
    ) -> Result<()> {
        let kk = self.stack.k;
        let residual_active = self.residual_active;
        let nl = self.levels.len() + usize::from(residual_active);
        // y = Zᵀ M q̇ for all stacked rows.
        gemm(
            1.0,
            MatRef::from(m),
            Op::N,
            MatRef::from(qd),
            Op::N,
            0.0,
            MatMut::from(&mut self.pm),
        )?;
        gemm(
            1.0,
            self.stack.zt_ref(),
            Op::T,
            MatRef::from(&self.pm),
            Op::N,
            0.0,
            MatMut::from(&mut self.y_all.as_mut_slice()[..kk]),
        )?;
        // v_i per level, stacked; the batched coupling also needs them as the block
        // matrix V (K × L), v_i in its rows of column i.
        if !per_level {
            MatMut::from(&mut self.v_blk).block(0, 0, kk, nl).fill(0.0);
        }
        let mut off = 0;
        for (i, lvl) in self
            .levels
            .iter_mut()
            .chain(std::iter::once(&mut self.residual).filter(|_| residual_active))
            .enumerate()
        {
            let k = lvl.rank;
            let y = &self.y_all.as_slice()[off..off + k];
            let v = &mut lvl.v.as_mut_slice()[..k];
            if k == 1 {
                // (Scalar Λ = L₀₀², as the solve would do it.)
                let l = lvl.lam_chol[(0, 0)];
                v[0] = y[0] / (l * l);
                lvl.kinetic = 0.5 * (v[0] * y[0]);
            } else {
                v.copy_from_slice(y);
                let l = MatRef::from(&lvl.lam_chol).block(0, 0, k, k);
                strided::cholesky_solve_in_place(l, MatMut::from(&mut *v))?;
                lvl.kinetic = 0.5 * strided::dot(v, y);
            }
            if !per_level {
                let ld = self.v_blk.nrows();
                self.v_blk.as_mut_slice()[off + i * ld..off + i * ld + k].copy_from_slice(v);
            }
            self.v_all.as_mut_slice()[off..off + k].copy_from_slice(v);
            off += k;
        }
        Ok(())
    }

    /// From the shares `Q̇` and the coupling velocities `U`: `τ_μ = M Xᵀ r` with
    /// `r_i = Z_i T_i`, `T_i = C q̇ + M Σ_j u_j − M u_i − C q̇_i`; copies each level's
    /// `q̇_i` and `u_i` out of the stacked products.
    fn coupling_torque(
        &mut self,
        m: &DMatrix<f64>,
        c: &DMatrix<f64>,
        qd: &DVector<f64>,
    ) -> Result<()> {
        let (n, kk) = (self.n, self.stack.k);
        let residual_active = self.residual_active;
        let nl = self.levels.len() + usize::from(residual_active);
        let (mr, cr) = (MatRef::from(m), MatRef::from(c));
        // A = M U, B = C Q̇; column i of T = C q̇ + M Σ_j u_j − A_i − B_i.
        gemm(
            1.0,
            mr,
            Op::N,
            MatRef::from(&self.u_all).left(nl),
            Op::N,
            0.0,
            MatMut::from(&mut self.a_all).left(nl),
        )?;
        gemm(
            1.0,
            cr,
            Op::N,
            MatRef::from(&self.qd_all).left(nl),
            Op::N,
            0.0,
            MatMut::from(&mut self.b_all).left(nl),
        )?;
        gemm(
            1.0,
            cr,
            Op::N,
            MatRef::from(qd),
            Op::N,
            0.0,
            MatMut::from(&mut self.cq),
        )?;
        self.tmp_n
            .as_mut_slice()
            .copy_from_slice(self.cq.as_slice());
        for i in 0..nl {
            strided::axpy(
                1.0,
                &self.a_all.as_slice()[i * n..i * n + n],
                self.tmp_n.as_mut_slice(),
            );
        }
        for i in 0..nl {
            let t = &mut self.t_all.as_mut_slice()[i * n..i * n + n];
            let (a, b) = (
                &self.a_all.as_slice()[i * n..i * n + n],
                &self.b_all.as_slice()[i * n..i * n + n],
            );
            for (((ti, si), ai), bi) in t.iter_mut().zip(self.tmp_n.as_slice()).zip(a).zip(b) {
                *ti = si - ai - bi;
            }
        }
        // r_i = Z_i T_i (stacked).
        block_diagonal_dots(
            n,
            self.stack.zt.as_slice(),
            &self.stack.offsets[..nl],
            self.t_all.as_slice(),
            &mut self.y_all.as_mut_slice()[..kk],
        );
        for (i, lvl) in self
            .levels
            .iter_mut()
            .chain(std::iter::once(&mut self.residual).filter(|_| residual_active))
            .enumerate()
        {
            lvl.qd_share
                .as_mut_slice()
                .copy_from_slice(&self.qd_all.as_slice()[i * n..i * n + n]);
            lvl.u
                .as_mut_slice()
                .copy_from_slice(&self.u_all.as_slice()[i * n..i * n + n]);
        }
        // τ_μ = M Xᵀ r (stacked).
        gemm(
            1.0,
            self.stack.xt_ref(),
            Op::N,
            MatRef::from(&self.y_all.as_slice()[..kk]),
            Op::N,
            0.0,
            MatMut::from(&mut self.acc),
        )?;
        gemm(
            1.0,
            mr,
            Op::N,
            MatRef::from(&self.acc),
            Op::N,
            0.0,
            MatMut::from(&mut self.tau_mu),
        )?;
        Ok(())
    }

    /// Forms the per-level `Ż_i` (and `Λ̇_i`) on the next [`Hierarchy::compute`] calls, for
    /// [`LevelDecoupling::z_dot`]: a diagnostic, since the control step gets the
    /// `Ż_iᵀ v_i` it needs without them (about 15 % of a step on a 17-DOF robot).
    pub fn set_z_dot(&mut self, on: bool) {
        self.want_zdot = on;
        if !on {
            for lvl in self
                .levels
                .iter_mut()
                .chain(std::iter::once(&mut self.residual))
            {
                lvl.zdt.as_mut_slice().fill(0.0);
            }
        }
    }

    /// Chooses how `Ż_iᵀ v_i` is computed (the torques agree to rounding).
    pub(crate) fn set_coupling_method(&mut self, method: CouplingMethod) {
        self.coupling = method;
    }
}

/// Step-wide inputs of [`level_basis`].
pub(crate) struct Context<'a> {
    minv: MatRef<'a>,
    mdot: MatRef<'a>,
    /// Whether the batched coupling velocities need `Ĵ_d` and the stacked `J_p`, `J̇_p`.
    batched: bool,
    minv_scale: f64,
    rank_tol: f64,
}

#[cfg(test)]
mod methods_test;
