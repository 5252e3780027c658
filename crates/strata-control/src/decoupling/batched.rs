//! The coupling velocities `u_i = Ż_iᵀ v_i` of all levels at once, from the block-LDL
//! factor of the stacked kept rows (the module doc of [`super`], *Batched*), without
//! forming any `Ż_i`.

use super::{Hierarchy, LevelDecoupling};

use crate::error::Result;
use nalgebra::DMatrix;
use strata_linalg::strided::{gemm, MatMut, MatRef};
use strata_linalg::Op;

/// The bases of the levels computed so far, side by side (`n × K`, `K = Σ_j k_j ≤ n`), so
/// that a level's coupling to all higher levels is a handful of larger products instead
/// of a loop over the levels.
#[derive(Clone, Debug)]
pub(crate) struct Stack {
    pub(crate) zt: DMatrix<f64>,
    pub(crate) zdt: DMatrix<f64>,
    pub(crate) xt: DMatrix<f64>,
    /// Kept rows `J_pᵀ`, `J̇_pᵀ` (zero columns where `J̇ = 0`) and `Ĵ_dᵀ` of the stacked
    /// levels.
    pub(crate) jpt: DMatrix<f64>,
    pub(crate) jpdt: DMatrix<f64>,
    pub(crate) jdhat: DMatrix<f64>,
    /// Whether any stacked level has `J̇_p ≠ 0` / `Ĵ_d ≠ 0`.
    pub(crate) jpd_any: bool,
    pub(crate) jd_any: bool,
    /// Column offset and rank of every stacked level (`Uᵀ` blocks in the levels).
    pub(crate) offsets: Vec<(usize, usize)>,
    /// What this step stacks besides `Zᵀ`, `Xᵀ`: `Żᵀ` (per-level `Ż`) and `J_pᵀ`, `J̇_pᵀ`,
    /// `Ĵ_dᵀ` (batched coupling velocities).
    pub(crate) form_zdot: bool,
    pub(crate) batched: bool,
    pub(crate) k: usize,
}

impl Stack {
    /// Workspace for `n` joints and `levels` task levels (plus the residual level).
    pub(crate) fn new(n: usize, levels: usize) -> Self {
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

    pub(crate) fn clear(&mut self, form_zdot: bool, batched: bool) {
        self.k = 0;
        self.jpd_any = false;
        self.jd_any = false;
        self.offsets.clear();
        self.form_zdot = form_zdot;
        self.batched = batched;
    }

    /// Appends a level.
    pub(crate) fn push(&mut self, lvl: &LevelDecoupling) {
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

    pub(crate) fn push_batched(&mut self, lvl: &LevelDecoupling, cols: std::ops::Range<usize>) {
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

    pub(crate) fn zt_ref(&self) -> MatRef<'_> {
        MatRef::from(&self.zt).left(self.k)
    }

    pub(crate) fn xt_ref(&self) -> MatRef<'_> {
        MatRef::from(&self.xt).left(self.k)
    }

    pub(crate) fn jdhat_ref(&self) -> MatRef<'_> {
        MatRef::from(&self.jdhat).left(self.k)
    }
}

/// `out = A V` for `V` (`K × L`) block diagonal: column `i` of `out` (`n × L`,
/// contiguous columns) is `Σ_c v[c] a_c` over the columns `c` of block `i` of `a`
/// (`n × K`, contiguous columns, blocks at `offsets`), i.e. `A_i v_i`. (A dense product
/// with the zero blocks of `V` would do `L` times the work; for the per-level shares
/// `Z_iᵀ v_i` that is most of it.)
pub(crate) fn block_diagonal_product(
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
pub(crate) fn block_diagonal_dots(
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

impl Hierarchy {
    /// `U = Żᵀ V` (column i: `u_i = Ż_iᵀ v_i`) without forming any `Ż_i`, from the
    /// block-LDL factor `J_p M⁻¹ J_pᵀ = U Λ Uᵀ` of all kept rows (see the module doc):
    /// column i is `M⁻¹ (J̇_pᵀ w − Ṁ M⁻¹ J_pᵀ w) − Xᵀ g`, with `w = U⁻ᵀ V_i` and `g` the
    /// blocks `j < i` of `Z (Ĵ_dᵀ v_i − Ṁ q̇_i) + Ĵ_d q̇_i` (`q̇_i = Z_iᵀ v_i`, already in
    /// `qd_all`).
    pub(crate) fn coupling_velocities(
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
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The block-diagonal product and dots equal the sums they stand for, for blocks of
    /// zero, one and several columns.
    #[test]
    pub(crate) fn block_diagonal_kernels() {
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
            let mut out = vec![1.0; n * nl];
            block_diagonal_product(n, &a, &offsets, &v, &mut out);
            let mut r = vec![1.0; kk];
            block_diagonal_dots(n, &a, &offsets, &t, &mut r);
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
}
