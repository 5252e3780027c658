//! Symmetric eigenproblems by cyclic Jacobi rotations, the generalized problem
//! `K φ = ω² Λ φ`, and modal ("double diagonalization") damping design.
//!
//! Everything runs in caller-provided storage; the workspaces are created once
//! ([`EigenWorkspace::new`], [`GeneralizedEigenWorkspace::new`]) for a maximum dimension and
//! then serve any problem up to that size without allocating.

use nalgebra::storage::{RawStorage, RawStorageMut};
use nalgebra::{DMatrix, DVector, Dim, Matrix, U1};

use crate::cholesky::{cholesky_in_place, solve_lower_in_place, solve_lower_transpose_in_place};
use crate::error::{LinalgError, Result};
use crate::util::{all_finite, ensure, ensure_capacity, pow2_scale, swap_cols, zero};

/// Maximum number of Jacobi sweeps (one sweep rotates every off-diagonal pair once).
/// Cyclic Jacobi converges quadratically; 6–10 sweeps are typical for `n ≤ 40`.
pub const JACOBI_MAX_SWEEPS: usize = 30;

/// Convergence test of the Jacobi iteration: stop when
/// `off(A) ≤ JACOBI_TOL · ‖A‖_F`, with `off(A)` the Frobenius norm of the off-diagonal part.
pub const JACOBI_TOL: f64 = f64::EPSILON;

/// Loose acceptance tolerance used only when [`JACOBI_MAX_SWEEPS`] is exhausted: the result
/// is still returned if `off(A) ≤ JACOBI_LOOSE_TOL · ‖A‖_F`, otherwise the call fails with
/// [`LinalgError::NoConvergence`]. (Not observed in practice.)
pub const JACOBI_LOOSE_TOL: f64 = 1e-9;

/// Relative tolerance for "positive semidefinite" in [`damping_from_ratio`]: a generalized
/// eigenvalue `ω²_j < −PSD_REL_TOL · max_i |ω²_i|` is an error; smaller negative values
/// are rounding noise and are clamped to zero. (`≈ 1.5e-8`, i.e. `sqrt(f64::EPSILON)`.)
pub const PSD_REL_TOL: f64 = 1.490_116_119_384_765_6e-8;

/// Scratch storage for [`symmetric_eigen`] and [`symmetric_eigen_warm`]: three contiguous
/// `n × n` buffers.
#[derive(Debug, Clone)]
pub struct EigenWorkspace {
    max_n: usize,
    a: Vec<f64>,
    v: Vec<f64>,
    t: Vec<f64>,
}

impl EigenWorkspace {
    /// Workspace for symmetric eigenproblems of dimension up to `max_n` (allocates here,
    /// never afterwards).
    pub fn new(max_n: usize) -> Self {
        Self {
            max_n,
            a: vec![0.0; max_n * max_n],
            v: vec![0.0; max_n * max_n],
            t: vec![0.0; max_n * max_n],
        }
    }

    /// Largest dimension this workspace serves.
    pub fn max_dim(&self) -> usize {
        self.max_n
    }
}

/// Eigen-decomposition `A = V diag(λ) Vᵀ` of a symmetric matrix (`a` is not modified).
///
/// The symmetric part `(A + Aᵀ)/2` is used. On success `eigenvalues` (length `n`) holds
/// the eigenvalues in **descending** order and the columns of `eigenvectors` (`n × n`) the
/// corresponding orthonormal eigenvectors.
///
/// Method: cyclic Jacobi, at most [`JACOBI_MAX_SWEEPS`] sweeps of `n(n−1)/2` rotations
/// (each `O(n)`), converged when `off(A) ≤ f64::EPSILON · ‖A‖_F`; if the cap is reached,
/// the result is accepted when `off(A) ≤ JACOBI_LOOSE_TOL · ‖A‖_F`, otherwise
/// `NoConvergence`. Typical accuracy: `‖A V − V Λ‖ ≈ 1e-15 ‖A‖`.
///
/// Errors: `DimensionMismatch`, `WorkspaceTooSmall`, `NonFinite` (input or overflow),
/// `NoConvergence`. On error `eigenvalues` and `eigenvectors` are zero-filled.
///
/// ```
/// use nalgebra::{DMatrix, DVector};
/// use strata_linalg::eigen::{symmetric_eigen, EigenWorkspace};
/// let a = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]);
/// let mut ws = EigenWorkspace::new(4);
/// let mut w = DVector::zeros(2);
/// let mut v = DMatrix::zeros(2, 2);
/// symmetric_eigen(&a, &mut w, &mut v, &mut ws).unwrap();
/// assert!((w[0] - 3.0).abs() < 1e-14 && (w[1] - 1.0).abs() < 1e-14);
/// assert!((&a * &v - &v * DMatrix::from_diagonal(&w)).norm() < 1e-14);
/// ```
pub fn symmetric_eigen<R1, C1, S1, R2, S2, R3, C3, S3>(
    a: &Matrix<f64, R1, C1, S1>,
    eigenvalues: &mut Matrix<f64, R2, U1, S2>,
    eigenvectors: &mut Matrix<f64, R3, C3, S3>,
    ws: &mut EigenWorkspace,
) -> Result<()>
where
    R1: Dim,
    C1: Dim,
    S1: RawStorage<f64, R1, C1>,
    R2: Dim,
    S2: RawStorageMut<f64, R2, U1>,
    R3: Dim,
    C3: Dim,
    S3: RawStorageMut<f64, R3, C3>,
{
    eigen_common(a, eigenvalues, eigenvectors, ws, false).map(|_| ())
}

/// Warm-started [`symmetric_eigen`]: on entry `eigenvectors` holds a guess `V₀` (typically
/// the eigenvectors of the previous control cycle, for a slowly varying matrix); Jacobi
/// then runs on `V₀ᵀ A V₀`, which is nearly diagonal, and typically needs 2–3 sweeps
/// instead of 7–10. Returns `true` if the guess was used.
///
/// The guess is used only if it is finite and orthonormal to
/// `max |V₀ᵀ V₀ − I| ≤` [`WARM_START_ORTHO_TOL`]; otherwise (e.g. zeros on the first call)
/// the call falls back to a cold start and returns `false`. Either way the result has the
/// same contract and accuracy as [`symmetric_eigen`] (eigenvectors may differ by signs or,
/// for repeated eigenvalues, by a rotation inside the eigenspace). Worst-case cost: cold
/// start plus `≈ 5 n³` flops for the check and the transformation.
///
/// ```
/// use nalgebra::{DMatrix, DVector};
/// use strata_linalg::eigen::{symmetric_eigen_warm, EigenWorkspace};
/// let mut ws = EigenWorkspace::new(3);
/// let (mut w, mut v) = (DVector::zeros(3), DMatrix::zeros(3, 3));
/// let a0 = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.0, 1.0, 3.0, 0.5, 0.0, 0.5, 1.0]);
/// assert!(!symmetric_eigen_warm(&a0, &mut w, &mut v, &mut ws).unwrap()); // cold: v was 0
/// let a1 = &a0 + DMatrix::from_element(3, 3, 1e-3);
/// assert!(symmetric_eigen_warm(&a1, &mut w, &mut v, &mut ws).unwrap()); // warm
/// assert!((&a1 * &v - &v * DMatrix::from_diagonal(&w)).norm() < 1e-13);
/// ```
pub fn symmetric_eigen_warm<R1, C1, S1, R2, S2, R3, C3, S3>(
    a: &Matrix<f64, R1, C1, S1>,
    eigenvalues: &mut Matrix<f64, R2, U1, S2>,
    eigenvectors: &mut Matrix<f64, R3, C3, S3>,
    ws: &mut EigenWorkspace,
) -> Result<bool>
where
    R1: Dim,
    C1: Dim,
    S1: RawStorage<f64, R1, C1>,
    R2: Dim,
    S2: RawStorageMut<f64, R2, U1>,
    R3: Dim,
    C3: Dim,
    S3: RawStorageMut<f64, R3, C3>,
{
    eigen_common(a, eigenvalues, eigenvectors, ws, true)
}

/// Orthonormality required of a warm-start guess in [`symmetric_eigen_warm`]:
/// `max_ij |(V₀ᵀ V₀ − I)_ij| ≤ WARM_START_ORTHO_TOL`.
pub const WARM_START_ORTHO_TOL: f64 = 1e-10;

fn eigen_common<R1, C1, S1, R2, S2, R3, C3, S3>(
    a: &Matrix<f64, R1, C1, S1>,
    eigenvalues: &mut Matrix<f64, R2, U1, S2>,
    eigenvectors: &mut Matrix<f64, R3, C3, S3>,
    ws: &mut EigenWorkspace,
    warm: bool,
) -> Result<bool>
where
    R1: Dim,
    C1: Dim,
    S1: RawStorage<f64, R1, C1>,
    R2: Dim,
    S2: RawStorageMut<f64, R2, U1>,
    R3: Dim,
    C3: Dim,
    S3: RawStorageMut<f64, R3, C3>,
{
    let r = (|| {
        let n = a.nrows();
        ensure(a.ncols() == n, "symmetric_eigen: matrix must be square")?;
        ensure(
            eigenvalues.nrows() == n,
            "symmetric_eigen: eigenvalues must have length n",
        )?;
        ensure(
            eigenvectors.nrows() == n && eigenvectors.ncols() == n,
            "symmetric_eigen: eigenvectors must be n x n",
        )?;
        ensure_capacity(n, ws.max_dim())?;
        if !all_finite(a) {
            return Err(LinalgError::NonFinite);
        }
        let w = &mut ws.a[..n * n];
        let v = &mut ws.v[..n * n];
        for j in 0..n {
            for i in 0..n {
                w[i + j * n] = 0.5 * a[(i, j)] + 0.5 * a[(j, i)];
            }
        }
        let used_guess = warm && load_guess(eigenvectors, v, n);
        if used_guess {
            // w ← V₀ᵀ (A V₀), using t for A V₀; then exact symmetrisation.
            let t = &mut ws.t[..n * n];
            for j in 0..n {
                let vj = &v[j * n..j * n + n];
                for i in 0..n {
                    // (A V₀)_ij = Σ_k A_ik V₀_kj = Σ_k A_ki V₀_kj (A symmetric): contiguous.
                    t[i + j * n] = dot(&w[i * n..i * n + n], vj);
                }
            }
            for j in 0..n {
                for i in 0..=j {
                    let x = dot(&v[i * n..i * n + n], &t[j * n..j * n + n]);
                    let y = dot(&v[j * n..j * n + n], &t[i * n..i * n + n]);
                    let m = 0.5 * x + 0.5 * y;
                    w[i + j * n] = m;
                    w[j + i * n] = m;
                }
            }
        }
        if !w.iter().all(|x| x.is_finite()) {
            return Err(LinalgError::NonFinite);
        }
        jacobi_eigen(w, v, &mut ws.t, n, !used_guess)?;
        for i in 0..n {
            eigenvalues[i] = w[i + i * n];
            for j in 0..n {
                eigenvectors[(j, i)] = v[j + i * n];
            }
        }
        // Selection sort, descending (at most n − 1 column swaps).
        for i in 0..n {
            let mut k = i;
            for j in (i + 1)..n {
                if eigenvalues[j] > eigenvalues[k] {
                    k = j;
                }
            }
            if k != i {
                eigenvalues.swap_rows(i, k);
                swap_cols(eigenvectors, i, k);
            }
        }
        if !all_finite(eigenvalues) || !all_finite(eigenvectors) {
            return Err(LinalgError::NonFinite);
        }
        Ok(used_guess)
    })();
    if r.is_err() {
        zero(eigenvalues);
        zero(eigenvectors);
    }
    r
}

/// Jacobi rotation parameter `t = tan θ` for the equation `t² + 2 ζ t − 1 = 0` (smaller
/// root), robust for huge `|ζ|`.
#[inline]
pub(crate) fn rotation_tangent(zeta: f64) -> f64 {
    let az = zeta.abs();
    let t = if az > 1e150 {
        0.5 / az
    } else {
        1.0 / (az + (1.0 + az * az).sqrt())
    };
    if zeta < 0.0 {
        -t
    } else {
        t
    }
}

#[inline]
fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// Copy a warm-start guess into `v` (contiguous) if it is finite and orthonormal.
fn load_guess<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    g: &Matrix<f64, R, C, S>,
    v: &mut [f64],
    n: usize,
) -> bool {
    for j in 0..n {
        for i in 0..n {
            let x = g[(i, j)];
            if !x.is_finite() {
                return false;
            }
            v[i + j * n] = x;
        }
    }
    for j in 0..n {
        for i in 0..=j {
            let d =
                dot(&v[i * n..i * n + n], &v[j * n..j * n + n]) - if i == j { 1.0 } else { 0.0 };
            if d.abs() > WARM_START_ORTHO_TOL {
                return false;
            }
        }
    }
    true
}

/// Two distinct columns `p < q` of a column-major `n`-row matrix stored in `a`.
#[inline]
pub(crate) fn two_columns(a: &mut [f64], n: usize, p: usize, q: usize) -> (&mut [f64], &mut [f64]) {
    debug_assert!(p < q);
    let (left, right) = a.split_at_mut(q * n);
    (&mut left[p * n..p * n + n], &mut right[..n])
}

/// The Jacobi plane rotation of one pair, `(a, b) ↦ (a − s (b + τ a), b + s (a − τ b))`
/// with `s = sin θ` and `τ = s / (1 + cos θ)`: the rotation by θ written so that it adds
/// small corrections to `a` and `b` (fewer rounding errors than `(c a − s b, s a + c b)`).
#[inline(always)]
fn rotated(a: f64, b: f64, s: f64, tau: f64) -> (f64, f64) {
    (a - s * (b + tau * a), b + s * (a - tau * b))
}

/// Applies the plane rotation [`rotated`] to the pairs of `x` and `y`.
#[inline]
fn rotate(x: &mut [f64], y: &mut [f64], s: f64, tau: f64) {
    for (xi, yi) in x.iter_mut().zip(y.iter_mut()) {
        (*xi, *yi) = rotated(*xi, *yi, s, tau);
    }
}

/// Cyclic Jacobi on a symmetric, column-major, contiguous `n × n` matrix `a` (full storage,
/// must be exactly symmetric and finite). On success the eigenvalues (unsorted) are the
/// diagonal of `a` and the columns of `v` (`n × n`) the eigenvectors: rotations are
/// accumulated onto `v` as given if `!reset_v`, onto the identity otherwise. `scratch`
/// holds at least `2n` entries when `n ≥ 2`.
fn jacobi_eigen(
    a: &mut [f64],
    v: &mut [f64],
    scratch: &mut [f64],
    n: usize,
    reset_v: bool,
) -> Result<()> {
    let mut m = 0.0_f64;
    for x in a.iter() {
        m = m.max(x.abs());
    }
    let sc = pow2_scale(m, false);
    if sc != 1.0 {
        for x in a.iter_mut() {
            *x *= sc;
        }
    }
    if reset_v {
        v.fill(0.0);
        for i in 0..n {
            v[i + i * n] = 1.0;
        }
    }
    let fro = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let (sweeps, off) = jacobi_sweeps(a, v, scratch, n, JACOBI_TOL * fro, JACOBI_MAX_SWEEPS);
    if off > JACOBI_TOL * fro && off > JACOBI_LOOSE_TOL * fro {
        return Err(LinalgError::NoConvergence { sweeps });
    }
    if sc != 1.0 {
        let inv = 1.0 / sc;
        for i in 0..n {
            a[i + i * n] *= inv;
        }
    }
    Ok(())
}

/// Cyclic Jacobi sweeps on the symmetric, column-major, contiguous `n × n` matrix `a`
/// until its off-diagonal Frobenius norm is `≤ tol` or `limit` sweeps are done,
/// accumulating the rotations onto `v`. `scratch` holds at least `2n` entries when
/// `n ≥ 2`. Returns the sweeps done and the final off-diagonal norm (the caller decides
/// whether that is converged). Shared by [`symmetric_eigen`] and the real-time
/// [`modal`](crate::modal) design.
pub(crate) fn jacobi_sweeps(
    a: &mut [f64],
    v: &mut [f64],
    scratch: &mut [f64],
    n: usize,
    tol: f64,
    limit: usize,
) -> (usize, f64) {
    let off_norm = |a: &[f64]| {
        let mut off = 0.0;
        for q in 0..n {
            for x in &a[q * n..q * n + q] {
                off += 2.0 * x * x;
            }
        }
        off.sqrt()
    };
    let mut off = off_norm(a);
    let mut sweeps = 0;
    while off > tol && sweeps < limit {
        sweeps += 1;
        for p in 0..n {
            for q in (p + 1)..n {
                let apq = a[p + q * n];
                if apq == 0.0 {
                    continue;
                }
                let (app, aqq) = (a[p + p * n], a[q + q * n]);
                // Negligible against both diagonal entries: set to zero (no rotation).
                let g = 100.0 * apq.abs();
                if sweeps > 4 && app.abs() + g == app.abs() && aqq.abs() + g == aqq.abs() {
                    a[p + q * n] = 0.0;
                    a[q + p * n] = 0.0;
                    continue;
                }
                let t = rotation_tangent((aqq - app) / (2.0 * apq));
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = t * c;
                let tau = s / (1.0 + c);
                // A ← A J on columns p, q (contiguous), the results also kept in sp, sq ...
                let (sp, sq) = scratch[..2 * n].split_at_mut(n);
                {
                    let (cp, cq) = two_columns(a, n, p, q);
                    rotate_into(cp, cq, s, tau, sp, sq);
                }
                sp[p] = app - t * apq;
                sq[q] = aqq + t * apq;
                sp[q] = 0.0;
                sq[p] = 0.0;
                // ... and A ← Jᵀ A: by symmetry rows p, q become the new columns p, q.
                for (col, (&xp, &xq)) in a.chunks_exact_mut(n).zip(sp.iter().zip(sq.iter())) {
                    col[p] = xp;
                    col[q] = xq;
                }
                a[p + p * n] = sp[p];
                a[q + q * n] = sq[q];
                let (vp, vq) = two_columns(v, n, p, q);
                rotate(vp, vq, s, tau);
            }
        }
        off = off_norm(a);
    }
    (sweeps, off)
}

/// The plane rotation [`rotated`] on columns `x`, `y`, also writing the results to
/// `sx`, `sy` (all of one length).
#[inline]
fn rotate_into(x: &mut [f64], y: &mut [f64], s: f64, tau: f64, sx: &mut [f64], sy: &mut [f64]) {
    for (((xi, yi), ox), oy) in x.iter_mut().zip(y.iter_mut()).zip(sx).zip(sy) {
        let (na, nb) = rotated(*xi, *yi, s, tau);
        *xi = na;
        *yi = nb;
        *ox = na;
        *oy = nb;
    }
}

/// Scratch storage for [`generalized_symmetric_eigen`] and [`damping_from_ratio`].
#[derive(Debug, Clone)]
pub struct GeneralizedEigenWorkspace {
    l: DMatrix<f64>,
    c: DMatrix<f64>,
    y: DMatrix<f64>,
    w: DVector<f64>,
    eig: EigenWorkspace,
    warm_start: bool,
    prev_n: Option<usize>,
}

impl GeneralizedEigenWorkspace {
    /// Workspace for generalized problems of dimension up to `max_n` (allocates here only).
    pub fn new(max_n: usize) -> Self {
        Self {
            l: DMatrix::zeros(max_n, max_n),
            c: DMatrix::zeros(max_n, max_n),
            y: DMatrix::zeros(max_n, max_n),
            w: DVector::zeros(max_n),
            eig: EigenWorkspace::new(max_n),
            warm_start: false,
            prev_n: None,
        }
    }

    /// Enable or disable warm starts (default: off). When on, each call whose dimension
    /// equals that of the previous successful call starts the Jacobi iteration from the
    /// previous eigenvectors (see [`symmetric_eigen_warm`]) — 2–3× faster when `K` and `Λ`
    /// change slowly from one control cycle to the next. Results then depend on the call
    /// history at the level of rounding errors (same contract and accuracy).
    pub fn with_warm_start(mut self, on: bool) -> Self {
        self.warm_start = on;
        self.prev_n = None;
        self
    }

    /// Largest dimension this workspace serves.
    pub fn max_dim(&self) -> usize {
        self.l.nrows()
    }

    /// Core step: `L = chol(Λ)` into `self.l`, `C = L⁻¹ K L⁻ᵀ`, eigen of `C` into
    /// (`self.w`, `self.y`). Returns `n`.
    fn factor<R1, C1, S1, R2, C2, S2>(
        &mut self,
        k: &Matrix<f64, R1, C1, S1>,
        lambda: &Matrix<f64, R2, C2, S2>,
    ) -> Result<usize>
    where
        R1: Dim,
        C1: Dim,
        S1: RawStorage<f64, R1, C1>,
        R2: Dim,
        C2: Dim,
        S2: RawStorage<f64, R2, C2>,
    {
        let n = k.nrows();
        ensure(k.ncols() == n, "generalized eigen: K must be square")?;
        ensure(
            lambda.nrows() == n && lambda.ncols() == n,
            "generalized eigen: Lambda must have the shape of K",
        )?;
        ensure_capacity(n, self.max_dim())?;
        if !all_finite(k) || !all_finite(lambda) {
            return Err(LinalgError::NonFinite);
        }
        let mut l = self.l.view_mut((0, 0), (n, n));
        for j in 0..n {
            for i in 0..n {
                // Symmetric part of Λ in the lower triangle.
                l[(i, j)] = 0.5 * lambda[(i, j)] + 0.5 * lambda[(j, i)];
            }
        }
        cholesky_in_place(&mut l)?;
        let mut c = self.c.view_mut((0, 0), (n, n));
        for j in 0..n {
            for i in 0..n {
                c[(i, j)] = 0.5 * k[(i, j)] + 0.5 * k[(j, i)];
            }
        }
        // X = L⁻¹ K; then C = L⁻¹ Xᵀ = L⁻¹ K L⁻ᵀ (K symmetric).
        solve_lower_in_place(&l, &mut c)?;
        c.transpose_mut();
        solve_lower_in_place(&l, &mut c)?;
        let mut w = self.w.rows_mut(0, n);
        let mut y = self.y.view_mut((0, 0), (n, n));
        let warm = self.warm_start && self.prev_n == Some(n);
        self.prev_n = None;
        if warm {
            symmetric_eigen_warm(&c, &mut w, &mut y, &mut self.eig)?;
        } else {
            symmetric_eigen(&c, &mut w, &mut y, &mut self.eig)?;
        }
        self.prev_n = Some(n);
        Ok(n)
    }
}

/// Generalized symmetric-definite eigenproblem `K φ = ω² Λ φ`.
///
/// `k` symmetric (typically `⪰ 0`), `lambda` symmetric positive definite, both `n × n`
/// (symmetric parts are used). On success `omega_sq` holds `ω²_j` in descending order and
/// the columns of `phi` the eigenvectors, normalised so that `Φᵀ Λ Φ = I` and
/// `Φᵀ K Φ = diag(ω²)`.
///
/// Method: `Λ = L Lᵀ` ([`cholesky_in_place`]), symmetric eigen of `C = L⁻¹ K L⁻ᵀ = Y diag(ω²) Yᵀ`
/// ([`symmetric_eigen`]), `Φ = L⁻ᵀ Y`. For `K ⪰ 0`, rounding may leave eigenvalues of
/// order `−1e-16 · ω²_max`; they are returned as computed.
///
/// Errors: `DimensionMismatch`, `WorkspaceTooSmall`, `NonFinite`,
/// `NotPositiveDefinite { pivot }` (Λ), `NoConvergence`. On error outputs are zero-filled.
///
/// ```
/// use nalgebra::{DMatrix, DVector};
/// use strata_linalg::eigen::{generalized_symmetric_eigen, GeneralizedEigenWorkspace};
/// let k = DMatrix::from_row_slice(2, 2, &[4.0, 0.0, 0.0, 1.0]);
/// let lambda = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 4.0]);
/// let mut ws = GeneralizedEigenWorkspace::new(2);
/// let (mut w2, mut phi) = (DVector::zeros(2), DMatrix::zeros(2, 2));
/// generalized_symmetric_eigen(&k, &lambda, &mut w2, &mut phi, &mut ws).unwrap();
/// assert!((w2[0] - 4.0).abs() < 1e-14 && (w2[1] - 0.25).abs() < 1e-14);
/// let i = phi.transpose() * &lambda * &phi;
/// assert!((i - DMatrix::<f64>::identity(2, 2)).norm() < 1e-14);
/// ```
pub fn generalized_symmetric_eigen<R1, C1, S1, R2, C2, S2, R3, S3, R4, C4, S4>(
    k: &Matrix<f64, R1, C1, S1>,
    lambda: &Matrix<f64, R2, C2, S2>,
    omega_sq: &mut Matrix<f64, R3, U1, S3>,
    phi: &mut Matrix<f64, R4, C4, S4>,
    ws: &mut GeneralizedEigenWorkspace,
) -> Result<()>
where
    R1: Dim,
    C1: Dim,
    S1: RawStorage<f64, R1, C1>,
    R2: Dim,
    C2: Dim,
    S2: RawStorage<f64, R2, C2>,
    R3: Dim,
    S3: RawStorageMut<f64, R3, U1>,
    R4: Dim,
    C4: Dim,
    S4: RawStorageMut<f64, R4, C4>,
{
    let r = (|| {
        let n = k.nrows();
        ensure(
            omega_sq.nrows() == n,
            "generalized eigen: omega_sq must have length n",
        )?;
        ensure(
            phi.nrows() == n && phi.ncols() == n,
            "generalized eigen: phi must be n x n",
        )?;
        let n = ws.factor(k, lambda)?;
        for i in 0..n {
            omega_sq[i] = ws.w[i];
        }
        let y = ws.y.view((0, 0), (n, n));
        for j in 0..n {
            for i in 0..n {
                phi[(i, j)] = y[(i, j)];
            }
        }
        let l = ws.l.view((0, 0), (n, n));
        solve_lower_transpose_in_place(&l, phi)
    })();
    if r.is_err() {
        zero(omega_sq);
        zero(phi);
    }
    r
}

/// Modal damping design ("double diagonalization"): the damping matrix with damping ratio
/// `zeta` in every modal direction of the stiffness `k` and the inertia `lambda`,
///
/// `D = Φ⁻ᵀ diag(2 ζ ω_j) Φ⁻¹ = Λ Φ diag(2 ζ ω_j) Φᵀ Λ`, with `(ω²_j, Φ)` from
/// [`generalized_symmetric_eigen`].
///
/// In one dimension this is `D = 2 ζ sqrt(k λ)`. `k` must be positive **semi**definite:
/// directions with `ω = 0` (zero stiffness) get **zero damping** — use
/// [`damping_from_ratio_floored`] to give them a floor. Generalized eigenvalues
/// `ω² ≥ −PSD_REL_TOL · max |ω²|` are clamped to 0; more negative ones fail with
/// `NotPositiveSemidefinite { index }` (indefinite stiffness). `d_out` (`n × n`) is exactly
/// symmetric and `⪰ 0`.
///
/// Computed as `D = B diag(2 ζ ω) Bᵀ` with `B = L Y` (`Λ = L Lᵀ`, `Y` the eigenvectors of
/// `L⁻¹ K L⁻ᵀ`), i.e. without inverting `Φ`.
///
/// Errors: as [`generalized_symmetric_eigen`], plus `InvalidArgument` for a negative or
/// non-finite `zeta`. On error `d_out` is zero-filled.
///
/// ```
/// use nalgebra::DMatrix;
/// use strata_linalg::eigen::{damping_from_ratio, GeneralizedEigenWorkspace};
/// let k = DMatrix::from_element(1, 1, 400.0);
/// let lambda = DMatrix::from_element(1, 1, 2.5);
/// let mut ws = GeneralizedEigenWorkspace::new(6);
/// let mut d = DMatrix::zeros(1, 1);
/// damping_from_ratio(&k, &lambda, 0.7, &mut d, &mut ws).unwrap();
/// assert!((d[(0, 0)] - 2.0 * 0.7 * (400.0f64 * 2.5).sqrt()).abs() < 1e-12);
/// ```
pub fn damping_from_ratio<R1, C1, S1, R2, C2, S2, R3, C3, S3>(
    k: &Matrix<f64, R1, C1, S1>,
    lambda: &Matrix<f64, R2, C2, S2>,
    zeta: f64,
    d_out: &mut Matrix<f64, R3, C3, S3>,
    ws: &mut GeneralizedEigenWorkspace,
) -> Result<()>
where
    R1: Dim,
    C1: Dim,
    S1: RawStorage<f64, R1, C1>,
    R2: Dim,
    C2: Dim,
    S2: RawStorage<f64, R2, C2>,
    R3: Dim,
    C3: Dim,
    S3: RawStorageMut<f64, R3, C3>,
{
    damping_from_ratio_floored(k, lambda, zeta, 0.0, d_out, ws)
}

/// [`damping_from_ratio`] with a floor on the modal frequency: every mode is damped as if
/// its frequency were `max(ω_j, omega_min)`, so zero-stiffness directions get damping
/// `2 ζ omega_min` in modal coordinates (i.e. `D = Λ Φ diag(2 ζ max(ω, ω_min)) Φᵀ Λ`).
/// `omega_min = 0` gives [`damping_from_ratio`]. Errors additionally with
/// `InvalidArgument` for a negative or non-finite `omega_min`.
pub fn damping_from_ratio_floored<R1, C1, S1, R2, C2, S2, R3, C3, S3>(
    k: &Matrix<f64, R1, C1, S1>,
    lambda: &Matrix<f64, R2, C2, S2>,
    zeta: f64,
    omega_min: f64,
    d_out: &mut Matrix<f64, R3, C3, S3>,
    ws: &mut GeneralizedEigenWorkspace,
) -> Result<()>
where
    R1: Dim,
    C1: Dim,
    S1: RawStorage<f64, R1, C1>,
    R2: Dim,
    C2: Dim,
    S2: RawStorage<f64, R2, C2>,
    R3: Dim,
    C3: Dim,
    S3: RawStorageMut<f64, R3, C3>,
{
    let r = (|| {
        if !(zeta.is_finite() && zeta >= 0.0) {
            return Err(LinalgError::InvalidArgument {
                what: "damping: zeta must be finite and >= 0",
            });
        }
        if !(omega_min.is_finite() && omega_min >= 0.0) {
            return Err(LinalgError::InvalidArgument {
                what: "damping: omega_min must be finite and >= 0",
            });
        }
        let n = k.nrows();
        ensure(
            d_out.nrows() == n && d_out.ncols() == n,
            "damping: d_out must be n x n",
        )?;
        let n = ws.factor(k, lambda)?;
        let mut rho = 0.0_f64;
        for j in 0..n {
            rho = rho.max(ws.w[j].abs());
        }
        for j in 0..n {
            let w2 = ws.w[j];
            if w2 < -PSD_REL_TOL * rho {
                return Err(LinalgError::NotPositiveSemidefinite { index: j });
            }
            // Gain per mode, stored in place of ω².
            ws.w[j] = 2.0 * zeta * w2.max(0.0).sqrt().max(omega_min);
        }
        // B = L Y, stored in c (c no longer needed).
        let l = ws.l.view((0, 0), (n, n));
        let y = ws.y.view((0, 0), (n, n));
        let mut b = ws.c.view_mut((0, 0), (n, n));
        for j in 0..n {
            for i in 0..n {
                let mut s = 0.0;
                for kk in 0..=i {
                    s += l[(i, kk)] * y[(kk, j)];
                }
                b[(i, j)] = s;
            }
        }
        // D = B diag(g) Bᵀ, lower triangle then mirrored (exactly symmetric).
        for j in 0..n {
            for i in j..n {
                let mut s = 0.0;
                for m in 0..n {
                    s += b[(i, m)] * ws.w[m] * b[(j, m)];
                }
                d_out[(i, j)] = s;
                d_out[(j, i)] = s;
            }
        }
        if all_finite(d_out) {
            Ok(())
        } else {
            Err(LinalgError::NonFinite)
        }
    })();
    if r.is_err() {
        zero(d_out);
    }
    r
}
