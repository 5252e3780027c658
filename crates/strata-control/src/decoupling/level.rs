//! One level's decoupling quantities.

use super::BasisKind;

use nalgebra::{DMatrix, DVector};
use strata_linalg::strided::MatRef;

/// Per-level decoupling quantities (capacity `cap = max(m_i, n)` rows).
#[derive(Clone, Debug)]
pub struct LevelDecoupling {
    /// Task dimension `m_i` (rows of `J_i`); 0 for the residual level.
    pub(crate) m: usize,
    /// `J_i` and `J̇_i` (`m × n`), written by the controller before [`Hierarchy::compute`].
    pub(crate) j: DMatrix<f64>,
    pub(crate) jdot: DMatrix<f64>,
    /// `J_iᵀ`, `J̇_iᵀ` and `M⁻¹ J_iᵀ` (`n × m`).
    pub(crate) jt: DMatrix<f64>,
    pub(crate) jdt: DMatrix<f64>,
    pub(crate) at: DMatrix<f64>,
    /// Column of the single unit entry of every row, when `J` is a joint selection
    /// (then `M⁻¹ Jᵀ` and `J M⁻¹ Jᵀ` are gathers from `M⁻¹`).
    pub(crate) selection: Vec<usize>,
    pub(crate) is_selection: bool,
    /// `J̇ = 0` this step (constant Jacobians, e.g. joint tasks): the `J̇` products are skipped.
    pub(crate) jdot_zero: bool,
    /// `J` and `J̇` of the previous step and whether `jt`, `jdt`, the selection and
    /// `jdot_zero` were derived from them: constant Jacobians (joint tasks) are then
    /// not transposed and classified again.
    pub(crate) j_prev: DMatrix<f64>,
    pub(crate) jdot_prev: DMatrix<f64>,
    pub(crate) derived_valid: bool,
    /// `J`, `J̇` are the unchanged constant Jacobians of the previous step (set by the
    /// controller), so they need not even be compared.
    pub(crate) jacobian_held: bool,
    /// `J̇` was written this step. The controller skips it on a level that took the
    /// remaining-space basis last step (which never reads `J̇`); if the level needs a
    /// projected basis after all, [`Hierarchy::compute_levels`] reports it.
    pub(crate) rate_valid: bool,
    /// For unit kept rows (joint selections and remaining-space bases): the column of
    /// each kept row's unit entry, so products with `J_pᵀ` are gathers.
    pub(crate) unit_cols: Vec<usize>,
    /// `W_iᵀ = N_i J_iᵀ` (projected) or `N_i` (remaining), `n × cap`.
    pub(crate) wt: DMatrix<f64>,
    pub(crate) g: DMatrix<f64>,
    pub(crate) perm: Vec<usize>,
    /// Rank kept on this level (hierarchy-consistent dimension).
    pub(crate) rank: usize,
    pub(crate) basis: BasisKind,
    /// Kept rows `J_pᵀ`, `J̇_pᵀ` (first `rank` columns).
    pub(crate) jpt: DMatrix<f64>,
    pub(crate) jpdt: DMatrix<f64>,
    /// `Z_iᵀ`, `Ż_iᵀ`, `X_iᵀ = Z_iᵀ Λ_i⁻¹` (first `rank` columns).
    pub(crate) zt: DMatrix<f64>,
    pub(crate) zdt: DMatrix<f64>,
    pub(crate) xt: DMatrix<f64>,
    /// `Uᵀ` column block `X_{<i} J_pᵀ` (`K_{<i} × rank`) of the block-LDL factor
    /// `J_p M⁻¹ J_pᵀ = U Λ Uᵀ` of all kept rows (see the module doc), and `Ĵ_dᵀ`, the
    /// level's rows of `U⁻¹ J̇_p` transposed (`n × rank`; valid if `jd_nonzero`).
    pub(crate) uq: DMatrix<f64>,
    pub(crate) jdhat: DMatrix<f64>,
    pub(crate) jd_nonzero: bool,
    /// `J̇_p = 0` (not stored) this step.
    pub(crate) jpd_zero: bool,
    /// `u_i = Ż_iᵀ v_i` of the last step.
    pub(crate) u: DVector<f64>,
    /// Cholesky factor of `Λ_i` and `Λ̇_i` (leading `rank × rank`).
    pub(crate) lam_chol: DMatrix<f64>,
    pub(crate) lamdot: DMatrix<f64>,
    pub(crate) tmp: DMatrix<f64>,
    /// Whether the controller wants `Φ_i = J_i M⁻¹ J_iᵀ` (for a damping design).
    pub(crate) want_phi: bool,
    pub(crate) phi: DMatrix<f64>,
    /// `v_i = Λ_i⁻¹ Z_i M q̇`.
    pub(crate) v: DVector<f64>,
    /// Joint-velocity share `Z_iᵀ v_i`.
    pub(crate) qd_share: DVector<f64>,
    /// Kinetic energy `½ v_iᵀ Λ_i v_i`.
    pub(crate) kinetic: f64,
}

impl LevelDecoupling {
    pub(crate) fn new(m: usize, n: usize) -> Self {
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

    pub(crate) fn zt_ref(&self) -> MatRef<'_> {
        MatRef::from(&self.zt).left(self.rank)
    }

    pub(crate) fn xt_ref(&self) -> MatRef<'_> {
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
