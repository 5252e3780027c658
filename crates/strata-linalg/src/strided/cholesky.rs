//! Cholesky factor, solves from the left and the right, and the inverse on strided
//! blocks.

use super::products::{axpy, axpy2, dot};
use super::{MatMut, MatRef};
use crate::error::{LinalgError, Result};
use crate::util::ensure;

/// Lower Cholesky factor `A = L Lᵀ` in place (the strict upper triangle is zeroed).
/// Only the lower triangle is read. A pivot `≤ tol` (absolute), NaN included, fails with
/// `NotPositiveDefinite`; the block is then left partly factored (callers treat it as
/// garbage).
pub fn cholesky_in_place(a: MatMut<'_>, tol: f64) -> Result<()> {
    let n = a.nrows;
    ensure(a.ncols == n, "strided cholesky: matrix must be square")?;
    let (ld, data) = (a.ld, a.data);
    by_size!(
        n,
        cholesky_sized(data, ld, tol),
        cholesky_loops(n, data, ld, tol)
    )
}

/// [`cholesky_loops`] for a compile-time size `N`, whose loops the compiler unrolls.
#[inline(never)]
fn cholesky_sized<const N: usize>(data: &mut [f64], ld: usize, tol: f64) -> Result<()> {
    if ld == N && data.len() >= N * N {
        // A whole matrix (the usual case): every index a constant, so the loops unroll
        // without bounds checks.
        cholesky_loops(N, &mut data[..N * N], N, tol)
    } else {
        cholesky_loops(N, data, ld, tol)
    }
}

#[inline(always)]
fn cholesky_loops(n: usize, data: &mut [f64], ld: usize, tol: f64) -> Result<()> {
    for j in 0..n {
        // Left-looking: rows j.. of column j minus L[j, p] times rows j.. of column p,
        // for every p < j; the first entry becomes the pivot a_jj − Σ_p L[j, p]².
        let (head, tail) = data.split_at_mut(j * ld);
        let colj = &mut tail[..n];
        for p in 0..j {
            let colp = &head[p * ld..p * ld + n];
            let ljp = colp[j];
            for (x, y) in colj[j..].iter_mut().zip(&colp[j..]) {
                *x -= ljp * y;
            }
        }
        let d = colj[j];
        if d.is_nan() || d <= tol {
            return Err(LinalgError::NotPositiveDefinite { pivot: j });
        }
        let s = d.sqrt();
        colj[j] = s;
        let inv = 1.0 / s;
        for x in &mut colj[j + 1..] {
            *x *= inv;
        }
        colj[..j].fill(0.0);
    }
    Ok(())
}

/// Solves `L Lᵀ X = B` in place for a lower Cholesky factor `L` (`n × n`) and `B`
/// (`n × p`).
pub fn cholesky_solve_in_place(l: MatRef<'_>, mut b: MatMut<'_>) -> Result<()> {
    let n = l.nrows;
    ensure(
        l.ncols == n && b.nrows == n,
        "strided cholesky solve: shapes",
    )?;
    if n == 1 {
        let d = l.data[0] * l.data[0];
        for c in 0..b.ncols {
            b.data[c * b.ld] /= d;
        }
        return Ok(());
    }
    by_size!(
        n,
        cholesky_solve_sized(l, &mut b),
        cholesky_solve_loops(n, l, &mut b)
    );
    Ok(())
}

/// [`cholesky_solve_loops`] for a compile-time size `N`, whose loops the compiler unrolls.
#[inline(never)]
fn cholesky_solve_sized<const N: usize>(l: MatRef<'_>, b: &mut MatMut<'_>) {
    if l.ld == N && l.data.len() >= N * N {
        // A whole factor: constant indices (as in `cholesky_sized`).
        let l = MatRef {
            data: &l.data[..N * N],
            ld: N,
            ..l
        };
        cholesky_solve_loops(N, l, b)
    } else {
        cholesky_solve_loops(N, l, b)
    }
}

#[inline(always)]
fn cholesky_solve_loops(n: usize, l: MatRef<'_>, b: &mut MatMut<'_>) {
    // Multiplications by reciprocals rather than divisions: a reciprocal does not depend
    // on the solution, so the processor computes it off the substitution's dependency
    // chain (a division on the chain costs three to four multiplications' latency).
    let (ll, ldl) = (l.data, l.ld);
    for c in 0..b.ncols {
        let x = &mut b.col_mut(c)[..n];
        // L y = b (column-oriented: subtract each solved entry times its column).
        for j in 0..n {
            let lj = &ll[j * ldl..j * ldl + n];
            let v = x[j] * (1.0 / lj[j]);
            x[j] = v;
            if n <= 8 {
                // (Unrolled at the small sizes; axpy and dot split longer ones.)
                for r in j + 1..n {
                    x[r] -= v * lj[r];
                }
            } else {
                axpy(-v, &lj[j + 1..], &mut x[j + 1..]);
            }
        }
        // Lᵀ x = y (row-oriented: dot with the column of L below the diagonal).
        for j in (0..n).rev() {
            let lj = &ll[j * ldl..j * ldl + n];
            let s = if n <= 8 {
                (j + 1..n).map(|r| lj[r] * x[r]).sum()
            } else {
                dot(&lj[j + 1..], &x[j + 1..])
            };
            x[j] = (x[j] - s) * (1.0 / lj[j]);
        }
    }
}

/// Solves `X (L Lᵀ) = B` in place for a lower Cholesky factor `L` (`n × n`) and `B`
/// (`p × n`): `B ← B L⁻ᵀ L⁻¹`, two column sweeps of axpys on the contiguous columns of
/// `B` (`p n²` multiply-adds; no inverse formed).
pub fn cholesky_solve_right_in_place(l: MatRef<'_>, b: MatMut<'_>) -> Result<()> {
    let n = l.nrows;
    ensure(
        l.ncols == n && b.ncols == n,
        "strided right cholesky solve: shapes",
    )?;
    let rows = b.nrows;
    if n == 1 {
        let inv = 1.0 / (l.data[0] * l.data[0]);
        for x in &mut b.data[..rows] {
            *x *= inv;
        }
        return Ok(());
    }
    // (The rows are a robot's joints: at a compile-time count the column updates unroll.)
    by_size!(
        rows,
        cholesky_solve_right_sized(l, b),
        cholesky_solve_right_loops(rows, l, b)
    );
    Ok(())
}

/// [`cholesky_solve_right_loops`] for a compile-time row count `R`.
#[inline(never)]
fn cholesky_solve_right_sized<const R: usize>(l: MatRef<'_>, b: MatMut<'_>) {
    cholesky_solve_right_loops(R, l, b)
}

/// [`cholesky_solve_right_in_place`] after the checks, for `n ≥ 2`.
#[inline(always)]
fn cholesky_solve_right_loops(rows: usize, l: MatRef<'_>, b: MatMut<'_>) {
    let (n, ld) = (l.nrows, b.ld);
    // Y Lᵀ = B: Y_j = (B_j − Σ_{p<j} L_jp Y_p) / L_jj.
    for j in 0..n {
        let (head, tail) = b.data.split_at_mut(j * ld);
        let yj = &mut tail[..rows];
        let mut p = 0;
        while p + 2 <= j {
            let (c0, c1) = (
                &head[p * ld..p * ld + rows],
                &head[(p + 1) * ld..(p + 1) * ld + rows],
            );
            axpy2(-l.at(j, p), c0, -l.at(j, p + 1), c1, yj);
            p += 2;
        }
        if p < j {
            axpy(-l.at(j, p), &head[p * ld..p * ld + rows], yj);
        }
        let inv = 1.0 / l.at(j, j);
        for x in yj.iter_mut() {
            *x *= inv;
        }
    }
    // X L = Y: X_j = (Y_j − Σ_{p>j} L_pj X_p) / L_jj, last column first.
    for j in (0..n).rev() {
        // (The last column of a block may end before (j + 1)·ld.)
        let (head, tail) = b.data.split_at_mut(((j + 1) * ld).min(b.data.len()));
        let xj = &mut head[j * ld..j * ld + rows];
        let mut p = j + 1;
        while p + 2 <= n {
            let (o0, o1) = ((p - j - 1) * ld, (p - j) * ld);
            axpy2(
                -l.at(p, j),
                &tail[o0..o0 + rows],
                -l.at(p + 1, j),
                &tail[o1..o1 + rows],
                xj,
            );
            p += 2;
        }
        if p < n {
            let o = (p - j - 1) * ld;
            axpy(-l.at(p, j), &tail[o..o + rows], xj);
        }
        let inv = 1.0 / l.at(j, j);
        for x in xj.iter_mut() {
            *x *= inv;
        }
    }
}

/// `A⁻¹` from the lower Cholesky factor `L` of `A` (`out` is `n × n`, exactly
/// symmetric): `L⁻¹` by forward substitution into `out` (each entry a short sum along a
/// row of `L`), then `A⁻¹ = L⁻ᵀ L⁻¹` as dots of the contiguous columns of `L⁻¹`, in
/// place.
pub fn cholesky_inverse(l: MatRef<'_>, out: MatMut<'_>) -> Result<()> {
    let n = l.nrows;
    ensure(
        l.ncols == n && out.nrows == n && out.ncols == n,
        "strided cholesky inverse: shapes",
    )?;
    if n == 1 {
        out.data[0] = 1.0 / (l.data[0] * l.data[0]);
        return Ok(());
    }
    let (ld, ldl) = (out.ld, l.ld);
    let (x, ls) = (&mut *out.data, l.data);
    by_size!(
        n,
        cholesky_inverse_sized(x, ld, ls, ldl),
        cholesky_inverse_loops(n, x, ld, ls, ldl)
    );
    Ok(())
}

/// [`cholesky_inverse_loops`] for a compile-time size `N`, whose loops the compiler unrolls.
#[inline(never)]
fn cholesky_inverse_sized<const N: usize>(x: &mut [f64], ld: usize, ls: &[f64], ldl: usize) {
    if ld == N && ldl == N && x.len() >= N * N && ls.len() >= N * N {
        // Whole matrices: constant indices (as in `cholesky_sized`).
        cholesky_inverse_loops(N, &mut x[..N * N], N, &ls[..N * N], N)
    } else {
        cholesky_inverse_loops(N, x, ld, ls, ldl)
    }
}

#[inline(always)]
fn cholesky_inverse_loops(n: usize, x: &mut [f64], ld: usize, ls: &[f64], ldl: usize) {
    // X = L⁻¹ (lower triangular), column c from row c down:
    // X_rc = −(Σ_{c ≤ j < r} L_rj X_jc) / L_rr, X_cc = 1 / L_cc. Each entry is one short
    // sum written out (13 % fewer instructions at 6 × 6, 4 % at 17 × 17 than an axpy per
    // solved entry, whose set-up dominates at these lengths); reciprocals of the pivots
    // keep the divisions off the dependency chain, as in `cholesky_solve_in_place`.
    for c in 0..n {
        let xc = &mut x[c * ld..c * ld + n];
        xc[..c].fill(0.0);
        xc[c] = 1.0 / ls[c + c * ldl];
        for r in c + 1..n {
            let mut acc = 0.0;
            for j in c..r {
                acc += ls[r + j * ldl] * xc[j];
            }
            xc[r] = -acc * (1.0 / ls[r + r * ldl]);
        }
    }
    // (Xᵀ X)_ij = Σ_{r ≥ i} X_ri X_rj for i ≥ j reads rows ≥ i of columns i and j. The
    // result goes to the upper triangle (row j, column i), which no later sum reads
    // (they read rows ≥ i' ≥ j' > j of any column, or, for j' = j, rows > j); the
    // diagonal X_jj is overwritten only after every sum that reads it. Then mirrored.
    for j in 0..n {
        for i in j..n {
            let (xi, xj) = (&x[i * ld..i * ld + n], &x[j * ld..j * ld + n]);
            // Unrolled at the small sizes; longer sums in the split accumulators of `dot`.
            let acc = if n <= 8 {
                (i..n).map(|r| xi[r] * xj[r]).sum()
            } else {
                dot(&xi[i..], &xj[i..])
            };
            x[j + i * ld] = acc;
        }
    }
    for j in 0..n {
        for i in j + 1..n {
            x[i + j * ld] = x[j + i * ld];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn spd(n: usize) -> DMatrix<f64> {
        let a = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.4);
        &a * a.transpose() + DMatrix::identity(n, n)
    }

    /// The compile-time-size kernels (n = 2..=8) give bit for bit the runtime loops'
    /// results: factor, solves from both sides, inverse.
    #[test]
    fn sized_kernels_equal_the_runtime_loops() {
        for n in 2..=8 {
            let a = spd(n);
            let (mut sized, mut general) = (a.clone(), a.clone());
            cholesky_in_place(MatMut::from(&mut sized), 0.0).unwrap();
            cholesky_loops(n, general.as_mut_slice(), n, 0.0).unwrap();
            assert_eq!(sized, general, "n = {n}: factor");
            let l = MatRef::from(&sized);
            let rhs = DMatrix::from_fn(n, 3, |i, j| (i + 2 * j) as f64 - 1.5);
            let (mut xs, mut xg) = (rhs.clone(), rhs.clone());
            cholesky_solve_in_place(l, MatMut::from(&mut xs)).unwrap();
            cholesky_solve_loops(n, l, &mut MatMut::from(&mut xg));
            assert_eq!(xs, xg, "n = {n}: solve");
            let rhs = rhs.transpose();
            let rows = rhs.nrows();
            let (mut ys, mut yg) = (rhs.clone(), rhs.clone());
            cholesky_solve_right_in_place(l, MatMut::from(&mut ys)).unwrap();
            cholesky_solve_right_loops(rows, l, MatMut::from(&mut yg));
            assert_eq!(ys, yg, "n = {n}: right solve");
            let (mut is, mut ig) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
            cholesky_inverse(l, MatMut::from(&mut is)).unwrap();
            cholesky_inverse_loops(n, ig.as_mut_slice(), n, sized.as_slice(), n);
            assert_eq!(is, ig, "n = {n}: inverse");
        }
    }
}
