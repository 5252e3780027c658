//! Cholesky factorisation `A = L Lᵀ` of symmetric positive definite matrices, triangular
//! solves, inverse and log-determinant — all in place, without allocation.
//!
//! Matrices are any nalgebra [`Matrix`] with mutable storage: an owned `DMatrix`, or a
//! view such as `buf.view_mut((0, 0), (n, n))` into a larger preallocated buffer. Right-hand
//! sides may be vectors or matrices (any number of columns).

use nalgebra::storage::{RawStorage, RawStorageMut};
use nalgebra::{Dim, Matrix};

use crate::error::{LinalgError, Result};
use crate::util::{all_finite, ensure, lower_finite, max_abs, pow2_scale, scale, zero};

/// Default relative pivot tolerance factor of [`cholesky_in_place`]: a pivot `d_j` is
/// rejected when `d_j ≤ n · CHOLESKY_TOL_FACTOR · max_i |a_ii|` (`n` the dimension), i.e.
/// when it is indistinguishable from rounding noise.
pub const CHOLESKY_TOL_FACTOR: f64 = f64::EPSILON;

/// Lower Cholesky factor of a symmetric positive definite matrix, in place.
///
/// Only the lower triangle (diagonal included) of `a` is read; on success it holds `L`
/// with `L Lᵀ = A` and positive diagonal, and the strict upper triangle is set to zero, so
/// `a` is exactly `L` afterwards.
///
/// The pivot test is relative: with `scale = max_i |a_ii|` and the default tolerance
/// `rel_tol = n · f64::EPSILON` (see [`CHOLESKY_TOL_FACTOR`]), the factorisation fails with
/// [`LinalgError::NotPositiveDefinite`]`{ pivot: j }` at the first `j` whose pivot
/// `d_j = a_jj − Σ_{k<j} l_jk²` satisfies `d_j ≤ rel_tol · scale` (this includes negative,
/// zero and NaN pivots). Use [`cholesky_in_place_with_tol`] to choose `rel_tol`.
///
/// Errors: `DimensionMismatch` if `a` is not square, `NonFinite` if the lower triangle
/// holds NaN/∞, `NotPositiveDefinite` as above. On error `a` is zero-filled.
/// Cost: `n³/3` multiply-adds; no allocation. Inputs of any finite magnitude are handled
/// (extreme ones are rescaled by an exact power of two).
///
/// ```
/// use nalgebra::DMatrix;
/// use strata_linalg::cholesky::cholesky_in_place;
/// let mut a = DMatrix::from_row_slice(2, 2, &[4.0, 2.0, 2.0, 3.0]);
/// cholesky_in_place(&mut a).unwrap();
/// assert_eq!(a[(0, 0)], 2.0);
/// assert_eq!(a[(1, 0)], 1.0);
/// assert!((a[(1, 1)] - 2f64.sqrt()).abs() < 1e-15);
/// assert_eq!(a[(0, 1)], 0.0);
/// ```
pub fn cholesky_in_place<R: Dim, C: Dim, S: RawStorageMut<f64, R, C>>(
    a: &mut Matrix<f64, R, C, S>,
) -> Result<()> {
    let rel_tol = a.nrows().max(1) as f64 * CHOLESKY_TOL_FACTOR;
    cholesky_in_place_with_tol(a, rel_tol)
}

/// [`cholesky_in_place`] with an explicit relative pivot tolerance: pivot `j` fails when
/// `d_j ≤ rel_tol · max_i |a_ii|`. `rel_tol = 0` only rejects non-positive pivots.
///
/// Errors additionally with `InvalidArgument` if `rel_tol` is negative or not finite.
pub fn cholesky_in_place_with_tol<R: Dim, C: Dim, S: RawStorageMut<f64, R, C>>(
    a: &mut Matrix<f64, R, C, S>,
    rel_tol: f64,
) -> Result<()> {
    let r = cholesky_inner(a, rel_tol);
    if r.is_err() {
        zero(a);
    }
    r
}

fn cholesky_inner<R: Dim, C: Dim, S: RawStorageMut<f64, R, C>>(
    a: &mut Matrix<f64, R, C, S>,
    rel_tol: f64,
) -> Result<()> {
    ensure(a.nrows() == a.ncols(), "cholesky: matrix must be square")?;
    if !(rel_tol.is_finite() && rel_tol >= 0.0) {
        return Err(LinalgError::InvalidArgument {
            what: "cholesky: rel_tol must be finite and >= 0",
        });
    }
    let n = a.nrows();
    if !lower_finite(a) {
        return Err(LinalgError::NonFinite);
    }
    // Zero the strict upper triangle first: then the matrix only holds the lower triangle
    // and whole-matrix helpers (scaling, max) see exactly the data that is used.
    for j in 1..n {
        for i in 0..j {
            a[(i, j)] = 0.0;
        }
    }
    let s = pow2_scale(max_abs(a), true);
    scale(a, s);
    let mut diag_scale = 0.0_f64;
    for i in 0..n {
        diag_scale = diag_scale.max(a[(i, i)].abs());
    }
    let threshold = rel_tol * diag_scale;
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            let l = a[(j, k)];
            d -= l * l;
        }
        if d.is_nan() || d <= threshold || d <= 0.0 {
            return Err(LinalgError::NotPositiveDefinite { pivot: j });
        }
        let ljj = d.sqrt();
        a[(j, j)] = ljj;
        let inv = 1.0 / ljj;
        for i in (j + 1)..n {
            let mut v = a[(i, j)];
            for k in 0..j {
                v -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = v * inv;
        }
    }
    // L of s·A is sqrt(s)·L; undo exactly (s is an even power of two).
    scale(a, 1.0 / s.sqrt());
    if !all_finite(a) {
        return Err(LinalgError::NonFinite);
    }
    Ok(())
}

/// Validate a lower-triangular factor: square, finite lower triangle, positive diagonal.
fn check_factor<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(l: &Matrix<f64, R, C, S>) -> Result<()> {
    ensure(l.nrows() == l.ncols(), "factor must be square")?;
    if !lower_finite(l) {
        return Err(LinalgError::NonFinite);
    }
    for j in 0..l.nrows() {
        if l[(j, j)].is_nan() || l[(j, j)] <= 0.0 {
            return Err(LinalgError::NotPositiveDefinite { pivot: j });
        }
    }
    Ok(())
}

/// Check a right-hand side against a factor.
fn check_rhs<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    n: usize,
    b: &Matrix<f64, R, C, S>,
) -> Result<()> {
    ensure(
        b.nrows() == n,
        "right-hand side rows must equal the factor dimension",
    )?;
    if !all_finite(b) {
        return Err(LinalgError::NonFinite);
    }
    Ok(())
}

fn lower_solve_raw<R1, C1, S1, R2, C2, S2>(
    l: &Matrix<f64, R1, C1, S1>,
    b: &mut Matrix<f64, R2, C2, S2>,
) where
    R1: Dim,
    C1: Dim,
    S1: RawStorage<f64, R1, C1>,
    R2: Dim,
    C2: Dim,
    S2: RawStorageMut<f64, R2, C2>,
{
    let n = l.nrows();
    for c in 0..b.ncols() {
        for i in 0..n {
            let mut v = b[(i, c)];
            for k in 0..i {
                v -= l[(i, k)] * b[(k, c)];
            }
            b[(i, c)] = v / l[(i, i)];
        }
    }
}

fn lower_transpose_solve_raw<R1, C1, S1, R2, C2, S2>(
    l: &Matrix<f64, R1, C1, S1>,
    b: &mut Matrix<f64, R2, C2, S2>,
) where
    R1: Dim,
    C1: Dim,
    S1: RawStorage<f64, R1, C1>,
    R2: Dim,
    C2: Dim,
    S2: RawStorageMut<f64, R2, C2>,
{
    let n = l.nrows();
    for c in 0..b.ncols() {
        for i in (0..n).rev() {
            let mut v = b[(i, c)];
            for k in (i + 1)..n {
                v -= l[(k, i)] * b[(k, c)];
            }
            b[(i, c)] = v / l[(i, i)];
        }
    }
}

/// Run a solve and apply the common output policy (finite check, zero fill on error).
fn finish<R: Dim, C: Dim, S: RawStorageMut<f64, R, C>>(
    b: &mut Matrix<f64, R, C, S>,
    r: Result<()>,
) -> Result<()> {
    let r = r.and_then(|()| {
        if all_finite(b) {
            Ok(())
        } else {
            Err(LinalgError::NonFinite)
        }
    });
    if r.is_err() {
        zero(b);
    }
    r
}

/// Forward substitution `b ← L⁻¹ b` for lower-triangular `l` (only its lower triangle is
/// read; the diagonal must be positive, as in a Cholesky factor).
///
/// `b` may be a vector or a matrix with `l.nrows()` rows. Errors: `DimensionMismatch`,
/// `NonFinite` (non-finite input or overflow), `NotPositiveDefinite { pivot }` for a
/// non-positive diagonal entry. On error `b` is zero-filled.
///
/// ```
/// use nalgebra::{DMatrix, DVector};
/// use strata_linalg::cholesky::solve_lower_in_place;
/// let l = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 1.0, 1.0]);
/// let mut b = DVector::from_vec(vec![2.0, 3.0]);
/// solve_lower_in_place(&l, &mut b).unwrap();
/// assert_eq!(b.as_slice(), &[1.0, 2.0]);
/// ```
pub fn solve_lower_in_place<R1, C1, S1, R2, C2, S2>(
    l: &Matrix<f64, R1, C1, S1>,
    b: &mut Matrix<f64, R2, C2, S2>,
) -> Result<()>
where
    R1: Dim,
    C1: Dim,
    S1: RawStorage<f64, R1, C1>,
    R2: Dim,
    C2: Dim,
    S2: RawStorageMut<f64, R2, C2>,
{
    let r = check_factor(l)
        .and_then(|()| check_rhs(l.nrows(), b))
        .map(|()| lower_solve_raw(l, b));
    finish(b, r)
}

/// Back substitution `b ← L⁻ᵀ b` for lower-triangular `l` (solves `Lᵀ x = b`). Same
/// contract as [`solve_lower_in_place`].
///
/// ```
/// use nalgebra::{DMatrix, DVector};
/// use strata_linalg::cholesky::solve_lower_transpose_in_place;
/// let l = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 1.0, 1.0]);
/// let mut b = DVector::from_vec(vec![4.0, 2.0]); // Lᵀ = [[2, 1], [0, 1]]
/// solve_lower_transpose_in_place(&l, &mut b).unwrap();
/// assert_eq!(b.as_slice(), &[1.0, 2.0]);
/// ```
pub fn solve_lower_transpose_in_place<R1, C1, S1, R2, C2, S2>(
    l: &Matrix<f64, R1, C1, S1>,
    b: &mut Matrix<f64, R2, C2, S2>,
) -> Result<()>
where
    R1: Dim,
    C1: Dim,
    S1: RawStorage<f64, R1, C1>,
    R2: Dim,
    C2: Dim,
    S2: RawStorageMut<f64, R2, C2>,
{
    let r = check_factor(l)
        .and_then(|()| check_rhs(l.nrows(), b))
        .map(|()| lower_transpose_solve_raw(l, b));
    finish(b, r)
}

/// Solve `L Lᵀ x = b` in place (`b ← A⁻¹ b` with `A = L Lᵀ` from [`cholesky_in_place`]).
///
/// `b` may be a vector or a matrix (every column is solved). Same error contract as
/// [`solve_lower_in_place`]. Cost `n² · ncols(b)` multiply-adds.
///
/// ```
/// use nalgebra::{DMatrix, DVector};
/// use strata_linalg::cholesky::{cholesky_in_place, cholesky_solve_in_place};
/// let a = DMatrix::from_row_slice(2, 2, &[4.0, 2.0, 2.0, 3.0]);
/// let mut l = a.clone();
/// cholesky_in_place(&mut l).unwrap();
/// let mut x = DVector::from_vec(vec![1.0, 2.0]);
/// cholesky_solve_in_place(&l, &mut x).unwrap();
/// assert!((&a * &x - DVector::from_vec(vec![1.0, 2.0])).norm() < 1e-14);
/// ```
pub fn cholesky_solve_in_place<R1, C1, S1, R2, C2, S2>(
    l: &Matrix<f64, R1, C1, S1>,
    b: &mut Matrix<f64, R2, C2, S2>,
) -> Result<()>
where
    R1: Dim,
    C1: Dim,
    S1: RawStorage<f64, R1, C1>,
    R2: Dim,
    C2: Dim,
    S2: RawStorageMut<f64, R2, C2>,
{
    let r = check_factor(l)
        .and_then(|()| check_rhs(l.nrows(), b))
        .map(|()| {
            lower_solve_raw(l, b);
            lower_transpose_solve_raw(l, b);
        });
    finish(b, r)
}

/// Inverse `out = (L Lᵀ)⁻¹` from a Cholesky factor. `out` must be `n × n`; the result is
/// exactly symmetric. Errors as [`solve_lower_in_place`]; on error `out` is zero-filled.
///
/// ```
/// use nalgebra::DMatrix;
/// use strata_linalg::cholesky::{cholesky_in_place, cholesky_inverse};
/// let a = DMatrix::from_row_slice(2, 2, &[4.0, 2.0, 2.0, 3.0]);
/// let mut l = a.clone();
/// cholesky_in_place(&mut l).unwrap();
/// let mut inv = DMatrix::zeros(2, 2);
/// cholesky_inverse(&l, &mut inv).unwrap();
/// assert!((&a * &inv - DMatrix::<f64>::identity(2, 2)).norm() < 1e-14);
/// ```
pub fn cholesky_inverse<R1, C1, S1, R2, C2, S2>(
    l: &Matrix<f64, R1, C1, S1>,
    out: &mut Matrix<f64, R2, C2, S2>,
) -> Result<()>
where
    R1: Dim,
    C1: Dim,
    S1: RawStorage<f64, R1, C1>,
    R2: Dim,
    C2: Dim,
    S2: RawStorageMut<f64, R2, C2>,
{
    let r = check_factor(l).and_then(|()| {
        let n = l.nrows();
        ensure(
            out.nrows() == n && out.ncols() == n,
            "cholesky_inverse: out must be n x n",
        )?;
        zero(out);
        for i in 0..n {
            out[(i, i)] = 1.0;
        }
        lower_solve_raw(l, out);
        lower_transpose_solve_raw(l, out);
        crate::util::symmetrize(out);
        Ok(())
    });
    finish(out, r)
}
