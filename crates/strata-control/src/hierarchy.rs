//! Hierarchical (dynamically consistent) decoupling, Section II-A and eqs. (3)–(4), (7),
//! (8), for any number of levels, with rank handling and the cross-level Coriolis
//! feedback `τ_μ`.
//!
//! # Construction (SPEC §3)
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
//! # Small robots
//! For `n ≤ 8` in per-level mode, the tails of rank-one and rank-two levels, the
//! velocities and coupling, and the projected forces run in lean forms at a compile-time
//! `n`: the general path's operations in its order on whole columns, without its product
//! calls, views and copies (which cost several times this arithmetic at these sizes), so
//! their results are the general path's bit for bit (a unit test compares them; the
//! kernels' scalings by `α = β = 1` are exact and left out). A level
//! whose `J̇` was not evaluated (see [`Hierarchy::compute`] and the controller's
//! prediction of the remaining-space basis) is reported before anything reads it.

use crate::error::Result;
use nalgebra::{DMatrix, DVector};
use strata_linalg::strided::{self, gemm, MatMut, MatRef};
use strata_linalg::Op;

/// How a step gets the coupling velocities `u_i = Ż_iᵀ v_i` of `τ_μ`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum CouplingMethod {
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

/// Per-level decoupling quantities (capacity `cap = max(m_i, n)` rows).
#[derive(Clone, Debug)]
pub struct LevelDecoupling {
    /// Task dimension `m_i` (rows of `J_i`); 0 for the residual level.
    pub(crate) m: usize,
    /// `J_i` and `J̇_i` (`m × n`), written by the controller before [`Hierarchy::compute`].
    pub(crate) j: DMatrix<f64>,
    pub(crate) jdot: DMatrix<f64>,
    /// `J_iᵀ`, `J̇_iᵀ` and `M⁻¹ J_iᵀ` (`n × m`).
    jt: DMatrix<f64>,
    jdt: DMatrix<f64>,
    at: DMatrix<f64>,
    /// Column of the single unit entry of every row, when `J` is a joint selection
    /// (then `M⁻¹ Jᵀ` and `J M⁻¹ Jᵀ` are gathers from `M⁻¹`).
    selection: Vec<usize>,
    is_selection: bool,
    /// `J̇ = 0` this step (constant Jacobians, e.g. joint tasks): the `J̇` products are skipped.
    jdot_zero: bool,
    /// `J` and `J̇` of the previous step and whether `jt`, `jdt`, the selection and
    /// `jdot_zero` were derived from them: constant Jacobians (joint tasks) are then
    /// not transposed and classified again.
    j_prev: DMatrix<f64>,
    jdot_prev: DMatrix<f64>,
    derived_valid: bool,
    /// `J`, `J̇` are the unchanged constant Jacobians of the previous step (set by the
    /// controller), so they need not even be compared.
    pub(crate) jacobian_held: bool,
    /// `J̇` was written this step. The controller skips it on a level that took the
    /// remaining-space basis last step (which never reads `J̇`); if the level needs a
    /// projected basis after all, [`Hierarchy::compute_levels`] reports it.
    pub(crate) rate_valid: bool,
    /// For unit kept rows (joint selections and remaining-space bases): the column of
    /// each kept row's unit entry, so products with `J_pᵀ` are gathers.
    unit_cols: Vec<usize>,
    /// `W_iᵀ = N_i J_iᵀ` (projected) or `N_i` (remaining), `n × cap`.
    wt: DMatrix<f64>,
    g: DMatrix<f64>,
    perm: Vec<usize>,
    /// Rank kept on this level (hierarchy-consistent dimension).
    pub(crate) rank: usize,
    pub(crate) basis: BasisKind,
    /// Kept rows `J_pᵀ`, `J̇_pᵀ` (first `rank` columns).
    jpt: DMatrix<f64>,
    jpdt: DMatrix<f64>,
    /// `Z_iᵀ`, `Ż_iᵀ`, `X_iᵀ = Z_iᵀ Λ_i⁻¹` (first `rank` columns).
    pub(crate) zt: DMatrix<f64>,
    zdt: DMatrix<f64>,
    pub(crate) xt: DMatrix<f64>,
    /// `Uᵀ` column block `X_{<i} J_pᵀ` (`K_{<i} × rank`) of the block-LDL factor
    /// `J_p M⁻¹ J_pᵀ = U Λ Uᵀ` of all kept rows (see the module doc), and `Ĵ_dᵀ`, the
    /// level's rows of `U⁻¹ J̇_p` transposed (`n × rank`; valid if `jd_nonzero`).
    uq: DMatrix<f64>,
    jdhat: DMatrix<f64>,
    jd_nonzero: bool,
    /// `J̇_p = 0` (not stored) this step.
    jpd_zero: bool,
    /// `u_i = Ż_iᵀ v_i` of the last step.
    u: DVector<f64>,
    /// Cholesky factor of `Λ_i` and `Λ̇_i` (leading `rank × rank`).
    lam_chol: DMatrix<f64>,
    lamdot: DMatrix<f64>,
    tmp: DMatrix<f64>,
    /// Whether the controller wants `Φ_i = J_i M⁻¹ J_iᵀ` (for a damping design).
    pub(crate) want_phi: bool,
    phi: DMatrix<f64>,
    /// `v_i = Λ_i⁻¹ Z_i M q̇`.
    v: DVector<f64>,
    /// Joint-velocity share `Z_iᵀ v_i`.
    pub(crate) qd_share: DVector<f64>,
    /// Kinetic energy `½ v_iᵀ Λ_i v_i`.
    pub(crate) kinetic: f64,
}

impl LevelDecoupling {
    fn new(m: usize, n: usize) -> Self {
        let cap = m.max(n);
        Self {
            m,
            j: DMatrix::zeros(m, n),
            jdot: DMatrix::zeros(m, n),
            jt: DMatrix::zeros(n, m),
            jdt: DMatrix::zeros(n, m),
            at: DMatrix::zeros(n, m),
            selection: vec![0; m],
            is_selection: false,
            jdot_zero: false,
            j_prev: DMatrix::zeros(m, n),
            jdot_prev: DMatrix::zeros(m, n),
            derived_valid: false,
            jacobian_held: false,
            rate_valid: true,
            unit_cols: vec![0; cap],
            wt: DMatrix::zeros(n, cap),
            g: DMatrix::zeros(cap, cap),
            perm: (0..cap).collect(),
            rank: 0,
            basis: BasisKind::Projected,
            jpt: DMatrix::zeros(n, cap),
            jpdt: DMatrix::zeros(n, cap),
            zt: DMatrix::zeros(n, cap),
            zdt: DMatrix::zeros(n, cap),
            xt: DMatrix::zeros(n, cap),
            uq: DMatrix::zeros(n, cap),
            jdhat: DMatrix::zeros(n, cap),
            jd_nonzero: false,
            jpd_zero: true,
            u: DVector::zeros(n),
            lam_chol: DMatrix::zeros(cap, cap),
            lamdot: DMatrix::zeros(cap, cap),
            tmp: DMatrix::zeros(n, cap),
            want_phi: false,
            phi: DMatrix::zeros(m, m),
            v: DVector::zeros(cap),
            qd_share: DVector::zeros(n),
            kinetic: 0.0,
        }
    }

    /// Rank kept on this level.
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// `Z_i` (rank × n; allocates — for tests and reports).
    pub fn z(&self) -> DMatrix<f64> {
        self.zt.columns(0, self.rank).transpose()
    }

    /// `Z_iᵀ` (n × rank), without allocating.
    pub fn z_transpose(&self) -> nalgebra::DMatrixView<'_, f64> {
        self.zt.columns(0, self.rank)
    }

    /// `Ż_i` (rank × n; allocates — for tests and reports). Formed while
    /// [`Hierarchy::set_z_dot`] is on, or when the step uses
    /// [`CouplingMethod::PerLevel`]; zeros otherwise (the batched step needs only
    /// `Ż_iᵀ v_i`).
    pub fn z_dot(&self) -> DMatrix<f64> {
        self.zdt.columns(0, self.rank).transpose()
    }

    /// `u_i = Ż_iᵀ v_i` (n), the level's coupling velocity of the last step.
    pub fn coupling_velocity(&self) -> nalgebra::DVectorView<'_, f64> {
        self.u.rows(0, self.u.len())
    }

    /// Hierarchy-consistent velocity `v_i` (rank entries).
    pub fn v(&self) -> nalgebra::DVectorView<'_, f64> {
        self.v.rows(0, self.rank)
    }

    /// `Λ_i = Z_i M Z_iᵀ` (allocates; for tests and reports).
    pub fn lambda(&self) -> DMatrix<f64> {
        let l = self.lam_chol.view((0, 0), (self.rank, self.rank));
        l * l.transpose()
    }

    /// The level's stacked task Jacobian `J_i` (`m_i × n`).
    pub fn jacobian(&self) -> nalgebra::DMatrixView<'_, f64> {
        self.j.columns(0, self.j.ncols())
    }

    /// Its time derivative `J̇_i`. Not evaluated on a level that takes the
    /// remaining-space basis (it never needs it), unless the controller is asked to
    /// (`Controller::set_unused_rates`); it then holds an earlier step's value.
    pub fn jacobian_dot(&self) -> nalgebra::DMatrixView<'_, f64> {
        self.jdot.columns(0, self.jdot.ncols())
    }

    /// How the basis was chosen this step.
    pub fn basis(&self) -> BasisKind {
        self.basis
    }

    /// Kinetic energy of the level's motion, `½ v_iᵀ Λ_i v_i`.
    pub fn kinetic(&self) -> f64 {
        self.kinetic
    }

    /// `Φ_i = J_i M⁻¹ J_iᵀ`, the inverse of the level's (unprojected) task-space inertia,
    /// when the controller asked for it (a damping-ratio design).
    pub fn task_inverse_inertia(&self) -> Option<&DMatrix<f64>> {
        self.want_phi.then_some(&self.phi)
    }

    fn zt_ref(&self) -> MatRef<'_> {
        MatRef::from(&self.zt).left(self.rank)
    }

    fn xt_ref(&self) -> MatRef<'_> {
        MatRef::from(&self.xt).left(self.rank)
    }

    /// `X_iᵀ = Z_iᵀ Λ_i⁻¹` (n × rank) for the controller's projections.
    pub(crate) fn x_transpose_ref(&self) -> MatRef<'_> {
        self.xt_ref()
    }

    /// `Z_iᵀ` (n × rank) for the controller's projections.
    pub(crate) fn z_transpose_ref(&self) -> MatRef<'_> {
        self.zt_ref()
    }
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
    /// For `n ≤ 8`: rank-one and rank-two levels in per-level mode take their lean tails,
    /// and the per-level velocities and the projected forces their lean forms (off only
    /// in the test that checks them bit for bit against the general path).
    lean_tails: bool,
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

/// The bases of the levels computed so far, side by side (`n × K`, `K = Σ_j k_j ≤ n`), so
/// that a level's coupling to all higher levels is a handful of larger products instead
/// of a loop over the levels.
#[derive(Clone, Debug)]
struct Stack {
    zt: DMatrix<f64>,
    zdt: DMatrix<f64>,
    xt: DMatrix<f64>,
    /// Kept rows `J_pᵀ`, `J̇_pᵀ` (zero columns where `J̇ = 0`) and `Ĵ_dᵀ` of the stacked
    /// levels.
    jpt: DMatrix<f64>,
    jpdt: DMatrix<f64>,
    jdhat: DMatrix<f64>,
    /// Whether any stacked level has `J̇_p ≠ 0` / `Ĵ_d ≠ 0`.
    jpd_any: bool,
    jd_any: bool,
    /// Column offset and rank of every stacked level (`Uᵀ` blocks in the levels).
    offsets: Vec<(usize, usize)>,
    /// What this step stacks besides `Zᵀ`, `Xᵀ`: `Żᵀ` (per-level `Ż`) and `J_pᵀ`, `J̇_pᵀ`,
    /// `Ĵ_dᵀ` (batched coupling velocities).
    form_zdot: bool,
    batched: bool,
    k: usize,
}

impl Stack {
    /// Workspace for `n` joints and `levels` task levels (plus the residual level).
    fn new(n: usize, levels: usize) -> Self {
        Self {
            zt: DMatrix::zeros(n, n),
            zdt: DMatrix::zeros(n, n),
            xt: DMatrix::zeros(n, n),
            jpt: DMatrix::zeros(n, n),
            jpdt: DMatrix::zeros(n, n),
            jdhat: DMatrix::zeros(n, n),
            jpd_any: false,
            jd_any: false,
            offsets: Vec::with_capacity(levels + 1),
            form_zdot: false,
            batched: false,
            k: 0,
        }
    }

    fn clear(&mut self, form_zdot: bool, batched: bool) {
        self.k = 0;
        self.jpd_any = false;
        self.jd_any = false;
        self.offsets.clear();
        self.form_zdot = form_zdot;
        self.batched = batched;
    }

    /// Appends a level.
    fn push(&mut self, lvl: &LevelDecoupling) {
        let (n, k, o) = (self.zt.nrows(), lvl.rank, self.k);
        self.offsets.push((o, k));
        if k == 0 {
            return;
        }
        let cols = o * n..(o + k) * n;
        self.zt.as_mut_slice()[cols.clone()].copy_from_slice(&lvl.zt.as_slice()[..k * n]);
        self.xt.as_mut_slice()[cols.clone()].copy_from_slice(&lvl.xt.as_slice()[..k * n]);
        if self.batched {
            self.push_batched(lvl, cols.clone());
        }
        if self.form_zdot {
            self.zdt.as_mut_slice()[cols].copy_from_slice(&lvl.zdt.as_slice()[..k * n]);
        }
        self.k += k;
    }

    fn push_batched(&mut self, lvl: &LevelDecoupling, cols: std::ops::Range<usize>) {
        let k = lvl.rank;
        let n = self.zt.nrows();
        self.jpt.as_mut_slice()[cols.clone()].copy_from_slice(&lvl.jpt.as_slice()[..k * n]);
        if lvl.jpd_zero {
            self.jpdt.as_mut_slice()[cols.clone()].fill(0.0);
        } else {
            self.jpdt.as_mut_slice()[cols.clone()].copy_from_slice(&lvl.jpdt.as_slice()[..k * n]);
            self.jpd_any = true;
        }
        if lvl.jd_nonzero {
            self.jdhat.as_mut_slice()[cols.clone()].copy_from_slice(&lvl.jdhat.as_slice()[..k * n]);
            self.jd_any = true;
        } else {
            self.jdhat.as_mut_slice()[cols.clone()].fill(0.0);
        }
    }

    fn zt_ref(&self) -> MatRef<'_> {
        MatRef::from(&self.zt).left(self.k)
    }

    fn xt_ref(&self) -> MatRef<'_> {
        MatRef::from(&self.xt).left(self.k)
    }

    fn jdhat_ref(&self) -> MatRef<'_> {
        MatRef::from(&self.jdhat).left(self.k)
    }
}

/// Default relative pivot threshold of the rank decision (see [`Hierarchy`]).
pub const DEFAULT_RANK_TOL: f64 = 1e-8;

/// Diagonally pivoted Cholesky of the leading `d × d` block of `g` (PSD), in place in
/// `l` (lower, in pivoted order). Stops after `max_rank` pivots or when the largest
/// remaining pivot is `≤ tol`. Returns the rank; `perm[..rank]` are the chosen indices.
fn pivoted_cholesky(
    g: &DMatrix<f64>,
    d: usize,
    tol: f64,
    max_rank: usize,
    l: &mut DMatrix<f64>,
    perm: &mut [usize],
) -> usize {
    let (ldg, ldl) = (g.nrows(), l.nrows());
    let (gs, ls) = (g.as_slice(), l.as_mut_slice());
    if d.min(max_rank) == 1 {
        // One pivot (a one-dimensional task, or one direction left): the largest
        // diagonal entry, without copying the block.
        let mut best = 0;
        for i in 1..d {
            if gs[i + i * ldg] > gs[best + best * ldg] {
                best = i;
            }
        }
        let piv = gs[best + best * ldg];
        if piv.is_nan() || piv <= tol {
            return 0;
        }
        perm[0] = best;
        ls[0] = piv.sqrt();
        return 1;
    }
    if d == 2 {
        // Two-dimensional tasks (a planar position) written out, with the general
        // path's operations in its order.
        let (g00, g10, g11) = (gs[0], gs[1], gs[1 + ldg]);
        let (best, other, piv, rest) = if g11 > g00 {
            (1, 0, g11, g00)
        } else {
            (0, 1, g00, g11)
        };
        if piv.is_nan() || piv <= tol {
            return 0;
        }
        let s = piv.sqrt();
        let l10 = g10 * (1.0 / s);
        (perm[0], perm[1]) = (best, other);
        ls[0] = s;
        ls[ldl] = 0.0;
        let piv2 = rest - l10 * l10;
        if piv2.is_nan() || piv2 <= tol {
            return 1;
        }
        ls[1] = l10;
        ls[1 + ldl] = piv2.sqrt();
        return 2;
    }
    // Work on a copy of the block in `l` (lower triangle only), permuting as we go.
    for c in 0..d {
        perm[c] = c;
        ls[c * ldl + c..c * ldl + d].copy_from_slice(&gs[c * ldg + c..c * ldg + d]);
    }
    // Symmetric access to the lower triangle.
    let idx = |i: usize, k: usize| if i >= k { i + k * ldl } else { k + i * ldl };
    let mut rank = 0;
    for p in 0..d.min(max_rank) {
        let mut best = p;
        for i in p + 1..d {
            if ls[i + i * ldl] > ls[best + best * ldl] {
                best = i;
            }
        }
        let piv = ls[best + best * ldl];
        // NaN pivots also stop the factorisation.
        if piv.is_nan() || piv <= tol {
            break;
        }
        if best != p {
            perm.swap(p, best);
            // Symmetric swap of rows/columns p and best in the lower triangle.
            for k in 0..d {
                if k != p && k != best {
                    let (a, b) = (idx(p, k), idx(best, k));
                    ls.swap(a, b);
                }
            }
            ls.swap(p + p * ldl, best + best * ldl);
        }
        let s = piv.sqrt();
        ls[p + p * ldl] = s;
        let inv = 1.0 / s;
        for x in &mut ls[p * ldl + p + 1..p * ldl + d] {
            *x *= inv;
        }
        rank += 1;
        if rank == d.min(max_rank) {
            // No further pivot: the trailing block is never read.
            break;
        }
        // Trailing update of the lower triangle, column by column.
        for c in p + 1..d {
            let lc = ls[c + p * ldl];
            let (head, tail) = ls.split_at_mut(c * ldl);
            strided::axpy(-lc, &head[p * ldl + c..p * ldl + d], &mut tail[c..d]);
        }
    }
    // Leading rank × rank block as a proper lower factor.
    for c in 0..rank {
        for i in 0..c {
            ls[i + c * ldl] = 0.0;
        }
    }
    rank
}

/// Whether every column of `Jᵀ` (every row of `J`) is a unit vector; their positions go
/// to `sel`.
fn find_selection(jt: &DMatrix<f64>, sel: &mut [usize]) -> bool {
    let n = jt.nrows();
    for (a, col) in jt.as_slice().chunks(n.max(1)).enumerate() {
        let mut hit = None;
        for (i, &x) in col.iter().enumerate() {
            if x == 1.0 && hit.is_none() {
                hit = Some(i);
            } else if x != 0.0 {
                return false;
            }
        }
        match hit {
            Some(i) => sel[a] = i,
            None => return false,
        }
    }
    true
}

/// `dst[r, c] = src[cols[c], r]`, i.e. `srcᵀ J_pᵀ` for unit rows `J_p = [e_cols[c]]ᵀ`: the
/// product as an exact gather.
fn gather_unit(src: MatRef<'_>, cols: &[usize], mut dst: MatMut<'_>) {
    for (c, &col) in cols.iter().enumerate() {
        for r in 0..dst.nrows() {
            *dst.at_mut(r, c) = src.at(col, r);
        }
    }
}

/// `out = A V` for `V` (`K × L`) block diagonal: column `i` of `out` (`n × L`,
/// contiguous columns) is `Σ_c v[c] a_c` over the columns `c` of block `i` of `a`
/// (`n × K`, contiguous columns, blocks at `offsets`), i.e. `A_i v_i`. (A dense product
/// with the zero blocks of `V` would do `L` times the work; for the per-level shares
/// `Z_iᵀ v_i` that is most of it.)
fn block_diagonal_product(
    n: usize,
    a: &[f64],
    offsets: &[(usize, usize)],
    v: &[f64],
    out: &mut [f64],
) {
    strata_linalg::by_size!(
        n,
        block_diagonal_product_sized(a, offsets, v, out),
        block_diagonal_product_loops(n, a, offsets, v, out)
    )
}

#[inline(never)]
fn block_diagonal_product_sized<const N: usize>(
    a: &[f64],
    offsets: &[(usize, usize)],
    v: &[f64],
    out: &mut [f64],
) {
    // (Whole columns as arrays: one bounds check each, and no vector set-up for the
    // one or two columns a block usually has.)
    let col = |c: usize| -> &[f64; N] { a[c * N..c * N + N].try_into().expect("N entries") };
    for (i, &(off, k)) in offsets.iter().enumerate() {
        let o: &mut [f64; N] = (&mut out[i * N..i * N + N]).try_into().expect("N entries");
        if k == 0 {
            *o = [0.0; N];
            continue;
        }
        let (a0, v0) = (col(off), v[off]);
        let mut acc: [f64; N] = std::array::from_fn(|r| v0 * a0[r]);
        for (c, &vc) in v.iter().enumerate().take(off + k).skip(off + 1) {
            let ac = col(c);
            for r in 0..N {
                acc[r] += vc * ac[r];
            }
        }
        *o = acc;
    }
}

#[inline(always)]
fn block_diagonal_product_loops(
    n: usize,
    a: &[f64],
    offsets: &[(usize, usize)],
    v: &[f64],
    out: &mut [f64],
) {
    for (i, &(off, k)) in offsets.iter().enumerate() {
        let o = &mut out[i * n..i * n + n];
        if k == 0 {
            o.fill(0.0);
            continue;
        }
        // The first column scaled, then the others added (no zero fill).
        let (a0, v0) = (&a[off * n..off * n + n], v[off]);
        for r in 0..n {
            o[r] = v0 * a0[r];
        }
        for c in off + 1..off + k {
            let (ac, vc) = (&a[c * n..c * n + n], v[c]);
            for r in 0..n {
                o[r] += vc * ac[r];
            }
        }
    }
}

/// The diagonal blocks of `Aᵀ T`: `r[c] = a_c · t_i` for every column `c` of block `i` of
/// `a` (`n × K`, contiguous columns, blocks at `offsets`) and column `i` of `t` (`n × L`,
/// contiguous columns), i.e. `r_i = A_iᵀ t_i` stacked (the off-diagonal blocks are never
/// needed).
fn block_diagonal_dots(n: usize, a: &[f64], offsets: &[(usize, usize)], t: &[f64], r: &mut [f64]) {
    strata_linalg::by_size!(
        n,
        block_diagonal_dots_sized(a, offsets, t, r),
        block_diagonal_dots_loops(n, a, offsets, t, r)
    )
}

#[inline(never)]
fn block_diagonal_dots_sized<const N: usize>(
    a: &[f64],
    offsets: &[(usize, usize)],
    t: &[f64],
    r: &mut [f64],
) {
    let dot = |ac: &[f64; N], ti: &[f64; N]| -> f64 { (0..N).map(|l| ac[l] * ti[l]).sum() };
    for (i, &(off, k)) in offsets.iter().enumerate() {
        let ti: &[f64; N] = t[i * N..i * N + N].try_into().expect("N entries");
        if k == 1 {
            // (One column, the common case: without the loop, whose vectorised form
            // costs several times this dot to set up.)
            r[off] = dot(a[off * N..off * N + N].try_into().expect("N entries"), ti);
            continue;
        }
        for c in off..off + k {
            r[c] = dot(a[c * N..c * N + N].try_into().expect("N entries"), ti);
        }
    }
}

#[inline(always)]
fn block_diagonal_dots_loops(
    n: usize,
    a: &[f64],
    offsets: &[(usize, usize)],
    t: &[f64],
    r: &mut [f64],
) {
    for (i, &(off, k)) in offsets.iter().enumerate() {
        let ti = &t[i * n..i * n + n];
        for c in off..off + k {
            let ac = &a[c * n..c * n + n];
            r[c] = (0..n).map(|l| ac[l] * ti[l]).sum();
        }
    }
}

/// `dst (n × m) = srcᵀ` for an `m × n` source.
fn transpose_into(src: &DMatrix<f64>, dst: &mut DMatrix<f64>) {
    let (m, n) = src.shape();
    let (s, d) = (src.as_slice(), dst.as_mut_slice());
    if m == 1 {
        // A single row is laid out as its own transpose.
        d[..n].copy_from_slice(s);
        return;
    }
    if m == 2 {
        // (A planar position: the two rows out of the interleaved columns.)
        let (d0, d1) = d[..2 * n].split_at_mut(n);
        for ((c, a), b) in s.chunks_exact(2).zip(d0).zip(d1) {
            *a = c[0];
            *b = c[1];
        }
        return;
    }
    for c in 0..n {
        for r in 0..m {
            d[c + r * n] = s[r + c * m];
        }
    }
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
            lean_tails: true,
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

    /// Where the controller writes the task force `F_i` of level `i` (`m_i` entries)
    /// before [`Hierarchy::project_forces`].
    pub(crate) fn force_slot(&mut self, i: usize) -> &mut [f64] {
        let (m, ld) = (self.levels[i].m, self.f_all.nrows());
        &mut self.f_all.as_mut_slice()[i * ld..i * ld + m]
    }

    /// The projected torques `τ_i^p = J̄_iᵀ Z_i J_iᵀ F_i = M X_iᵀ Z_i J_iᵀ F_i` (5) of all
    /// task levels at once: `S = [J_iᵀ F_i]`, `r_i = Z_i s_i`, `T_i = X_iᵀ r_i`, then
    /// `M T` (column i is `τ_i^p`, see [`Hierarchy::projected`]).
    pub(crate) fn project_forces(&mut self, m: &DMatrix<f64>) -> Result<()> {
        let n = self.n;
        let r = self.levels.len();
        if self.lean_tails && (2..=8).contains(&n) && self.stack.offsets.len() >= r {
            strata_linalg::by_size!(
                n,
                project_forces_sized(self, m.as_slice()),
                unreachable!("n in 2..=8")
            );
            return Ok(());
        }
        let ldf = self.f_all.nrows();
        for (i, lvl) in self.levels.iter().enumerate() {
            let (f, s) = (
                &self.f_all.as_slice()[i * ldf..i * ldf + lvl.m],
                &mut self.s_all.as_mut_slice()[i * n..i * n + n],
            );
            if lvl.m == 1 {
                // (A scalar task: its one column scaled, without the product's set-up.)
                for (si, &ji) in s.iter_mut().zip(&lvl.jt.as_slice()[..n]) {
                    *si = f[0] * ji;
                }
            } else {
                gemm(
                    1.0,
                    MatRef::from(&lvl.jt),
                    Op::N,
                    MatRef::from(f),
                    Op::N,
                    0.0,
                    MatMut::from(s),
                )?;
            }
        }
        // r_i = Z_i s_i (stacked), then T_i = X_iᵀ r_i.
        let kt: usize = self.levels.iter().map(|l| l.rank).sum();
        let offsets = &self.stack.offsets[..r.min(self.stack.offsets.len())];
        block_diagonal_dots(
            n,
            self.stack.zt.as_slice(),
            offsets,
            self.s_all.as_slice(),
            &mut self.y_all.as_mut_slice()[..kt],
        );
        block_diagonal_product(
            n,
            self.stack.xt.as_slice(),
            offsets,
            &self.y_all.as_slice()[..kt],
            self.t_all.as_mut_slice(),
        );
        gemm(
            1.0,
            MatRef::from(m),
            Op::N,
            MatRef::from(&self.t_all).left(r),
            Op::N,
            0.0,
            MatMut::from(&mut self.p_all).left(r),
        )
        .map_err(Into::into)
    }

    /// `τ_i^p` of task level `i` from the last [`Hierarchy::project_forces`].
    pub(crate) fn projected(&self, i: usize) -> &[f64] {
        &self.p_all.as_slice()[i * self.n..(i + 1) * self.n]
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
            lean_tails: self.lean_tails,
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
        let n = self.n;
        if per_level && self.lean_tails && (2..=8).contains(&n) {
            return strata_linalg::by_size!(
                n,
                velocities_per_level(self, m.as_slice(), c.as_slice(), qd.as_slice()),
                unreachable!("n in 2..=8")
            );
        }
        let kk = self.stack.k;
        let residual_active = self.residual_active;
        let nl = self.levels.len() + usize::from(residual_active);
        let (mr, cr) = (MatRef::from(m), MatRef::from(c));
        // y = Zᵀ M q̇ for all stacked rows.
        gemm(
            1.0,
            mr,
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
        // Q̇ = Zᵀ V (shares q̇_i = Z_iᵀ v_i), U = Żᵀ V (u_i = Ż_iᵀ v_i).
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
}

impl Hierarchy {
    /// `U = Żᵀ V` (column i: `u_i = Ż_iᵀ v_i`) without forming any `Ż_i`, from the
    /// block-LDL factor `J_p M⁻¹ J_pᵀ = U Λ Uᵀ` of all kept rows (see the module doc):
    /// column i is `M⁻¹ (J̇_pᵀ w − Ṁ M⁻¹ J_pᵀ w) − Xᵀ g`, with `w = U⁻ᵀ V_i` and `g` the
    /// blocks `j < i` of `Z (Ĵ_dᵀ v_i − Ṁ q̇_i) + Ĵ_d q̇_i` (`q̇_i = Z_iᵀ v_i`, already in
    /// `qd_all`).
    fn coupling_velocities(
        &mut self,
        minv: MatRef<'_>,
        mdot: MatRef<'_>,
        kk: usize,
        nl: usize,
    ) -> Result<()> {
        if kk == 0 || nl == 0 {
            return Ok(());
        }
        let nlev = self.levels.len();
        // W = U⁻ᵀ V: Uᵀ is block upper triangular with unit diagonal blocks and column
        // blocks Q_i above them; back substitution, last block first.
        MatMut::from(&mut self.w_blk)
            .block(0, 0, kk, nl)
            .copy_from(MatRef::from(&self.v_blk).block(0, 0, kk, nl))?;
        for (idx, &(off, k)) in self.stack.offsets.iter().enumerate().rev() {
            if off == 0 || k == 0 {
                continue;
            }
            let lvl = if idx < nlev {
                &self.levels[idx]
            } else {
                &self.residual
            };
            // (W_i to scratch: it and the rows above it are blocks of one matrix.)
            MatMut::from(&mut self.p2)
                .block(0, 0, k, nl)
                .copy_from(MatRef::from(&self.w_blk).block(off, 0, k, nl))?;
            gemm(
                -1.0,
                MatRef::from(&lvl.uq).block(0, 0, off, k),
                Op::N,
                MatRef::from(&self.p2).block(0, 0, k, nl),
                Op::N,
                1.0,
                MatMut::from(&mut self.w_blk).block(0, 0, off, nl),
            )?;
        }
        let w = MatRef::from(&self.w_blk).block(0, 0, kk, nl);
        let stack = &self.stack;
        // Ȧᵀ W = M⁻¹ (J̇_pᵀ W − Ṁ M⁻¹ J_pᵀ W).
        gemm(
            1.0,
            MatRef::from(&stack.jpt).left(kk),
            Op::N,
            w,
            Op::N,
            0.0,
            MatMut::from(&mut self.p1).left(nl),
        )?;
        gemm(
            1.0,
            minv,
            Op::N,
            MatRef::from(&self.p1).left(nl),
            Op::N,
            0.0,
            MatMut::from(&mut self.p2).left(nl),
        )?;
        let beta = if stack.jpd_any {
            gemm(
                1.0,
                MatRef::from(&stack.jpdt).left(kk),
                Op::N,
                w,
                Op::N,
                0.0,
                MatMut::from(&mut self.p1).left(nl),
            )?;
            1.0
        } else {
            0.0
        };
        gemm(
            -1.0,
            mdot,
            Op::N,
            MatRef::from(&self.p2).left(nl),
            Op::N,
            beta,
            MatMut::from(&mut self.p1).left(nl),
        )?;
        gemm(
            1.0,
            minv,
            Op::N,
            MatRef::from(&self.p1).left(nl),
            Op::N,
            0.0,
            MatMut::from(&mut self.u_all).left(nl),
        )?;
        // S Z part: G = Z (Ĵ_dᵀ V − Ṁ Q̇) + Ĵ_d Q̇, blocks j < i of column i.
        let qd_all = MatRef::from(&self.qd_all).left(nl);
        gemm(
            -1.0,
            mdot,
            Op::N,
            qd_all,
            Op::N,
            0.0,
            MatMut::from(&mut self.p2).left(nl),
        )?;
        if stack.jd_any {
            gemm(
                1.0,
                MatRef::from(&stack.jdhat).left(kk),
                Op::N,
                MatRef::from(&self.v_blk).block(0, 0, kk, nl),
                Op::N,
                1.0,
                MatMut::from(&mut self.p2).left(nl),
            )?;
        }
        gemm(
            1.0,
            stack.zt_ref(),
            Op::T,
            MatRef::from(&self.p2).left(nl),
            Op::N,
            0.0,
            MatMut::from(&mut self.g_blk).block(0, 0, kk, nl),
        )?;
        if stack.jd_any {
            gemm(
                1.0,
                stack.jdhat_ref(),
                Op::T,
                qd_all,
                Op::N,
                1.0,
                MatMut::from(&mut self.g_blk).block(0, 0, kk, nl),
            )?;
        }
        let ldg = self.g_blk.nrows();
        for (i, &(off, _)) in stack.offsets.iter().enumerate().take(nl) {
            self.g_blk.as_mut_slice()[i * ldg + off..i * ldg + kk].fill(0.0);
        }
        // U −= Zᵀ Λ⁻¹ G = Xᵀ G.
        gemm(
            -1.0,
            stack.xt_ref(),
            Op::N,
            MatRef::from(&self.g_blk).block(0, 0, kk, nl),
            Op::N,
            1.0,
            MatMut::from(&mut self.u_all).left(nl),
        )
        .map_err(Into::into)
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
    pub fn set_coupling_method(&mut self, method: CouplingMethod) {
        self.coupling = method;
    }
}

/// [`Hierarchy::velocities_and_coupling`] in per-level mode at the compile-time size
/// `N = n ≤ 8`: the same quantities by the same sums in the same order (bit for bit), on
/// whole columns, without the product calls, views and copies of the general form, which
/// cost several times this arithmetic at these sizes.
// (Index loops: they spell out the kernels' order of operations, which is the point.)
#[allow(clippy::needless_range_loop)]
#[inline(never)]
fn velocities_per_level<const N: usize>(
    h: &mut Hierarchy,
    m: &[f64],
    c: &[f64],
    qd: &[f64],
) -> Result<()> {
    let col = |v: &[f64], j: usize| -> [f64; N] { v[j * N..j * N + N].try_into().expect("N") };
    // a x as the product kernel forms it: sequential sums over the columns of a.
    let times = |a: &[f64], x: &[f64; N]| -> [f64; N] {
        let a = square::<N>(a);
        let mut acc = [0.0; N];
        for l in 0..N {
            for t in 0..N {
                acc[t] += a[l][t] * x[l];
            }
        }
        acc
    };
    let qd: [f64; N] = qd[..N].try_into().expect("N");
    let kk = h.stack.k;
    let residual_active = h.residual_active;
    let nl = h.levels.len() + usize::from(residual_active);
    let (zt, zdt, xt) = (
        h.stack.zt.as_slice(),
        h.stack.zdt.as_slice(),
        h.stack.xt.as_slice(),
    );
    // y = Zᵀ M q̇ for all stacked rows (a single row as the kernel's single entry).
    let pm = times(m, &qd);
    let y = &mut h.y_all.as_mut_slice()[..kk];
    if kk == 1 {
        let mut acc = 0.0;
        for l in 0..N {
            acc += zt[l] * pm[l];
        }
        y[0] = acc;
    } else {
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = strided::dot(&col(zt, i), &pm);
        }
    }
    // v_i, the shares q̇_i = Z_iᵀ v_i and u_i = Ż_iᵀ v_i, level by level.
    let cq = times(c, &qd);
    let mut off = 0;
    let y = h.y_all.as_slice();
    let v_all = h.v_all.as_mut_slice();
    for (i, lvl) in h
        .levels
        .iter_mut()
        .chain(std::iter::once(&mut h.residual).filter(|_| residual_active))
        .enumerate()
    {
        let k = lvl.rank;
        let yk = &y[off..off + k];
        let v = &mut lvl.v.as_mut_slice()[..k];
        if k == 1 {
            let l = lvl.lam_chol[(0, 0)];
            v[0] = yk[0] / (l * l);
            lvl.kinetic = 0.5 * (v[0] * yk[0]);
        } else {
            v.copy_from_slice(yk);
            let l = MatRef::from(&lvl.lam_chol).block(0, 0, k, k);
            strided::cholesky_solve_in_place(l, MatMut::from(&mut *v))?;
            lvl.kinetic = 0.5 * strided::dot(v, yk);
        }
        v_all[off..off + k].copy_from_slice(v);
        // (The block products: the first column scaled, then the others added.)
        let (mut share, mut u) = ([0.0; N], [0.0; N]);
        if k > 0 {
            let (z0, zd0, v0) = (col(zt, off), col(zdt, off), v[0]);
            for t in 0..N {
                share[t] = v0 * z0[t];
                u[t] = v0 * zd0[t];
            }
            for (cidx, &vc) in v.iter().enumerate().skip(1) {
                let (zc, zdc) = (col(zt, off + cidx), col(zdt, off + cidx));
                for t in 0..N {
                    share[t] += vc * zc[t];
                    u[t] += vc * zdc[t];
                }
            }
        }
        lvl.qd_share.as_mut_slice().copy_from_slice(&share);
        lvl.u.as_mut_slice().copy_from_slice(&u);
        h.qd_all.as_mut_slice()[i * N..i * N + N].copy_from_slice(&share);
        h.u_all.as_mut_slice()[i * N..i * N + N].copy_from_slice(&u);
        off += k;
    }
    // A_i = M u_i, B_i = C q̇_i; T_i = (C q̇ + Σ_j A_j) − A_i − B_i; r = Z_i T_i.
    let (qd_all, u_all) = (h.qd_all.as_slice(), h.u_all.as_slice());
    let (a_all, b_all) = (h.a_all.as_mut_slice(), h.b_all.as_mut_slice());
    for i in 0..nl {
        let a = times(m, &col(u_all, i));
        let b = times(c, &col(qd_all, i));
        a_all[i * N..i * N + N].copy_from_slice(&a);
        b_all[i * N..i * N + N].copy_from_slice(&b);
    }
    let mut tmp = cq;
    for i in 0..nl {
        let a = col(a_all, i);
        for t in 0..N {
            tmp[t] += a[t];
        }
    }
    let r = &mut h.y_all.as_mut_slice()[..kk];
    for (i, &(off, k)) in h.stack.offsets[..nl].iter().enumerate() {
        let (a, b) = (col(a_all, i), col(b_all, i));
        let mut ti = [0.0; N];
        for t in 0..N {
            ti[t] = tmp[t] - a[t] - b[t];
        }
        for cidx in off..off + k {
            let zc = col(zt, cidx);
            r[cidx] = (0..N).map(|l| zc[l] * ti[l]).sum();
        }
    }
    // τ_μ = M Xᵀ r.
    let mut acc = [0.0; N];
    for l in 0..kk {
        let xl = col(xt, l);
        for t in 0..N {
            acc[t] += xl[t] * r[l];
        }
    }
    h.cq.as_mut_slice().copy_from_slice(&cq);
    h.tau_mu.as_mut_slice().copy_from_slice(&times(m, &acc));
    Ok(())
}

/// The `N × N` column-major matrix at the start of `v` as its columns (one length check,
/// then constant indices: the lean paths' products unroll without bounds checks).
#[inline(always)]
fn square<const N: usize>(v: &[f64]) -> &[[f64; N]; N] {
    v[..N * N].as_chunks::<N>().0.try_into().expect("N columns")
}

/// [`Hierarchy::project_forces`] at the compile-time size `N = n ≤ 8`, level by level on
/// whole columns: the general form's sums in its order (bit for bit) without its product
/// calls and passes over the stacked storage.
// (Index loops: they spell out the kernels' order of operations, which is the point.)
#[allow(clippy::needless_range_loop)]
#[inline(never)]
fn project_forces_sized<const N: usize>(h: &mut Hierarchy, m: &[f64]) {
    let col = |v: &[f64], j: usize| -> [f64; N] { v[j * N..j * N + N].try_into().expect("N") };
    let ldf = h.f_all.nrows();
    let (zt, xt) = (h.stack.zt.as_slice(), h.stack.xt.as_slice());
    let (f_all, p_all) = (h.f_all.as_slice(), h.p_all.as_mut_slice());
    for ((i, lvl), &(off, k)) in h.levels.iter().enumerate().zip(&h.stack.offsets) {
        // s = J_iᵀ F_i (a scalar task's column scaled).
        let (f, jt) = (&f_all[i * ldf..i * ldf + lvl.m], lvl.jt.as_slice());
        let mut s = [0.0; N];
        if lvl.m == 1 {
            let j0 = col(jt, 0);
            for t in 0..N {
                s[t] = f[0] * j0[t];
            }
        } else {
            for (l, &fl) in f.iter().enumerate() {
                let jl = col(jt, l);
                for t in 0..N {
                    s[t] += jl[t] * fl;
                }
            }
        }
        // T_i = X_iᵀ (Z_i s) (first column scaled, then the others added), τ_i^p = M T_i.
        let mut t_i = [0.0; N];
        for c in off..off + k {
            let zc = col(zt, c);
            let rc: f64 = (0..N).map(|l| zc[l] * s[l]).sum();
            let xc = col(xt, c);
            for t in 0..N {
                if c == off {
                    t_i[t] = rc * xc[t];
                } else {
                    t_i[t] += rc * xc[t];
                }
            }
        }
        let (m, mut p) = (square::<N>(m), [0.0; N]);
        for l in 0..N {
            for t in 0..N {
                p[t] += m[l][t] * t_i[l];
            }
        }
        p_all[i * N..i * N + N].copy_from_slice(&p);
    }
}

/// Step-wide inputs of [`level_basis`].
struct Context<'a> {
    minv: MatRef<'a>,
    mdot: MatRef<'a>,
    /// Whether the batched coupling velocities need `Ĵ_d` and the stacked `J_p`, `J̇_p`.
    batched: bool,
    minv_scale: f64,
    rank_tol: f64,
    lean_tails: bool,
}

/// The higher levels' projector `N_i = M⁻¹ − Σ_{j<i} Z_jᵀ X_j` and its time derivative
/// `Ṅ_i`, formed explicitly (`n × n` each) whenever the per-level `Ż_i` are: then
/// `Ż_iᵀ = Ṅ_i J_pᵀ + N_i J̇_pᵀ` and, after the level,
/// `N_{i+1} = N_i − Z_iᵀ X_i`, `Ṅ_{i+1} = Ṅ_i − (B X_i + X_iᵀ Bᵀ)` with
/// `B = Ż_iᵀ − ½ X_iᵀ Λ̇_i` (the module doc's recursion, `Ż_iᵀ X_i + X_iᵀ Ż_i −
/// X_iᵀ Λ̇_i X_i`, as two rank-`k` products). A level then costs a handful of products of
/// `n × n` by its own `k` columns, where the stacked form needed several products with
/// all higher levels' bases (most of them matrix–vector sized for rank-one levels). In
/// per-level mode the levels' `Wᵀ = N_i Jᵀ` and remaining-space bases use `N_i` as well.
#[derive(Clone, Debug)]
struct Projector {
    n: DMatrix<f64>,
    ndot: DMatrix<f64>,
    /// `B` (`n × k`), and `Ṁ M⁻¹` at the start.
    b: DMatrix<f64>,
}

impl Projector {
    fn new(n: usize) -> Self {
        Self {
            n: DMatrix::zeros(n, n),
            ndot: DMatrix::zeros(n, n),
            b: DMatrix::zeros(n, n),
        }
    }

    /// `N_1 = M⁻¹`, `Ṅ_1 = −M⁻¹ Ṁ M⁻¹`.
    fn start(&mut self, minv: MatRef<'_>, mdot: MatRef<'_>) -> Result<()> {
        MatMut::from(&mut self.n).copy_from(minv)?;
        gemm(
            1.0,
            mdot,
            Op::N,
            minv,
            Op::N,
            0.0,
            MatMut::from(&mut self.b),
        )?;
        gemm(
            -1.0,
            minv,
            Op::N,
            MatRef::from(&self.b),
            Op::N,
            0.0,
            MatMut::from(&mut self.ndot),
        )
        .map_err(Into::into)
    }

    /// Removes a level of rank `k` (`Zᵀ`, `Xᵀ`, `Żᵀ` and `Λ̇` of the level) from `N`, `Ṅ`.
    fn remove(&mut self, lvl: &LevelDecoupling, k: usize) -> Result<()> {
        let (zt, xt, zdt) = (
            MatRef::from(&lvl.zt).left(k),
            MatRef::from(&lvl.xt).left(k),
            MatRef::from(&lvl.zdt).left(k),
        );
        let n = self.n.nrows();
        if k == 1 {
            // (Rank one, the common case: `Λ̇` is a scalar and `B = Żᵀ − ½ λ̇ Xᵀ` is formed
            // inside the update.)
            let h = 0.5 * lvl.lamdot[(0, 0)];
            let (nm, ndm) = (self.n.as_mut_slice(), self.ndot.as_mut_slice());
            remove_rank_one(
                nm,
                ndm,
                &zt.col(0)[..n],
                &xt.col(0)[..n],
                &zdt.col(0)[..n],
                h,
            );
            return Ok(());
        }
        let mut b = MatMut::from(&mut self.b).left(k);
        b.copy_from(zdt)?;
        let lamdot = MatRef::from(&lvl.lamdot).block(0, 0, k, k);
        gemm(-0.5, xt, Op::N, lamdot, Op::N, 1.0, b)?;
        let b = MatRef::from(&self.b).left(k);
        let (nm, ndm) = (self.n.as_mut_slice(), self.ndot.as_mut_slice());
        for l in 0..k {
            let (z, x, b) = (&zt.col(l)[..n], &xt.col(l)[..n], &b.col(l)[..n]);
            remove_rank_one(nm, ndm, z, x, b, 0.0);
        }
        Ok(())
    }
}

/// `N −= z xᵀ`, `Ṅ −= b xᵀ + x bᵀ` with `b = y − h x` (column `c`: `N_c −= x_c z`,
/// `Ṅ_c −= x_c b + b_c x`) on column-major `n × n` storage, `n = z.len()` (unrolled for
/// `n ≤ 8`, see `strata_linalg::by_size!`).
fn remove_rank_one(nm: &mut [f64], ndm: &mut [f64], z: &[f64], x: &[f64], y: &[f64], h: f64) {
    let n = z.len();
    strata_linalg::by_size!(
        n,
        remove_rank_one_sized(nm, ndm, z, x, y, h),
        remove_rank_one_loops(n, nm, ndm, z, x, y, h)
    )
}

#[inline(never)]
fn remove_rank_one_sized<const N: usize>(
    nm: &mut [f64],
    ndm: &mut [f64],
    z: &[f64],
    x: &[f64],
    y: &[f64],
    h: f64,
) {
    let arr = |v: &[f64]| -> [f64; N] { v[..N].try_into().expect("N entries") };
    let (z, x, y) = (arr(z), arr(x), arr(y));
    // b once (the loop form recomputes it per column; same values).
    let b: [f64; N] = std::array::from_fn(|r| y[r] - h * x[r]);
    for c in 0..N {
        let (xc, bc) = (x[c], b[c]);
        let nc: &mut [f64; N] = (&mut nm[c * N..c * N + N]).try_into().expect("N entries");
        for r in 0..N {
            nc[r] -= xc * z[r];
        }
        let ndc: &mut [f64; N] = (&mut ndm[c * N..c * N + N]).try_into().expect("N entries");
        for r in 0..N {
            ndc[r] -= xc * b[r] + bc * x[r];
        }
    }
}

#[inline(always)]
fn remove_rank_one_loops(
    n: usize,
    nm: &mut [f64],
    ndm: &mut [f64],
    z: &[f64],
    x: &[f64],
    y: &[f64],
    h: f64,
) {
    let (nm, ndm) = (&mut nm[..n * n], &mut ndm[..n * n]);
    let (z, x, y) = (&z[..n], &x[..n], &y[..n]);
    for c in 0..n {
        let (xc, bc) = (x[c], y[c] - h * x[c]);
        let (nc, ndc) = (&mut nm[c * n..c * n + n], &mut ndm[c * n..c * n + n]);
        for r in 0..n {
            nc[r] -= xc * z[r];
            ndc[r] -= xc * (y[r] - h * x[r]) + bc * x[r];
        }
    }
}

/// Basis, `Λ`, `X` of one level given the stacked levels above it, and `Ż` (with `Λ̇`
/// and the update of the explicit projector if lower levels need it) when `proj` is
/// given. In per-level mode (`!ctx.batched`) the level's `Wᵀ` and remaining-space basis
/// come from the explicit `N_i` of `proj`; otherwise from the stacked form.
#[allow(clippy::too_many_arguments)]
fn level_basis(
    lvl: &mut LevelDecoupling,
    prev: &Stack,
    kind: BasisKind,
    ctx: &Context<'_>,
    remaining: usize,
    s1: &mut DMatrix<f64>,
    proj: Option<&mut Projector>,
) -> Result<()> {
    let n = ctx.minv.nrows();
    let m = lvl.m;
    lvl.basis = kind;
    let unchanged = lvl.derived_valid
        && lvl.rate_valid
        && (lvl.jacobian_held
            || (lvl.j.as_slice() == lvl.j_prev.as_slice()
                && lvl.jdot.as_slice() == lvl.jdot_prev.as_slice()));
    if m > 0 && !unchanged {
        transpose_into(&lvl.j, &mut lvl.jt);
        lvl.is_selection = find_selection(&lvl.jt, &mut lvl.selection);
        if lvl.rate_valid {
            lvl.jdot_zero = lvl.jdot.as_slice().iter().all(|&x| x == 0.0);
            // With J̇ = 0 every use of J̇ᵀ is skipped, so it need not be transposed.
            if !lvl.jdot_zero {
                transpose_into(&lvl.jdot, &mut lvl.jdt);
            }
            lvl.j_prev.as_mut_slice().copy_from_slice(lvl.j.as_slice());
            lvl.jdot_prev
                .as_mut_slice()
                .copy_from_slice(lvl.jdot.as_slice());
            lvl.derived_valid = true;
        } else {
            // (Only a remaining-space basis gets here, which reads no J̇.)
            lvl.jdot_zero = true;
            lvl.derived_valid = false;
        }
    } else if m == 0 {
        lvl.is_selection = false;
        lvl.jdot_zero = true;
    }
    // The explicit projector serves the level's own basis in per-level mode.
    let explicit_basis = !ctx.batched && proj.is_some();
    if lvl.want_phi || (kind == BasisKind::Projected && !explicit_basis) {
        // Aᵀ = M⁻¹ Jᵀ
        if lvl.is_selection {
            for (a, &col) in lvl.selection.iter().enumerate() {
                lvl.at.as_mut_slice()[a * n..a * n + n].copy_from_slice(ctx.minv.col(col));
            }
        } else {
            gemm(
                1.0,
                ctx.minv,
                Op::N,
                MatRef::from(&lvl.jt),
                Op::N,
                0.0,
                MatMut::from(&mut lvl.at),
            )?;
        }
    }
    if lvl.want_phi {
        if lvl.is_selection {
            for (b, &cb) in lvl.selection.iter().enumerate() {
                for (a, &ca) in lvl.selection.iter().enumerate() {
                    lvl.phi[(a, b)] = ctx.minv.at(ca, cb);
                }
            }
        } else {
            strided::gemm_tn_symmetric(
                1.0,
                MatRef::from(&lvl.jt),
                MatRef::from(&lvl.at),
                MatMut::from(&mut lvl.phi),
            )?;
        }
    }
    if remaining == 0 {
        lvl.rank = 0;
        return Ok(());
    }
    let kp = prev.k;
    let (d, tol) = match kind {
        BasisKind::Projected => {
            match proj.as_deref() {
                Some(pj) if explicit_basis => {
                    // Wᵀ = N Jᵀ, G = J N Jᵀ (gathers from N for a joint selection).
                    if lvl.is_selection {
                        for (a, &ca) in lvl.selection.iter().enumerate() {
                            lvl.wt.as_mut_slice()[a * n..a * n + n]
                                .copy_from_slice(pj.n.column(ca).as_slice());
                            for (b, &cb) in lvl.selection.iter().enumerate() {
                                lvl.g[(b, a)] = pj.n[(cb, ca)];
                            }
                        }
                    } else {
                        gemm(
                            1.0,
                            MatRef::from(&pj.n),
                            Op::N,
                            MatRef::from(&lvl.jt),
                            Op::N,
                            0.0,
                            MatMut::from(&mut lvl.wt).left(m),
                        )?;
                    }
                }
                _ => {
                    // Wᵀ = N Jᵀ = M⁻¹ Jᵀ − Σ_j X_jᵀ (Z_j Jᵀ)
                    MatMut::from(&mut lvl.wt)
                        .left(m)
                        .copy_from(MatRef::from(&lvl.at))?;
                    if kp > 0 {
                        let p = MatMut::from(&mut *s1).block(0, 0, kp, m);
                        if lvl.is_selection {
                            gather_unit(prev.zt_ref(), &lvl.selection[..m], p);
                        } else {
                            gemm(
                                1.0,
                                prev.zt_ref(),
                                Op::T,
                                MatRef::from(&lvl.jt),
                                Op::N,
                                0.0,
                                p,
                            )?;
                        }
                        gemm(
                            -1.0,
                            prev.xt_ref(),
                            Op::N,
                            MatRef::from(&*s1).block(0, 0, kp, m),
                            Op::N,
                            1.0,
                            MatMut::from(&mut lvl.wt).left(m),
                        )?;
                    }
                }
            }
            // G = W Jᵀ (= J N Jᵀ), exactly symmetric so round-off cannot make the
            // pivoting asymmetric. On the first level N = M⁻¹, so G is Φ if computed.
            if kp == 0 && lvl.want_phi {
                MatMut::from(&mut lvl.g)
                    .block(0, 0, m, m)
                    .copy_from(MatRef::from(&lvl.phi))?;
            } else if !(explicit_basis && lvl.is_selection) {
                strided::gemm_tn_symmetric(
                    1.0,
                    MatRef::from(&lvl.wt).left(m),
                    MatRef::from(&lvl.jt),
                    MatMut::from(&mut lvl.g).block(0, 0, m, m),
                )?;
            }
            // Scale of the unprojected task, max_a ‖J_a‖² · max diag(M⁻¹): within a
            // factor n of max diag(J M⁻¹ Jᵀ), and enough for a relative threshold.
            let jmax = (0..m)
                .map(|a| {
                    let c = &lvl.jt.as_slice()[a * n..a * n + n];
                    strided::dot(c, c)
                })
                .fold(0.0, f64::max);
            (m, ctx.rank_tol * jmax * ctx.minv_scale)
        }
        BasisKind::Remaining => (n, 1e-14 * ctx.minv_scale),
    };
    let k = match (kind, proj.as_deref()) {
        (BasisKind::Projected, _) => {
            pivoted_cholesky(&lvl.g, d, tol, remaining, &mut lvl.lam_chol, &mut lvl.perm)
        }
        // Exactly `remaining` directions are left; the tolerance only guards against
        // round-off. The explicit N is its own Gram matrix (N M N = N), its columns the
        // candidate rows.
        (BasisKind::Remaining, Some(pj)) if explicit_basis => {
            lvl.wt.as_mut_slice()[..n * n].copy_from_slice(pj.n.as_slice());
            pivoted_cholesky(&pj.n, n, tol, remaining, &mut lvl.lam_chol, &mut lvl.perm)
        }
        (BasisKind::Remaining, _) => remaining_basis(lvl, prev, ctx, tol, remaining),
    };
    lvl.rank = k;
    if k == 0 {
        return Ok(());
    }
    if k == 1 && !ctx.batched && ctx.lean_tails {
        if let Some(pj) = proj {
            return rank_one_level(lvl, kind, remaining, pj);
        }
    }
    if k == 2 && !ctx.batched && ctx.lean_tails && (2..=8).contains(&n) {
        if let Some(pj) = proj {
            strata_linalg::by_size!(
                n,
                rank_two_level(lvl, kind, remaining, pj),
                unreachable!("n in 2..=8")
            );
            return Ok(());
        }
    }
    // Kept rows: Zᵀ = columns of Wᵀ, J_pᵀ, J̇_pᵀ.
    let unit_rows = kind == BasisKind::Remaining || lvl.is_selection;
    let jpdot_zero = kind == BasisKind::Remaining || lvl.jdot_zero;
    for row in 0..k {
        let p = lvl.perm[row];
        lvl.unit_cols[row] = match kind {
            BasisKind::Remaining => p,
            BasisKind::Projected => lvl.selection.get(p).copied().unwrap_or(0),
        };
        let (zt, wt) = (lvl.zt.as_mut_slice(), lvl.wt.as_slice());
        zt[row * n..row * n + n].copy_from_slice(&wt[p * n..p * n + n]);
        let (jpt, jpdt) = (
            &mut lvl.jpt.as_mut_slice()[row * n..row * n + n],
            &mut lvl.jpdt.as_mut_slice()[row * n..row * n + n],
        );
        match kind {
            BasisKind::Projected => {
                jpt.copy_from_slice(&lvl.jt.as_slice()[p * n..p * n + n]);
                if !jpdot_zero {
                    jpdt.copy_from_slice(&lvl.jdt.as_slice()[p * n..p * n + n]);
                }
            }
            BasisKind::Remaining => {
                jpt.fill(0.0);
                jpt[p] = 1.0;
            }
        }
    }
    let (jpt, jpdt) = (
        MatRef::from(&lvl.jpt).left(k),
        MatRef::from(&lvl.jpdt).left(k),
    );
    lvl.jpd_zero = jpdot_zero;
    if kp > 0 && ctx.batched {
        // Q = X_{<i} J_pᵀ: the level's column block of Uᵀ.
        let q = MatMut::from(&mut lvl.uq).block(0, 0, kp, k);
        if unit_rows {
            gather_unit(prev.xt_ref(), &lvl.unit_cols[..k], q);
        } else {
            gemm(1.0, prev.xt_ref(), Op::T, jpt, Op::N, 0.0, q)?;
        }
    }
    // Ĵ_dᵀ = J̇_pᵀ − Ĵ_d,<iᵀ Q (the level's rows of U⁻¹ J̇_p).
    let from_above = kp > 0 && prev.jd_any;
    lvl.jd_nonzero = ctx.batched && (!jpdot_zero || from_above);
    if lvl.jd_nonzero {
        let mut jd = MatMut::from(&mut lvl.jdhat).left(k);
        if jpdot_zero {
            jd.fill(0.0);
        } else {
            jd.copy_from(jpdt)?;
        }
        if from_above {
            let q = MatRef::from(&lvl.uq).block(0, 0, kp, k);
            gemm(-1.0, prev.jdhat_ref(), Op::N, q, Op::N, 1.0, jd)?;
        }
    }
    // Xᵀ = Zᵀ Λ⁻¹ = Zᵀ L⁻ᵀ L⁻¹ (triangular solves, no inverse).
    MatMut::from(&mut lvl.xt)
        .left(k)
        .copy_from(MatRef::from(&lvl.zt).left(k))?;
    strided::cholesky_solve_right_in_place(
        MatRef::from(&lvl.lam_chol).block(0, 0, k, k),
        MatMut::from(&mut lvl.xt).left(k),
    )?;
    let Some(pj) = proj else {
        return Ok(());
    };
    // Żᵀ = Ṅ J_pᵀ + N J̇_pᵀ (gathers of Ṅ for unit rows).
    if unit_rows {
        for (row, &c) in lvl.unit_cols[..k].iter().enumerate() {
            lvl.zdt.as_mut_slice()[row * n..row * n + n]
                .copy_from_slice(pj.ndot.column(c).as_slice());
        }
    } else {
        let mut zdt = MatMut::from(&mut lvl.zdt).left(k);
        gemm(
            1.0,
            MatRef::from(&pj.ndot),
            Op::N,
            jpt,
            Op::N,
            0.0,
            zdt.reborrow(),
        )?;
        if !jpdot_zero {
            gemm(1.0, MatRef::from(&pj.n), Op::N, jpdt, Op::N, 1.0, zdt)?;
        }
    }
    if k < remaining {
        // Λ̇ = Ż J_pᵀ + Z J̇_pᵀ, then the lower levels' N and Ṅ.
        let mut ld = MatMut::from(&mut lvl.lamdot).block(0, 0, k, k);
        let (zt, zdt) = (
            MatRef::from(&lvl.zt).left(k),
            MatRef::from(&lvl.zdt).left(k),
        );
        if unit_rows {
            gather_unit(zdt, &lvl.unit_cols[..k], ld.reborrow());
        } else {
            gemm(1.0, zdt, Op::T, jpt, Op::N, 0.0, ld.reborrow())?;
        }
        if !jpdot_zero {
            gemm(1.0, zt, Op::T, jpdt, Op::N, 1.0, ld.reborrow())?;
        }
        symmetrize(ld);
        pj.remove(lvl, k)?;
    }
    Ok(())
}

/// The rest of [`level_basis`] for a level of rank one in per-level mode (four of the
/// paper's five levels): the same quantities with scalar `Λ`, `Λ̇` and without the
/// general path's block views, in the same order of operations (bit for bit the general
/// path's results up to `n = 8`, where its single-entry products are sequential sums).
fn rank_one_level(
    lvl: &mut LevelDecoupling,
    kind: BasisKind,
    remaining: usize,
    pj: &mut Projector,
) -> Result<()> {
    let n = pj.n.nrows();
    strata_linalg::by_size!(
        n,
        rank_one_level_sized(lvl, kind, remaining, pj),
        rank_one_level_loops(n, lvl, kind, remaining, pj)
    );
    Ok(())
}

#[inline(never)]
fn rank_one_level_sized<const N: usize>(
    lvl: &mut LevelDecoupling,
    kind: BasisKind,
    remaining: usize,
    pj: &mut Projector,
) {
    rank_one_level_loops(N, lvl, kind, remaining, pj)
}

#[inline(always)]
fn rank_one_level_loops(
    n: usize,
    lvl: &mut LevelDecoupling,
    kind: BasisKind,
    remaining: usize,
    pj: &mut Projector,
) {
    let p = lvl.perm[0];
    let unit = kind == BasisKind::Remaining || lvl.is_selection;
    let jpdot_zero = kind == BasisKind::Remaining || lvl.jdot_zero;
    let c = match kind {
        BasisKind::Remaining => p,
        BasisKind::Projected => lvl.selection.get(p).copied().unwrap_or(0),
    };
    lvl.unit_cols[0] = c;
    lvl.jpd_zero = jpdot_zero;
    lvl.jd_nonzero = false;
    // Zᵀ = column p of Wᵀ, J_pᵀ, J̇_pᵀ; Xᵀ = Zᵀ / λ with λ = L₀₀².
    let inv = 1.0 / (lvl.lam_chol[(0, 0)] * lvl.lam_chol[(0, 0)]);
    {
        let (z, x, w) = (
            &mut lvl.zt.as_mut_slice()[..n],
            &mut lvl.xt.as_mut_slice()[..n],
            &lvl.wt.as_slice()[p * n..p * n + n],
        );
        z.copy_from_slice(w);
        for (xi, &zi) in x.iter_mut().zip(w) {
            *xi = zi * inv;
        }
    }
    let jpt = &mut lvl.jpt.as_mut_slice()[..n];
    match kind {
        BasisKind::Projected => {
            jpt.copy_from_slice(&lvl.jt.as_slice()[p * n..p * n + n]);
            if !jpdot_zero {
                lvl.jpdt.as_mut_slice()[..n].copy_from_slice(&lvl.jdt.as_slice()[p * n..p * n + n]);
            }
        }
        BasisKind::Remaining => {
            jpt.fill(0.0);
            jpt[p] = 1.0;
        }
    }
    // Żᵀ = Ṅ J_pᵀ + N J̇_pᵀ (a column of Ṅ for a unit row); the products' sums as the
    // product kernels form them (sequential over the columns of Ṅ and N).
    let zd = &mut lvl.zdt.as_mut_slice()[..n];
    if unit {
        zd.copy_from_slice(&pj.ndot.as_slice()[c * n..c * n + n]);
    } else {
        let (nd, jp) = (&pj.ndot.as_slice()[..n * n], &lvl.jpt.as_slice()[..n]);
        zd.fill(0.0);
        for (l, &jl) in jp.iter().enumerate() {
            for (zt, &a) in zd.iter_mut().zip(&nd[l * n..l * n + n]) {
                *zt += a * jl;
            }
        }
        if !jpdot_zero {
            let (nm, jpd) = (&pj.n.as_slice()[..n * n], &lvl.jpdt.as_slice()[..n]);
            let acc = &mut lvl.tmp.as_mut_slice()[..n];
            acc.fill(0.0);
            for (l, &jl) in jpd.iter().enumerate() {
                for (at, &a) in acc.iter_mut().zip(&nm[l * n..l * n + n]) {
                    *at += a * jl;
                }
            }
            for (zt, &at) in zd.iter_mut().zip(acc.iter()) {
                *zt += at;
            }
        }
    }
    if 1 < remaining {
        // λ̇ = ż · j_p + z · j̇_p (sequential sums, as the general path's single-entry
        // products), then the lower levels' N and Ṅ: N −= z xᵀ, Ṅ −= b xᵀ + x bᵀ with
        // b = ż − ½ λ̇ x.
        let (z, zd, jp, jpd) = (
            &lvl.zt.as_slice()[..n],
            &lvl.zdt.as_slice()[..n],
            &lvl.jpt.as_slice()[..n],
            &lvl.jpdt.as_slice()[..n],
        );
        let mut lamdot = if unit {
            zd[c]
        } else {
            zd.iter().zip(jp).fold(0.0, |acc, (a, b)| acc + a * b)
        };
        if !jpdot_zero {
            lamdot += z.iter().zip(jpd).fold(0.0, |acc, (a, b)| acc + a * b);
        }
        lvl.lamdot[(0, 0)] = lamdot;
        let x = &lvl.xt.as_slice()[..n];
        let (nm, ndm) = (pj.n.as_mut_slice(), pj.ndot.as_mut_slice());
        remove_rank_one(nm, ndm, z, x, zd, 0.5 * lamdot);
    }
}

/// `Σ_l x_l y_l` in the two-lane partial sums of the product kernel's 2 × 2 dots (so
/// that [`rank_two_level`] reproduces the general path's `Λ̇` bit for bit).
#[inline(always)]
fn dot_two_lanes<const N: usize>(x: &[f64; N], y: &[f64; N]) -> f64 {
    let mut s = [0.0; 2];
    for i in 0..N / 2 {
        for t in 0..2 {
            s[t] += x[2 * i + t] * y[2 * i + t];
        }
    }
    let mut r = s[0] + s[1];
    if N % 2 == 1 {
        r += x[N - 1] * y[N - 1];
    }
    r
}

/// The rest of [`level_basis`] for a level of rank two in per-level mode (the paper's
/// level 1, a planar position), at the compile-time size `N = n ≤ 8`: the general path's
/// operations in its order (bit for bit its results) without its block views, product
/// calls and their set-up, which cost several times this arithmetic.
// (Index loops: they spell out the kernels' order of operations, which is the point.)
#[allow(clippy::needless_range_loop)]
#[inline(never)]
fn rank_two_level<const N: usize>(
    lvl: &mut LevelDecoupling,
    kind: BasisKind,
    remaining: usize,
    pj: &mut Projector,
) {
    type Col<const N: usize> = [f64; N];
    let col = |v: &[f64], c: usize| -> Col<N> { v[c * N..c * N + N].try_into().expect("N") };
    let unit = kind == BasisKind::Remaining || lvl.is_selection;
    let jpdot_zero = kind == BasisKind::Remaining || lvl.jdot_zero;
    lvl.jpd_zero = jpdot_zero;
    lvl.jd_nonzero = false;
    // Kept rows: Zᵀ = columns of Wᵀ, J_pᵀ, J̇_pᵀ.
    let (mut z, mut jp, mut jpd) = ([[0.0; N]; 2], [[0.0; N]; 2], [[0.0; N]; 2]);
    for row in 0..2 {
        let p = lvl.perm[row];
        lvl.unit_cols[row] = match kind {
            BasisKind::Remaining => p,
            BasisKind::Projected => lvl.selection.get(p).copied().unwrap_or(0),
        };
        z[row] = col(lvl.wt.as_slice(), p);
        match kind {
            BasisKind::Projected => {
                jp[row] = col(lvl.jt.as_slice(), p);
                if !jpdot_zero {
                    jpd[row] = col(lvl.jdt.as_slice(), p);
                }
            }
            BasisKind::Remaining => jp[row][p] = 1.0,
        }
    }
    // Xᵀ = Zᵀ Λ⁻¹ with Λ = L Lᵀ: Y Lᵀ = Z forwards, then X L = Y backwards (the right
    // solve's steps, scaling by the inverse pivots).
    let (l00, l10, l11) = (
        lvl.lam_chol[(0, 0)],
        lvl.lam_chol[(1, 0)],
        lvl.lam_chol[(1, 1)],
    );
    let (inv0, inv1) = (1.0 / l00, 1.0 / l11);
    let mut x = [[0.0; N]; 2];
    for t in 0..N {
        let y0 = z[0][t] * inv0;
        let y1 = (z[1][t] + -l10 * y0) * inv1;
        let x1 = y1 * inv1;
        x[1][t] = x1;
        x[0][t] = (y0 + -l10 * x1) * inv0;
    }
    // Żᵀ = Ṅ J_pᵀ + N J̇_pᵀ (columns of Ṅ for unit rows).
    let mut zd = [[0.0; N]; 2];
    for row in 0..2 {
        if unit {
            zd[row] = col(pj.ndot.as_slice(), lvl.unit_cols[row]);
            continue;
        }
        let (nd, nm) = (
            square::<N>(pj.ndot.as_slice()),
            square::<N>(pj.n.as_slice()),
        );
        let mut acc = [0.0; N];
        for l in 0..N {
            for t in 0..N {
                acc[t] += nd[l][t] * jp[row][l];
            }
        }
        if !jpdot_zero {
            let mut acc2 = [0.0; N];
            for l in 0..N {
                for t in 0..N {
                    acc2[t] += nm[l][t] * jpd[row][l];
                }
            }
            for t in 0..N {
                acc[t] += acc2[t];
            }
        }
        zd[row] = acc;
    }
    for row in 0..2 {
        lvl.zt.as_mut_slice()[row * N..row * N + N].copy_from_slice(&z[row]);
        lvl.xt.as_mut_slice()[row * N..row * N + N].copy_from_slice(&x[row]);
        lvl.jpt.as_mut_slice()[row * N..row * N + N].copy_from_slice(&jp[row]);
        if !jpdot_zero {
            lvl.jpdt.as_mut_slice()[row * N..row * N + N].copy_from_slice(&jpd[row]);
        }
        lvl.zdt.as_mut_slice()[row * N..row * N + N].copy_from_slice(&zd[row]);
    }
    if 2 >= remaining {
        return;
    }
    // Λ̇ = Ż J_pᵀ + Z J̇_pᵀ, symmetrised; then the lower levels' N and Ṅ.
    let mut ld = [[0.0; 2]; 2];
    for r in 0..2 {
        for c in 0..2 {
            ld[r][c] = if unit {
                zd[r][lvl.unit_cols[c]]
            } else {
                dot_two_lanes(&zd[r], &jp[c])
            };
            if !jpdot_zero {
                ld[r][c] += dot_two_lanes(&z[r], &jpd[c]);
            }
        }
    }
    let v = 0.5 * (ld[1][0] + ld[0][1]);
    ld[1][0] = v;
    ld[0][1] = v;
    for r in 0..2 {
        for c in 0..2 {
            lvl.lamdot[(r, c)] = ld[r][c];
        }
    }
    // B = Żᵀ − ½ Xᵀ Λ̇ (as the product kernel forms it), then one rank-one update per row.
    for j in 0..2 {
        let mut b = [0.0; N];
        for t in 0..N {
            let mut acc = 0.0;
            acc += x[0][t] * ld[0][j];
            acc += x[1][t] * ld[1][j];
            b[t] = -0.5 * acc + zd[j][t];
        }
        let (nm, ndm) = (pj.n.as_mut_slice(), pj.ndot.as_mut_slice());
        remove_rank_one(nm, ndm, &z[j], &x[j], &b, 0.0);
    }
}

/// Rank-revealing pivoted Cholesky of the remaining-space projector
/// `N = M⁻¹ − Σ_j Z_jᵀ X_j` (the Gram matrix of its own rows, `N M N = N`), computing only
/// the diagonal and the pivot columns of `N` (`O(n K k)` instead of forming `N`, `O(n² K)`).
/// The pivot columns go to `wt` at their own index (they are the kept rows of `N`), the
/// factor of `Λ = N[p, p]` to `lam_chol`, the pivots to `perm`. Returns the rank.
fn remaining_basis(
    lvl: &mut LevelDecoupling,
    prev: &Stack,
    ctx: &Context<'_>,
    tol: f64,
    max_rank: usize,
) -> usize {
    let n = ctx.minv.nrows();
    let kp = prev.k;
    let (zt, xt) = (prev.zt.as_slice(), prev.xt.as_slice());
    // Diagonal of N, in `v` (free until the velocities are computed; cap ≥ n entries).
    let diag = &mut lvl.v.as_mut_slice()[..n];
    for (i, di) in diag.iter_mut().enumerate() {
        let mut v = ctx.minv.at(i, i);
        for l in 0..kp {
            v -= zt[i + l * n] * xt[i + l * n];
        }
        *di = v;
    }
    let lcols = lvl.tmp.as_mut_slice();
    let mut rank = 0;
    while rank < max_rank {
        let mut best = usize::MAX;
        let mut dmax = f64::NEG_INFINITY;
        for (i, &di) in diag.iter().enumerate() {
            if di > dmax {
                dmax = di;
                best = i;
            }
        }
        // A NaN diagonal also stops here.
        if best == usize::MAX || dmax.is_nan() || dmax <= tol {
            break;
        }
        // Column `best` of N.
        let col = &mut lvl.wt.as_mut_slice()[best * n..best * n + n];
        col.copy_from_slice(ctx.minv.col(best));
        for l in 0..kp {
            let x = xt[best + l * n];
            strided::axpy(-x, &zt[l * n..l * n + n], col);
        }
        // Its Cholesky column: (N[:, best] − Σ_s L[:, s] L[best, s]) / sqrt(d_best).
        let (done, cur) = lcols.split_at_mut(rank * n);
        let lc = &mut cur[..n];
        lc.copy_from_slice(col);
        for s in 0..rank {
            let ls = &done[s * n..s * n + n];
            strided::axpy(-ls[best], ls, lc);
        }
        let inv = 1.0 / dmax.sqrt();
        for x in lc.iter_mut() {
            *x *= inv;
        }
        for s in 0..rank {
            lc[lvl.perm[s]] = 0.0;
        }
        for (di, li) in diag.iter_mut().zip(lc.iter()) {
            *di -= li * li;
        }
        diag[best] = f64::NEG_INFINITY;
        lvl.perm[rank] = best;
        rank += 1;
    }
    // Λ = N[p, p] = L_p L_pᵀ with L_p = rows p of L (lower triangular by construction).
    let ld = lvl.lam_chol.nrows();
    let lam = lvl.lam_chol.as_mut_slice();
    for b in 0..rank {
        for a in 0..rank {
            lam[a + b * ld] = if a >= b {
                lcols[lvl.perm[a] + b * n]
            } else {
                0.0
            };
        }
    }
    rank
}

/// `A ← (A + Aᵀ)/2` for a square block.
#[inline]
fn symmetrize(mut a: MatMut<'_>) {
    let d = a.nrows();
    for c in 0..d {
        for r in c + 1..d {
            let v = 0.5 * (a.at(r, c) + a.at(c, r));
            *a.at_mut(r, c) = v;
            *a.at_mut(c, r) = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lean tails of rank-one and rank-two levels, the lean velocities and coupling
    /// (per-level mode) and the lean projected forces give the general path's results bit
    /// for bit, for every size they cover, with projected and unit (joint-selection)
    /// rows, with and without `J̇`, and a last level that takes the remaining-space basis.
    #[test]
    fn lean_paths_equal_the_general_path() {
        let mut seed = 0x0123_4567_89ab_cdef_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for (n, scalar_rate) in (3..=8).flat_map(|n| [(n, false), (n, true)]) {
            // Levels: a dense rank-two task, a joint selection of two joints, a dense
            // scalar task (with or without J̇), a selected joint, and a last level with the
            // remaining space.
            let dims = [2, 2, 1, 1, n];
            let r = DMatrix::from_fn(n, n, |_, _| next());
            let m = &r * r.transpose() + DMatrix::identity(n, n) * n as f64;
            let minv = m.clone().try_inverse().unwrap();
            let c = DMatrix::from_fn(n, n, |_, _| next());
            let mdot = &c + c.transpose();
            let qd = DVector::from_fn(n, |_, _| next());
            let mut outputs = Vec::new();
            for lean in [true, false] {
                let mut h = Hierarchy::new(n, &dims[..], DEFAULT_RANK_TOL);
                h.set_coupling_method(CouplingMethod::PerLevel);
                h.lean_tails = lean;
                let mut local = 0x0fed_cba9_8765_4321_u64;
                let mut rnd = || {
                    local ^= local << 13;
                    local ^= local >> 7;
                    local ^= local << 17;
                    (local >> 11) as f64 / (1u64 << 53) as f64 - 0.5
                };
                for (i, lvl) in h.levels.iter_mut().enumerate() {
                    let (rows, cols) = lvl.j.shape();
                    match i {
                        1 => {
                            lvl.j.fill(0.0);
                            lvl.j[(0, 0)] = 1.0;
                            lvl.j[(1, n - 1)] = 1.0;
                            lvl.jdot.fill(0.0);
                        }
                        3 => {
                            lvl.j.fill(0.0);
                            lvl.j[(0, 1)] = 1.0;
                            lvl.jdot.fill(0.0);
                        }
                        _ => {
                            lvl.j = DMatrix::from_fn(rows, cols, |_, _| rnd());
                            lvl.jdot = if i == 2 && !scalar_rate {
                                DMatrix::zeros(rows, cols)
                            } else {
                                DMatrix::from_fn(rows, cols, |_, _| rnd())
                            };
                        }
                    }
                }
                h.compute(&m, &minv, &c, &mdot, &qd).unwrap();
                if n == 8 {
                    // Both tails on projected and unit rows, and on the remaining space.
                    let ranks: Vec<usize> = h.levels().iter().map(|l| l.rank()).collect();
                    assert_eq!(ranks, [2, 2, 1, 1, 2]);
                    assert_eq!(h.levels()[4].basis(), BasisKind::Remaining);
                }
                let mut out: Vec<f64> = h.tau_mu().iter().copied().collect();
                out.extend(h.coriolis_velocity().iter().copied());
                for (i, &d) in dims.iter().enumerate() {
                    for (a, f) in h.force_slot(i).iter_mut().enumerate() {
                        *f = 0.3 * a as f64 - 0.7 + 0.1 * i as f64 * d as f64;
                    }
                }
                h.project_forces(&m).unwrap();
                for i in 0..dims.len() {
                    out.extend_from_slice(h.projected(i));
                }
                for lvl in h.levels() {
                    let k = lvl.rank();
                    out.push(k as f64);
                    out.extend_from_slice(&lvl.zt.as_slice()[..k * n]);
                    out.extend_from_slice(&lvl.xt.as_slice()[..k * n]);
                    out.extend_from_slice(&lvl.zdt.as_slice()[..k * n]);
                    out.extend_from_slice(&lvl.v.as_slice()[..k]);
                    out.extend(lvl.coupling_velocity().iter().copied());
                    out.extend(lvl.qd_share.iter().copied());
                    out.push(lvl.kinetic());
                }
                outputs.push(out);
            }
            assert!(outputs[0].iter().all(|v| v.is_finite()), "n = {n}");
            for (a, b) in outputs[0].iter().zip(&outputs[1]) {
                assert_eq!(a.to_bits(), b.to_bits(), "n = {n}");
            }
        }
    }

    /// The unrolled block-diagonal product and dots (every size they cover) equal the
    /// runtime-size loops, for blocks of zero, one and several columns.
    #[test]
    fn block_diagonal_kernels_at_every_size() {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let offsets = [(0, 2), (2, 1), (3, 0), (3, 3), (6, 1)];
        let (kk, nl) = (7, offsets.len());
        for n in 1..=10 {
            let a: Vec<f64> = (0..n * kk).map(|_| next()).collect();
            let v: Vec<f64> = (0..kk).map(|_| next()).collect();
            let t: Vec<f64> = (0..n * nl).map(|_| next()).collect();
            let (mut out, mut out_ref) = (vec![1.0; n * nl], vec![2.0; n * nl]);
            block_diagonal_product(n, &a, &offsets, &v, &mut out);
            block_diagonal_product_loops(n, &a, &offsets, &v, &mut out_ref);
            assert_eq!(out, out_ref, "product, n = {n}");
            let (mut r, mut r_ref) = (vec![1.0; kk], vec![2.0; kk]);
            block_diagonal_dots(n, &a, &offsets, &t, &mut r);
            block_diagonal_dots_loops(n, &a, &offsets, &t, &mut r_ref);
            assert_eq!(r, r_ref, "dots, n = {n}");
            for (i, &(off, k)) in offsets.iter().enumerate() {
                for c in off..off + k {
                    let d: f64 = (0..n).map(|l| a[c * n + l] * t[i * n + l]).sum();
                    assert!((r[c] - d).abs() <= 1e-15, "dots, n = {n}, column {c}");
                }
                for row in 0..n {
                    let p: f64 = (off..off + k).map(|c| v[c] * a[c * n + row]).sum();
                    assert!((out[i * n + row] - p).abs() <= 1e-15, "product, n = {n}");
                }
            }
        }
    }

    /// The unrolled projector update (every size it covers) and the runtime-size loop
    /// compute `N −= z xᵀ`, `Ṅ −= b xᵀ + x bᵀ` with `b = y − h x`.
    #[test]
    fn projector_update_at_every_size() {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in 1..=10 {
            let vecs: Vec<Vec<f64>> = (0..3).map(|_| (0..n).map(|_| next()).collect()).collect();
            let (z, x, y) = (&vecs[0], &vecs[1], &vecs[2]);
            let start: Vec<f64> = (0..n * n).map(|_| next()).collect();
            let (mut nm, mut ndm) = (start.clone(), start.clone());
            let h = 0.3;
            remove_rank_one(&mut nm, &mut ndm, z, x, y, h);
            for c in 0..n {
                for r in 0..n {
                    let i = r + c * n;
                    let (br, bc) = (y[r] - h * x[r], y[c] - h * x[c]);
                    assert_eq!(nm[i], start[i] - x[c] * z[r], "n = {n}, N({r}, {c})");
                    assert_eq!(ndm[i], start[i] - (x[c] * br + bc * x[r]), "n = {n}");
                }
            }
        }
    }
}
