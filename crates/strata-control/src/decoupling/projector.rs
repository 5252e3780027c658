//! The explicit projector `N_i` and its derivative `Ṅ_i` of the per-level recursion.

use super::LevelDecoupling;

use crate::error::Result;
use nalgebra::DMatrix;
use strata_linalg::strided::{gemm, MatMut, MatRef};
use strata_linalg::Op;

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
pub(crate) struct Projector {
    pub(crate) n: DMatrix<f64>,
    pub(crate) ndot: DMatrix<f64>,
    /// `B` (`n × k`), and `Ṁ M⁻¹` at the start.
    pub(crate) b: DMatrix<f64>,
}

impl Projector {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            n: DMatrix::zeros(n, n),
            ndot: DMatrix::zeros(n, n),
            b: DMatrix::zeros(n, n),
        }
    }

    /// `N_1 = M⁻¹`, `Ṅ_1 = −M⁻¹ Ṁ M⁻¹`.
    pub(crate) fn start(&mut self, minv: MatRef<'_>, mdot: MatRef<'_>) -> Result<()> {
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
    pub(crate) fn remove(&mut self, lvl: &LevelDecoupling, k: usize) -> Result<()> {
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
/// `Ṅ_c −= x_c b + b_c x`) on column-major `n × n` storage, `n = z.len()`.
pub(crate) fn remove_rank_one(
    nm: &mut [f64],
    ndm: &mut [f64],
    z: &[f64],
    x: &[f64],
    y: &[f64],
    h: f64,
) {
    let n = z.len();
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The projector update computes `N −= z xᵀ`, `Ṅ −= b xᵀ + x bᵀ` with `b = y − h x`.
    #[test]
    pub(crate) fn projector_update() {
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
