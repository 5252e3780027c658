//! Products on strided blocks: `dot`/`axpy`, register-blocked `gemm` for every
//! transpose combination, the symmetric `aᵀ b` and `syrk`.

use super::{MatMut, MatRef, Op};
use crate::error::{LinalgError, Result};
use crate::util::ensure;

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

/// `c ← α op(a) op(b) + β c` on strided blocks. With `β = 0`, `c` is not read.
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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// The compile-time-size square product (n = 2..=8) gives bit for bit the general
    /// kernel's result, for whole and padded storage and β = 0 or not.
    #[test]
    fn sized_square_product_equals_the_general_kernel() {
        for n in 2..=8 {
            for cols in [1, 3] {
                let a = DMatrix::from_fn(n, n, |i, j| ((i * 5 + j) % 7) as f64 - 2.5);
                let b = DMatrix::from_fn(n, cols, |i, j| (i as f64 - j as f64) * 0.3);
                let c0 = DMatrix::from_fn(n, cols, |i, j| (i * j) as f64 * 0.1);
                let mut padded = DMatrix::zeros(n + 2, n);
                padded.rows_mut(0, n).copy_from(&a);
                for beta in [0.0, 0.5] {
                    let mut sized = c0.clone();
                    gemm(
                        1.5,
                        MatRef::from(&a),
                        Op::N,
                        MatRef::from(&b),
                        Op::N,
                        beta,
                        MatMut::from(&mut sized),
                    )
                    .unwrap();
                    let mut strided = c0.clone();
                    let ap = MatRef::from(&padded).top(n);
                    gemm(
                        1.5,
                        ap,
                        Op::N,
                        MatRef::from(&b),
                        Op::N,
                        beta,
                        MatMut::from(&mut strided),
                    )
                    .unwrap();
                    let mut general = c0.clone();
                    let mut cm = MatMut::from(&mut general);
                    gemm_general(
                        1.5,
                        MatRef::from(&a),
                        Op::N,
                        MatRef::from(&b),
                        Op::N,
                        beta,
                        &mut cm,
                        n,
                        n,
                        cols,
                    );
                    assert_eq!(sized, general, "n = {n}, cols = {cols}, β = {beta}");
                    assert_eq!(
                        strided, general,
                        "padded, n = {n}, cols = {cols}, β = {beta}"
                    );
                }
            }
        }
    }
}
