//! The projection of the task forces onto the levels' directions, `τ_i^p` (5).

use super::batched::{block_diagonal_dots, block_diagonal_product};
use super::Hierarchy;

use crate::error::Result;
use nalgebra::DMatrix;
use strata_linalg::strided::{gemm, MatMut, MatRef};
use strata_linalg::Op;

impl Hierarchy {
    /// Where the controller writes the task force `F_i` of level `i` (`m_i` entries)
    /// before [`Hierarchy::project_forces`].
    pub(crate) fn force_slot(&mut self, i: usize) -> &mut [f64] {
        let (m, ld) = (self.levels[i].m, self.f_all.nrows());
        &mut self.f_all.as_mut_slice()[i * ld..i * ld + m]
    }

    /// The projected torques `τ_i^p = J̄_iᵀ Z_i J_iᵀ F_i = M X_iᵀ Z_i J_iᵀ F_i` (5) of all
    /// task levels at once: `S = [J_iᵀ F_i]`, `r_i = Z_i s_i`, `T_i = X_iᵀ r_i`, then
    /// `M T` (column i is `τ_i^p`, see [`Hierarchy::projected`]); level 1 takes
    /// `τ_1^p = J_1ᵀ F_1`.
    pub(crate) fn project_forces(&mut self, m: &DMatrix<f64>) -> Result<()> {
        let n = self.n;
        let r = self.levels.len();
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
        )?;
        // Level 1 has no higher level: τ_1^p = J_1ᵀ F_1 (5). The projected form equals it
        // when level 1 keeps all its rows; when it drops some (a singularity), the
        // projection would discard their force while their velocity w_1 ≠ 0 still
        // changes V_1, so q̇ᵀτ_1^p = ẋ_1ᵀF_1 holds only with the unprojected torque.
        let (s0, p0) = (
            &self.s_all.as_slice()[..n],
            &mut self.p_all.as_mut_slice()[..n],
        );
        p0.copy_from_slice(s0);
        Ok(())
    }

    /// `τ_i^p` of task level `i` from the last [`Hierarchy::project_forces`].
    pub(crate) fn projected(&self, i: usize) -> &[f64] {
        &self.p_all.as_slice()[i * self.n..(i + 1) * self.n]
    }
}
