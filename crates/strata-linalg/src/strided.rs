//! Fast kernels on column-major slices with a leading dimension (BLAS layout).
//!
//! The generic kernels of [`blas`](crate::blas) and [`cholesky`](crate::cholesky) accept
//! any nalgebra storage and index element by element; that is flexible but leaves every
//! access bounds-checked and the inner loops scalar. A controller step is dominated by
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
//! use strata_linalg::Op;
//! let a = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
//! let mut c = DMatrix::zeros(4, 4); // a bigger buffer; use its top-left 2 × 2 block
//! gemm(1.0, MatRef::from(&a), Op::T, MatRef::from(&a), Op::N, 0.0,
//!      MatMut::from(&mut c).block(0, 0, 2, 2)).unwrap(); // aᵀ a
//! assert_eq!(c.view((0, 0), (2, 2)), a.transpose() * &a);
//! ```

use nalgebra::{DMatrix, DVector};

use crate::blas::Op;
use crate::error::{LinalgError, Result};
use crate::util::ensure;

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

/// `Σ x_i y_i` over two equally long slices, in four independent partial sums (so the
/// loop vectorises; the rounding differs from a left-to-right sum only in the last bits).
#[inline]
pub fn dot(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (xc, xr) = x[..n].as_chunks::<4>();
    let (yc, yr) = y[..n].as_chunks::<4>();
    let mut s = [0.0; 4];
    for (a, b) in xc.iter().zip(yc) {
        for t in 0..4 {
            s[t] += a[t] * b[t];
        }
    }
    let mut t = (s[0] + s[2]) + (s[1] + s[3]);
    for (a, b) in xr.iter().zip(yr) {
        t += a * b;
    }
    t
}

/// `y ← y + α x` over two equally long slices.
#[inline]
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    let n = x.len().min(y.len());
    let (xc, xr) = x[..n].as_chunks::<4>();
    let (yc, yr) = y[..n].as_chunks_mut::<4>();
    for (a, b) in xc.iter().zip(yc) {
        for t in 0..4 {
            b[t] += alpha * a[t];
        }
    }
    for (a, b) in xr.iter().zip(yr) {
        *b += alpha * a;
    }
}

/// `y ← y + α₀ x₀ + α₁ x₁` over equally long slices (one pass over `y` for two updates).
#[inline]
pub fn axpy2(a0: f64, x0: &[f64], a1: f64, x1: &[f64], y: &mut [f64]) {
    let n = x0.len().min(x1.len()).min(y.len());
    let (x0c, x0r) = x0[..n].as_chunks::<4>();
    let (x1c, x1r) = x1[..n].as_chunks::<4>();
    let (yc, yr) = y[..n].as_chunks_mut::<4>();
    for ((u, v), b) in x0c.iter().zip(x1c).zip(yc) {
        for t in 0..4 {
            b[t] += a0 * u[t] + a1 * v[t];
        }
    }
    for ((u, v), b) in x0r.iter().zip(x1r).zip(yr) {
        *b += a0 * u + a1 * v;
    }
}

/// Calls `$sized::<N>(args)` with the compile-time size `N = $n` for `2 ≤ n ≤ 8`, else
/// evaluates `$fallback`. The sized variants are meant to be the same `#[inline(always)]`
/// loops as the fallback with a constant bound, so the compiler unrolls them: at the
/// sizes of common robots, loop control over a runtime `n` costs several times the
/// arithmetic. (Exported for the decoupling kernels of `strata-control`.)
#[macro_export]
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

/// Calls `$kernel::<R>(args)` with the const block height `R = $h ∈ 1..=7` (nothing for
/// 0): the rows left below the blocks of 8, in one block of their exact height.
macro_rules! by_height {
    ($h:expr, $kernel:ident($($arg:expr),*)) => {
        match $h {
            1 => $kernel::<1>($($arg),*),
            2 => $kernel::<2>($($arg),*),
            3 => $kernel::<3>($($arg),*),
            4 => $kernel::<4>($($arg),*),
            5 => $kernel::<5>($($arg),*),
            6 => $kernel::<6>($($arg),*),
            7 => $kernel::<7>($($arg),*),
            _ => {}
        }
    };
}

/// `c ← α op(a) op(b) + β c` on strided blocks (the fast counterpart of
/// [`blas::gemm`](crate::blas::gemm)). With `β = 0`, `c` is not read.
///
/// Errors: `DimensionMismatch` (then `c` is untouched). No allocation; the work is
/// `m·n·k` multiply-adds in contiguous inner loops.
#[inline]
pub fn gemm(
    alpha: f64,
    a: MatRef<'_>,
    op_a: Op,
    b: MatRef<'_>,
    op_b: Op,
    beta: f64,
    c: MatMut<'_>,
) -> Result<()> {
    // A single output entry (the products of one-dimensional task levels: `K e`, `D ẋ`,
    // `J q̇` for a scalar task) at the call site: a call into the blocked kernel costs
    // several times such a dot product.
    if c.nrows == 1 && c.ncols == 1 {
        let k = match op_a {
            Op::N => a.ncols,
            Op::T => a.nrows,
        };
        let kb = match op_b {
            Op::N => b.nrows,
            Op::T => b.ncols,
        };
        // (Longer sums go to the kernels, whose split accumulators shorten the chain.)
        if k == kb && k <= 8 {
            // Entry l of op(a)'s single row and of op(b)'s single column.
            let (sa, sb) = (
                if op_a == Op::N { a.ld } else { 1 },
                if op_b == Op::N { 1 } else { b.ld },
            );
            let mut acc = 0.0;
            for l in 0..k {
                acc += a.data[l * sa] * b.data[l * sb];
            }
            let c = c.data;
            store(&mut c[0], alpha, acc, beta);
            return Ok(());
        }
    }
    gemm_blocked(alpha, a, op_a, b, op_b, beta, c)
}

/// [`gemm`] beyond a single entry.
#[inline(never)]
fn gemm_blocked(
    alpha: f64,
    a: MatRef<'_>,
    op_a: Op,
    b: MatRef<'_>,
    op_b: Op,
    beta: f64,
    mut c: MatMut<'_>,
) -> Result<()> {
    let (m, k) = match op_a {
        Op::N => (a.nrows, a.ncols),
        Op::T => (a.ncols, a.nrows),
    };
    let (k2, n) = match op_b {
        Op::N => (b.nrows, b.ncols),
        Op::T => (b.ncols, b.nrows),
    };
    if k != k2 {
        return Err(LinalgError::DimensionMismatch {
            what: "strided gemm: inner dimensions differ",
        });
    }
    ensure(c.nrows == m && c.ncols == n, "strided gemm: output shape")?;
    if m == 0 || n == 0 {
        return Ok(());
    }
    if op_a == Op::N && op_b == Op::N && m == k {
        // A square `a` of a small robot's size (M, C, M⁻¹, the projectors) times any
        // number of columns: the whole column in registers, every loop unrolled.
        by_size!(
            m,
            gemm_square(alpha, a, b, beta, &mut c),
            gemm_general(alpha, a, op_a, b, op_b, beta, &mut c, m, k, n)
        );
        return Ok(());
    }
    gemm_general(alpha, a, op_a, b, op_b, beta, &mut c, m, k, n);
    Ok(())
}

/// Columns of `c = α a b + β c` for a square `a` of compile-time size `N`.
#[inline(never)]
fn gemm_square<const N: usize>(
    alpha: f64,
    a: MatRef<'_>,
    b: MatRef<'_>,
    beta: f64,
    c: &mut MatMut<'_>,
) {
    if a.ld == N && a.data.len() >= N * N {
        // A whole matrix (the usual case): constant indices into `a`, no bounds checks.
        let a = MatRef {
            data: &a.data[..N * N],
            ld: N,
            ..a
        };
        gemm_square_columns::<N>(alpha, a, b, beta, c)
    } else {
        gemm_square_columns::<N>(alpha, a, b, beta, c)
    }
}

/// [`gemm_square`]'s columns, with `a`'s stride as chosen there.
#[inline(always)]
fn gemm_square_columns<const N: usize>(
    alpha: f64,
    a: MatRef<'_>,
    b: MatRef<'_>,
    beta: f64,
    c: &mut MatMut<'_>,
) {
    let lda = a.ld;
    for j in 0..c.ncols {
        let bj: &[f64; N] = b.data[j * b.ld..j * b.ld + N]
            .try_into()
            .expect("N entries");
        let mut acc = [0.0; N];
        for (l, &x) in bj.iter().enumerate() {
            let al: &[f64; N] = a.data[l * lda..l * lda + N].try_into().expect("N entries");
            for t in 0..N {
                acc[t] += al[t] * x;
            }
        }
        store_block(c, 0, j, alpha, beta, &acc);
    }
}

/// [`gemm_blocked`] after the checks, for any shape.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn gemm_general(
    alpha: f64,
    a: MatRef<'_>,
    op_a: Op,
    b: MatRef<'_>,
    op_b: Op,
    beta: f64,
    c: &mut MatMut<'_>,
    m: usize,
    k: usize,
    n: usize,
) {
    if n == 1 && op_b == Op::N {
        // Matrix–vector products, the most frequent call in a control step: lean paths
        // without the column-pair machinery.
        let x = &b.data[..k];
        match op_a {
            Op::N => {
                let mut r0 = 0;
                while r0 + 8 <= m {
                    gemv_block::<8>(alpha, a, x, beta, c, r0);
                    r0 += 8;
                }
                by_height!(m - r0, gemv_block(alpha, a, x, beta, c, r0));
            }
            Op::T => {
                for (i, yi) in c.data[..m].iter_mut().enumerate() {
                    store(yi, alpha, dot(a.col(i), x), beta);
                }
            }
        }
        return;
    }
    match (op_a, op_b) {
        (Op::N, _) => {
            // Rows in register blocks of 8, the remainder in one block of its exact
            // height: small products (the common case in a control step) take one pass.
            let mut r0 = 0;
            while r0 + 8 <= m {
                gemm_block::<8>(alpha, a, b, op_b, beta, c, k, r0);
                r0 += 8;
            }
            by_height!(m - r0, gemm_block(alpha, a, b, op_b, beta, c, k, r0));
        }
        (Op::T, _) => gemm_dots(alpha, a, b, op_b, beta, c),
    }
}

/// Rows `r0..r0 + R` of the single column `c = α a x + β c`.
#[inline]
fn gemv_block<const R: usize>(
    alpha: f64,
    a: MatRef<'_>,
    x: &[f64],
    beta: f64,
    c: &mut MatMut<'_>,
    r0: usize,
) {
    let mut acc = [0.0; R];
    let mut off = r0;
    for &xl in x {
        let al: &[f64; R] = a.data[off..off + R].try_into().expect("block of R rows");
        for t in 0..R {
            acc[t] += al[t] * xl;
        }
        off += a.ld;
    }
    store_block(c, r0, 0, alpha, beta, &acc);
}

#[inline(always)]
fn store(cij: &mut f64, alpha: f64, s: f64, beta: f64) {
    *cij = if beta == 0.0 {
        alpha * s
    } else {
        alpha * s + beta * *cij
    };
}

/// Rows `r0..r0 + R` of `c = α a op(b) + β c`, accumulated in registers over the
/// contiguous `R`-row pieces of the columns of `a`, two columns of `c` at a time (each
/// piece of `a` is loaded once for both).
#[inline]
#[allow(clippy::too_many_arguments)]
fn gemm_block<const R: usize>(
    alpha: f64,
    a: MatRef<'_>,
    b: MatRef<'_>,
    op_b: Op,
    beta: f64,
    c: &mut MatMut<'_>,
    k: usize,
    r0: usize,
) {
    let n = c.ncols;
    let mut j = 0;
    // Rows r0..r0 + R of column l of a start at r0 + l · ld. (Explicit offsets rather than
    // `chunks(ld)`, whose length needs an integer division per call.)
    if op_b == Op::N {
        while j + 2 <= n {
            let (mut acc0, mut acc1) = ([0.0; R], [0.0; R]);
            let b0 = &b.data[j * b.ld..j * b.ld + k];
            let b1 = &b.data[(j + 1) * b.ld..(j + 1) * b.ld + k];
            for (l, (&x0, &x1)) in b0.iter().zip(b1).enumerate() {
                let off = r0 + l * a.ld;
                let al: &[f64; R] = a.data[off..off + R].try_into().expect("block of R rows");
                for t in 0..R {
                    acc0[t] += al[t] * x0;
                    acc1[t] += al[t] * x1;
                }
            }
            store_block(c, r0, j, alpha, beta, &acc0);
            store_block(c, r0, j + 1, alpha, beta, &acc1);
            j += 2;
        }
    }
    while j < n {
        let mut acc = [0.0; R];
        for l in 0..k {
            let blj = match op_b {
                Op::N => b.data[l + j * b.ld],
                Op::T => b.data[j + l * b.ld],
            };
            let off = r0 + l * a.ld;
            let al: &[f64; R] = a.data[off..off + R].try_into().expect("block of R rows");
            for t in 0..R {
                acc[t] += al[t] * blj;
            }
        }
        store_block(c, r0, j, alpha, beta, &acc);
        j += 1;
    }
}

#[inline(always)]
fn store_block<const R: usize>(
    c: &mut MatMut<'_>,
    r0: usize,
    j: usize,
    alpha: f64,
    beta: f64,
    acc: &[f64; R],
) {
    let start = r0 + j * c.ld;
    let cj: &mut [f64; R] = (&mut c.data[start..start + R])
        .try_into()
        .expect("block of R rows");
    if beta == 0.0 {
        for t in 0..R {
            cj[t] = alpha * acc[t];
        }
    } else {
        for t in 0..R {
            cj[t] = alpha * acc[t] + beta * cj[t];
        }
    }
}

/// `(x·y0, x·y1)`, loading `x` once (four partial sums each).
#[inline]
fn dot2(x: &[f64], y0: &[f64], y1: &[f64]) -> (f64, f64) {
    let n = x.len().min(y0.len()).min(y1.len());
    let (xc, xr) = x[..n].as_chunks::<4>();
    let (y0c, y0r) = y0[..n].as_chunks::<4>();
    let (y1c, y1r) = y1[..n].as_chunks::<4>();
    let (mut s0, mut s1) = ([0.0; 4], [0.0; 4]);
    for ((a, b0), b1) in xc.iter().zip(y0c).zip(y1c) {
        for t in 0..4 {
            s0[t] += a[t] * b0[t];
            s1[t] += a[t] * b1[t];
        }
    }
    let mut t0 = (s0[0] + s0[2]) + (s0[1] + s0[3]);
    let mut t1 = (s1[0] + s1[2]) + (s1[1] + s1[3]);
    for ((a, b0), b1) in xr.iter().zip(y0r).zip(y1r) {
        t0 += a * b0;
        t1 += a * b1;
    }
    (t0, t1)
}

/// The four dots `(x0·y0, x1·y0, x0·y1, x1·y1)` in one pass (two-lane partial sums):
/// each loaded piece serves two dots, and the reductions are shared by four outputs,
/// which is what dominates on the short (n ≲ 20) columns of a controller.
#[inline]
fn dot2x2(x0: &[f64], x1: &[f64], y0: &[f64], y1: &[f64]) -> [f64; 4] {
    let n = x0.len().min(x1.len()).min(y0.len()).min(y1.len());
    let (x0c, x0r) = x0[..n].as_chunks::<2>();
    let (x1c, x1r) = x1[..n].as_chunks::<2>();
    let (y0c, y0r) = y0[..n].as_chunks::<2>();
    let (y1c, y1r) = y1[..n].as_chunks::<2>();
    let mut s = [[0.0; 2]; 4];
    for (((a0, a1), b0), b1) in x0c.iter().zip(x1c).zip(y0c).zip(y1c) {
        for t in 0..2 {
            s[0][t] += a0[t] * b0[t];
            s[1][t] += a1[t] * b0[t];
            s[2][t] += a0[t] * b1[t];
            s[3][t] += a1[t] * b1[t];
        }
    }
    let mut r = [
        s[0][0] + s[0][1],
        s[1][0] + s[1][1],
        s[2][0] + s[2][1],
        s[3][0] + s[3][1],
    ];
    if let ([a0], [a1], [b0], [b1]) = (x0r, x1r, y0r, y1r) {
        r[0] += a0 * b0;
        r[1] += a1 * b0;
        r[2] += a0 * b1;
        r[3] += a1 * b1;
    }
    r
}

/// `c = α aᵀ op(b) + β c`: each entry a dot of a contiguous column of `a` (with
/// `op(b) = b`, two columns of `b` per pass over a column of `a`).
#[inline]
fn gemm_dots(alpha: f64, a: MatRef<'_>, b: MatRef<'_>, op_b: Op, beta: f64, c: &mut MatMut<'_>) {
    let n = c.ncols;
    let mut j = 0;
    if op_b == Op::N {
        let m = c.nrows;
        while j + 2 <= n {
            let (b0, b1) = (b.col(j), b.col(j + 1));
            let mut i = 0;
            while i + 2 <= m {
                let s = dot2x2(a.col(i), a.col(i + 1), b0, b1);
                store(c.at_mut(i, j), alpha, s[0], beta);
                store(c.at_mut(i + 1, j), alpha, s[1], beta);
                store(c.at_mut(i, j + 1), alpha, s[2], beta);
                store(c.at_mut(i + 1, j + 1), alpha, s[3], beta);
                i += 2;
            }
            if i < m {
                let (s0, s1) = dot2(a.col(i), b0, b1);
                store(c.at_mut(i, j), alpha, s0, beta);
                store(c.at_mut(i, j + 1), alpha, s1, beta);
            }
            j += 2;
        }
    }
    while j < n {
        for i in 0..c.nrows {
            let ai = a.col(i);
            let s = match op_b {
                Op::N => dot(ai, b.col(j)),
                Op::T => {
                    let mut s = 0.0;
                    for (l, al) in ai.iter().enumerate() {
                        s += al * b.data[j + l * b.ld];
                    }
                    s
                }
            };
            store(c.at_mut(i, j), alpha, s, beta);
        }
        j += 1;
    }
}

/// `c ← α aᵀ b` for a product known to be symmetric (`aᵀ b = bᵀ a`, e.g. `b = a` or
/// `b = S a` with `S` symmetric): only the lower triangle is computed (half the dots),
/// then mirrored, so `c` is exactly symmetric. `a`, `b` are `k × m`, `c` is `m × m`.
pub fn gemm_tn_symmetric(
    alpha: f64,
    a: MatRef<'_>,
    b: MatRef<'_>,
    mut c: MatMut<'_>,
) -> Result<()> {
    let m = a.ncols;
    ensure(
        b.ncols == m && b.nrows == a.nrows && c.nrows == m && c.ncols == m,
        "symmetric gemm: shapes",
    )?;
    if m == 1 {
        // (The Gram "matrix" of a scalar task.)
        *c.at_mut(0, 0) = alpha * dot(a.col(0), b.col(0));
        return Ok(());
    }
    // Lower triangle in 2 × 2 blocks of dots (columns j, j + 1; rows i, i + 1 ≥ j): on a
    // diagonal block the entry above the diagonal is computed and dropped.
    let mut j = 0;
    while j + 2 <= m {
        let (b0, b1) = (b.col(j), b.col(j + 1));
        let mut i = j;
        while i + 2 <= m {
            let s = dot2x2(a.col(i), a.col(i + 1), b0, b1);
            *c.at_mut(i, j) = alpha * s[0];
            *c.at_mut(i + 1, j) = alpha * s[1];
            if i > j {
                *c.at_mut(i, j + 1) = alpha * s[2];
            }
            *c.at_mut(i + 1, j + 1) = alpha * s[3];
            i += 2;
        }
        if i < m {
            let (s0, s1) = dot2(a.col(i), b0, b1);
            *c.at_mut(i, j) = alpha * s0;
            *c.at_mut(i, j + 1) = alpha * s1;
        }
        j += 2;
    }
    if j < m {
        *c.at_mut(j, j) = alpha * dot(a.col(j), b.col(j));
    }
    for j in 0..m {
        for i in j + 1..m {
            let v = c.at(i, j);
            *c.at_mut(j, i) = v;
        }
    }
    Ok(())
}

/// `c ← α a aᵀ + β c` for the lower triangle, mirrored to the upper one (so `c` is
/// exactly symmetric). `a` is `m × k`, `c` is `m × m`.
pub fn syrk_lower(alpha: f64, a: MatRef<'_>, beta: f64, mut c: MatMut<'_>) -> Result<()> {
    let m = a.nrows;
    ensure(c.nrows == m && c.ncols == m, "syrk: output shape")?;
    for j in 0..m {
        for i in j..m {
            let mut s = 0.0;
            for l in 0..a.ncols {
                s += a.data[i + l * a.ld] * a.data[j + l * a.ld];
            }
            let v = if beta == 0.0 {
                alpha * s
            } else {
                alpha * s + beta * c.at(i, j)
            };
            *c.at_mut(i, j) = v;
            *c.at_mut(j, i) = v;
        }
    }
    Ok(())
}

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

    fn rnd(r: usize, c: usize, seed: u64) -> DMatrix<f64> {
        let mut s = seed;
        DMatrix::from_fn(r, c, |_, _| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        })
    }

    #[test]
    fn right_cholesky_solve_matches_the_inverse() {
        // Row counts 2..=8 take the unrolled kernel, the others the loops; the block sits
        // inside a larger matrix (padded leading dimension).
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
    fn square_products_at_every_unrolled_size() {
        // `a` square (2..=8 take the unrolled kernel, 9 the general one), stored with a
        // leading dimension larger than its rows; β = 0 and β ≠ 0.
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
                    // A whole contiguous `a` (constant indices): the same bits.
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
        // Every compile-time size of `by_size!` (2..=8) and the runtime loops on both sides.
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
        // Whole contiguous matrices take the constant-index forms: bit for bit the same.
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
