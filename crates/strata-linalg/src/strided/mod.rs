//! Fast kernels on column-major slices with a leading dimension (BLAS layout).
//!
//! The generic kernels of [`cholesky`](crate::cholesky) accept any nalgebra storage and
//! index element by element; that is flexible but leaves every access bounds-checked
//! and the inner loops scalar. A controller step is dominated by
//! many products of small matrices (`n ≤ ~50`) that live in preallocated buffers, so this
//! module works on plain slices instead: a [`MatRef`]/[`MatMut`] is a `rows × cols` block
//! whose column `j` starts at `j · ld`. Each column is one contiguous slice, checked once,
//! and the inner loops are `dot`/`axpy` over contiguous data, which the compiler unrolls
//! and vectorises. Blocks of an owned `DMatrix` (for instance its first `k` rows) are
//! taken with [`MatRef::block`] and friends, without `unsafe`.
//!
//! ```
//! use nalgebra::DMatrix;
//! use strata_linalg::strided::{gemm, MatMut, MatRef};
//! use strata_linalg::strided::Op;
//! let a = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
//! let mut c = DMatrix::zeros(4, 4); // a bigger buffer; use its top-left 2 × 2 block
//! gemm(1.0, MatRef::from(&a), Op::T, MatRef::from(&a), Op::N, 0.0,
//!      MatMut::from(&mut c).block(0, 0, 2, 2)).unwrap(); // aᵀ a
//! assert_eq!(c.view((0, 0), (2, 2)), a.transpose() * &a);
//! ```

use nalgebra::{DMatrix, DVector};

use crate::error::Result;
use crate::util::ensure;

/// Whether an operand of [`gemm`] is used as is or transposed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    /// Use the matrix as is.
    N,
    /// Use its transpose.
    T,
}

/// Read-only `nrows × ncols` column-major block: entry `(i, j)` is `data[i + j · ld]`.
#[derive(Clone, Copy, Debug)]
pub struct MatRef<'a> {
    data: &'a [f64],
    nrows: usize,
    ncols: usize,
    ld: usize,
}

/// Mutable `nrows × ncols` column-major block: entry `(i, j)` is `data[i + j · ld]`.
#[derive(Debug)]
pub struct MatMut<'a> {
    data: &'a mut [f64],
    nrows: usize,
    ncols: usize,
    ld: usize,
}

#[inline]
fn fits(len: usize, nrows: usize, ncols: usize, ld: usize) -> bool {
    nrows <= ld && (nrows == 0 || ncols == 0 || (ncols - 1) * ld + nrows <= len)
}

impl<'a> MatRef<'a> {
    /// A block over `data` with leading dimension `ld ≥ nrows`.
    ///
    /// Errors: `DimensionMismatch` if `data` is too short for the shape.
    #[inline]
    pub fn new(data: &'a [f64], nrows: usize, ncols: usize, ld: usize) -> Result<Self> {
        ensure(
            fits(data.len(), nrows, ncols, ld),
            "MatRef: slice too short",
        )?;
        Ok(Self {
            data,
            nrows,
            ncols,
            ld: ld.max(1),
        })
    }

    /// Number of rows.
    #[inline]
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns.
    #[inline]
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Entry `(i, j)` (panics out of range, like indexing).
    #[inline]
    pub fn at(&self, i: usize, j: usize) -> f64 {
        assert!(
            i < self.nrows && j < self.ncols,
            "MatRef index out of range"
        );
        self.data[i + j * self.ld]
    }

    /// Column `j` as a contiguous slice.
    #[inline]
    pub fn col(&self, j: usize) -> &'a [f64] {
        assert!(j < self.ncols, "MatRef column out of range");
        &self.data[j * self.ld..j * self.ld + self.nrows]
    }

    /// The sub-block of `nr × nc` entries starting at `(r0, c0)` (panics if it does not
    /// fit, like slicing).
    #[inline]
    pub fn block(self, r0: usize, c0: usize, nr: usize, nc: usize) -> Self {
        assert!(
            r0 + nr <= self.nrows && c0 + nc <= self.ncols,
            "MatRef block out of range"
        );
        let start = (r0 + c0 * self.ld).min(self.data.len());
        Self {
            data: &self.data[start..],
            nrows: nr,
            ncols: nc,
            ld: self.ld,
        }
    }

    /// The first `nr` rows.
    #[inline]
    pub fn top(self, nr: usize) -> Self {
        let nc = self.ncols;
        self.block(0, 0, nr, nc)
    }

    /// The first `nc` columns.
    #[inline]
    pub fn left(self, nc: usize) -> Self {
        let nr = self.nrows;
        self.block(0, 0, nr, nc)
    }
}

impl<'a> MatMut<'a> {
    /// A block over `data` with leading dimension `ld ≥ nrows`.
    ///
    /// Errors: `DimensionMismatch` if `data` is too short for the shape.
    #[inline]
    pub fn new(data: &'a mut [f64], nrows: usize, ncols: usize, ld: usize) -> Result<Self> {
        ensure(
            fits(data.len(), nrows, ncols, ld),
            "MatMut: slice too short",
        )?;
        Ok(Self {
            data,
            nrows,
            ncols,
            ld: ld.max(1),
        })
    }

    /// Number of rows.
    #[inline]
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns.
    #[inline]
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// A read-only view of the same block.
    #[inline]
    pub fn as_ref(&self) -> MatRef<'_> {
        MatRef {
            data: self.data,
            nrows: self.nrows,
            ncols: self.ncols,
            ld: self.ld,
        }
    }

    /// A shorter-lived mutable view of the same block (to pass it on and use it again).
    #[inline]
    pub fn reborrow(&mut self) -> MatMut<'_> {
        MatMut {
            data: self.data,
            nrows: self.nrows,
            ncols: self.ncols,
            ld: self.ld,
        }
    }

    /// Column `j` as a contiguous mutable slice.
    #[inline]
    pub fn col_mut(&mut self, j: usize) -> &mut [f64] {
        assert!(j < self.ncols, "MatMut column out of range");
        &mut self.data[j * self.ld..j * self.ld + self.nrows]
    }

    /// Entry `(i, j)` (panics out of range).
    #[inline]
    pub fn at(&self, i: usize, j: usize) -> f64 {
        assert!(
            i < self.nrows && j < self.ncols,
            "MatMut index out of range"
        );
        self.data[i + j * self.ld]
    }

    /// Mutable entry `(i, j)` (panics out of range).
    #[inline]
    pub fn at_mut(&mut self, i: usize, j: usize) -> &mut f64 {
        assert!(
            i < self.nrows && j < self.ncols,
            "MatMut index out of range"
        );
        &mut self.data[i + j * self.ld]
    }

    /// The sub-block of `nr × nc` entries starting at `(r0, c0)` (panics if it does not
    /// fit).
    #[inline]
    pub fn block(self, r0: usize, c0: usize, nr: usize, nc: usize) -> Self {
        assert!(
            r0 + nr <= self.nrows && c0 + nc <= self.ncols,
            "MatMut block out of range"
        );
        let start = (r0 + c0 * self.ld).min(self.data.len());
        Self {
            data: &mut self.data[start..],
            nrows: nr,
            ncols: nc,
            ld: self.ld,
        }
    }

    /// The first `nr` rows.
    #[inline]
    pub fn top(self, nr: usize) -> Self {
        let nc = self.ncols;
        self.block(0, 0, nr, nc)
    }

    /// The first `nc` columns.
    #[inline]
    pub fn left(self, nc: usize) -> Self {
        let nr = self.nrows;
        self.block(0, 0, nr, nc)
    }

    /// Sets every entry of the block to `v`.
    #[inline]
    pub fn fill(&mut self, v: f64) {
        for j in 0..self.ncols {
            self.col_mut(j).fill(v);
        }
    }

    /// Copies `src` (same shape) into the block.
    pub fn copy_from(&mut self, src: MatRef<'_>) -> Result<()> {
        ensure(
            src.nrows == self.nrows && src.ncols == self.ncols,
            "copy_from: shapes differ",
        )?;
        for j in 0..self.ncols {
            self.col_mut(j).copy_from_slice(src.col(j));
        }
        Ok(())
    }
}

impl<'a> From<&'a DMatrix<f64>> for MatRef<'a> {
    #[inline]
    fn from(m: &'a DMatrix<f64>) -> Self {
        Self {
            data: m.as_slice(),
            nrows: m.nrows(),
            ncols: m.ncols(),
            ld: m.nrows().max(1),
        }
    }
}

impl<'a> From<&'a DVector<f64>> for MatRef<'a> {
    #[inline]
    fn from(v: &'a DVector<f64>) -> Self {
        Self {
            data: v.as_slice(),
            nrows: v.len(),
            ncols: 1,
            ld: v.len().max(1),
        }
    }
}

impl<'a> From<&'a [f64]> for MatRef<'a> {
    /// A column vector.
    #[inline]
    fn from(v: &'a [f64]) -> Self {
        Self {
            data: v,
            nrows: v.len(),
            ncols: 1,
            ld: v.len().max(1),
        }
    }
}

impl<'a> From<&'a mut DMatrix<f64>> for MatMut<'a> {
    #[inline]
    fn from(m: &'a mut DMatrix<f64>) -> Self {
        let (nrows, ncols) = m.shape();
        Self {
            data: m.as_mut_slice(),
            nrows,
            ncols,
            ld: nrows.max(1),
        }
    }
}

impl<'a> From<&'a mut DVector<f64>> for MatMut<'a> {
    #[inline]
    fn from(v: &'a mut DVector<f64>) -> Self {
        let n = v.len();
        Self {
            data: v.as_mut_slice(),
            nrows: n,
            ncols: 1,
            ld: n.max(1),
        }
    }
}

impl<'a> From<&'a mut [f64]> for MatMut<'a> {
    /// A column vector.
    #[inline]
    fn from(v: &'a mut [f64]) -> Self {
        let n = v.len();
        Self {
            data: v,
            nrows: n,
            ncols: 1,
            ld: n.max(1),
        }
    }
}

/// Calls `$sized::<N>(args)` for a size `$n` of 2..=8, else evaluates `$fallback`: the
/// same loop bodies as the fallback with a constant bound, so the compiler unrolls them.
/// At the sizes of common robots, loop control over a runtime `n` costs several times
/// the arithmetic (a 6-joint controller step retires about a third fewer instructions).
macro_rules! by_size {
    ($n:expr, $sized:ident($($arg:expr),*), $fallback:expr) => {
        match $n {
            2 => $sized::<2>($($arg),*),
            3 => $sized::<3>($($arg),*),
            4 => $sized::<4>($($arg),*),
            5 => $sized::<5>($($arg),*),
            6 => $sized::<6>($($arg),*),
            7 => $sized::<7>($($arg),*),
            8 => $sized::<8>($($arg),*),
            _ => $fallback,
        }
    };
}

mod cholesky;
mod products;

pub use cholesky::{
    cholesky_in_place, cholesky_inverse, cholesky_solve_in_place, cholesky_solve_right_in_place,
};
pub use products::{axpy, axpy2, dot, gemm, gemm_tn_symmetric, syrk_lower};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::LinalgError;

    fn rnd(r: usize, c: usize, seed: u64) -> DMatrix<f64> {
        let mut s = seed;
        DMatrix::from_fn(r, c, |_, _| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        })
    }

    #[test]
    fn right_cholesky_solve_matches_the_inverse() {
        // The block sits inside a larger matrix (padded leading dimension).
        for n in [1, 2, 5, 12] {
            let r = rnd(n, n, 4);
            let a = &r * r.transpose() + DMatrix::identity(n, n) * n as f64;
            let mut l = a.clone();
            cholesky_in_place(MatMut::from(&mut l), 0.0).unwrap();
            for rows in 1..=10 {
                let b = rnd(rows, n, 5);
                let mut x = DMatrix::zeros(rows + 2, n);
                x.view_mut((1, 0), (rows, n)).copy_from(&b);
                let blk = MatMut::from(&mut x).block(1, 0, rows, n);
                cholesky_solve_right_in_place(MatRef::from(&l), blk).unwrap();
                let want = &b * a.clone().try_inverse().unwrap();
                let got = x.view((1, 0), (rows, n));
                assert!((got - &want).norm() < 1e-12 * want.norm(), "{rows} × {n}");
                assert_eq!(x.row(0).norm(), 0.0);
                assert_eq!(x.row(rows + 1).norm(), 0.0);
            }
        }
    }

    #[test]
    fn square_products_padded_and_whole() {
        // `a` square, stored with a leading dimension larger than its rows and as a whole
        // matrix; β = 0 and β ≠ 0.
        for s in 2..=9 {
            for n in [1, 2, 5] {
                let big = rnd(s + 3, s, 11);
                let a = MatRef::from(&big).top(s);
                let b = rnd(s, n, 12);
                for beta in [0.0, -2.0] {
                    let c0 = rnd(s, n, 13);
                    let mut c = c0.clone();
                    gemm(
                        0.5,
                        a,
                        Op::N,
                        MatRef::from(&b),
                        Op::N,
                        beta,
                        MatMut::from(&mut c),
                    )
                    .unwrap();
                    let want = big.rows(0, s) * &b * 0.5 + &c0 * beta;
                    assert!((&c - &want).norm() < 1e-13, "s = {s}, n = {n}, β = {beta}");
                    // A whole contiguous `a`: the same bits.
                    let whole = big.rows(0, s).into_owned();
                    let mut cw = c0.clone();
                    gemm(
                        0.5,
                        MatRef::from(&whole),
                        Op::N,
                        MatRef::from(&b),
                        Op::N,
                        beta,
                        MatMut::from(&mut cw),
                    )
                    .unwrap();
                    assert_eq!(cw, c, "s = {s}, n = {n}, β = {beta}");
                }
            }
        }
    }

    #[test]
    fn gemm_matches_nalgebra_for_every_op_and_shape() {
        for (m, n, k) in [
            (1, 1, 1),
            (1, 6, 6),
            (3, 2, 7),
            (6, 6, 6),
            (17, 12, 17),
            (5, 1, 9),
        ] {
            for (oa, ob) in [
                (Op::N, Op::N),
                (Op::N, Op::T),
                (Op::T, Op::N),
                (Op::T, Op::T),
            ] {
                let a = match oa {
                    Op::N => rnd(m, k, 1),
                    Op::T => rnd(k, m, 1),
                };
                let b = match ob {
                    Op::N => rnd(k, n, 2),
                    Op::T => rnd(n, k, 2),
                };
                let opa = if oa == Op::N {
                    a.clone()
                } else {
                    a.transpose()
                };
                let opb = if ob == Op::N {
                    b.clone()
                } else {
                    b.transpose()
                };
                let c0 = rnd(m + 2, n + 1, 3);
                let mut c = c0.clone();
                let blk = MatMut::from(&mut c).block(1, 1, m, n);
                gemm(0.5, MatRef::from(&a), oa, MatRef::from(&b), ob, -2.0, blk).unwrap();
                let want = (&opa * &opb) * 0.5 - c0.view((1, 1), (m, n)) * 2.0;
                assert!((c.view((1, 1), (m, n)) - &want).norm() < 1e-13);
                // Entries outside the block are untouched.
                assert_eq!(c.row(0), c0.row(0));
                assert_eq!(c.column(0), c0.column(0));
            }
        }
    }

    #[test]
    fn symmetric_product_matches_full() {
        for (k, m) in [(1, 1), (17, 12), (6, 5), (3, 7)] {
            let a = rnd(k, m, 4);
            let s = {
                let x = rnd(k, k, 6);
                &x + x.transpose()
            };
            let b = &s * &a;
            let mut c = DMatrix::zeros(m + 1, m);
            gemm_tn_symmetric(
                2.0,
                MatRef::from(&a),
                MatRef::from(&b),
                MatMut::from(&mut c).top(m),
            )
            .unwrap();
            let want = a.transpose() * &b * 2.0;
            assert!((c.rows(0, m) - &want).norm() < 1e-12 * (1.0 + want.norm()));
            assert_eq!(c.rows(0, m), c.rows(0, m).transpose());
        }
    }

    #[test]
    fn cholesky_solve_and_inverse() {
        // Small and larger sizes; padded and whole storage.
        for n in 1..=10 {
            cholesky_case(n);
        }
        let mut indefinite = DMatrix::<f64>::identity(6, 6);
        indefinite[(4, 4)] = -1.0;
        assert!(matches!(
            cholesky_in_place(MatMut::from(&mut indefinite), 0.0),
            Err(LinalgError::NotPositiveDefinite { pivot: 4 })
        ));
    }

    fn cholesky_case(n: usize) {
        let a = rnd(n, n, 5);
        let spd = &a * a.transpose() + DMatrix::identity(n, n);
        let mut l = DMatrix::zeros(n + 3, n);
        MatMut::from(&mut l)
            .top(n)
            .copy_from(MatRef::from(&spd))
            .unwrap();
        cholesky_in_place(MatMut::from(&mut l).top(n), 0.0).unwrap();
        let lv = l.rows(0, n).into_owned();
        assert!((&lv * lv.transpose() - &spd).norm() < 1e-12);
        let mut inv = DMatrix::zeros(n, n);
        cholesky_inverse(MatRef::from(&l).top(n), MatMut::from(&mut inv)).unwrap();
        assert!((&inv * &spd - DMatrix::<f64>::identity(n, n)).norm() < 1e-11);
        assert_eq!(inv, inv.transpose());
        let rhs = rnd(n, 2, 8);
        let mut x = rhs.clone();
        cholesky_solve_in_place(MatRef::from(&l).top(n), MatMut::from(&mut x)).unwrap();
        assert!((&spd * &x - &rhs).norm() < 1e-11);
        // Whole contiguous matrices: bit for bit the results of the padded storage.
        let mut lc = spd.clone();
        cholesky_in_place(MatMut::from(&mut lc), 0.0).unwrap();
        assert_eq!(lc, lv, "n = {n}: factor");
        let mut invc = DMatrix::zeros(n, n);
        cholesky_inverse(MatRef::from(&lc), MatMut::from(&mut invc)).unwrap();
        assert_eq!(invc, inv, "n = {n}: inverse");
        let mut xc = rhs.clone();
        cholesky_solve_in_place(MatRef::from(&lc), MatMut::from(&mut xc)).unwrap();
        assert_eq!(xc, x, "n = {n}: solve");
        let mut bad = -DMatrix::<f64>::identity(2, 2);
        assert!(cholesky_in_place(MatMut::from(&mut bad), 0.0).is_err());
    }

    #[test]
    fn short_slices_are_rejected() {
        let v = [0.0; 5];
        assert!(MatRef::new(&v, 2, 3, 2).is_err());
        assert!(MatRef::new(&v, 2, 3, 1).is_err());
        assert!(MatRef::new(&v, 1, 3, 2).is_ok());
    }
}
