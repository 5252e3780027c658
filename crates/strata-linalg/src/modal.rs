//! Modal damping design for a real-time loop, from the stiffness's Cholesky factor and the
//! *inverse* inertia.
//!
//! The modal ("double diagonalization") damping with ratio `ζ` in every mode of the
//! stiffness `K` and the inertia `Λ` is `D = 2 ζ (Λ # K)`, the matrix geometric mean:
//! with `K = R Rᵀ` (Cholesky) and `Φ = Λ⁻¹`,
//!
//! `B = Rᵀ Φ R = U S Uᵀ` (the modal frequencies are `ω_j² = s_j`),
//! `D = 2 ζ R U S^{-1/2} Uᵀ Rᵀ`.
//!
//! (Check in one dimension: `2 ζ √k (1/(k/λ))^{1/2} √k = 2 ζ √(k λ)`.) This form suits a
//! hierarchical controller: `Φ = J M⁻¹ Jᵀ` is what the decoupling computes anyway, `R` is
//! constant between stiffness changes, and no `Λ = Φ⁻¹` or generalized eigenproblem is
//! formed. The eigenvectors `U` of the previous call warm-start the next one: `UᵀBU` is
//! nearly diagonal when `B` moved little.
//!
//! # Bounded cost: tracking
//! A cold design (the first, or after [`ModalDamping::reset`] or a stiffness change) runs
//! cyclic Jacobi to [`MODAL_TOL`]. A warm design runs at most [`TRACKING_SWEEPS`] sweep(s)
//! (configurable), so a control step costs the same every cycle. Jacobi converges
//! quadratically, so when `B` changes by a relative `δ` per call the off-diagonal left
//! after the sweep settles at `O(δ²)` for well-separated modes; nearly equal modes (the
//! two arms of a symmetric robot) are mixed less accurately, but `D` hardly depends on
//! how such modes are split. Measured on a 17-DOF upper body moving at 0.6–1.3 rad/s per
//! joint at 1 kHz (`strata-control/tests/damping_design.rs`): `D` within `5·10⁻⁵`
//! (relative) of the exact design; it converges further whenever the motion slows.
//! Whatever the residual, `D = T Tᵀ` with `T = R U diag(g)` of full rank, so `D` is
//! always symmetric positive definite — the passivity arguments only need that.
//! [`ModalDamping::last_residual`] reports the relative off-diagonal of each design.
//!
//! Singular `Φ` (a task at a kinematic singularity, where the task-space inertia is
//! unbounded) would give unbounded damping; the modal frequencies are floored at
//! `MODAL_FLOOR · max_j s_j`, which bounds `‖D‖` by `2 ζ ‖R‖² / sqrt(MODAL_FLOOR · s_max)`.
//!
//! ```
//! use nalgebra::DMatrix;
//! use strata_linalg::modal::ModalDamping;
//! use strata_linalg::strided::{MatMut, MatRef};
//! let k = DMatrix::from_element(1, 1, 400.0);
//! let phi = DMatrix::from_element(1, 1, 1.0 / 2.5); // Λ = 2.5
//! let mut design = ModalDamping::new(&k).unwrap();
//! let mut d = DMatrix::zeros(1, 1);
//! design.design(MatRef::from(&phi), 0.7, MatMut::from(&mut d)).unwrap();
//! assert!((d[(0, 0)] - 2.0 * 0.7 * (400.0f64 * 2.5).sqrt()).abs() < 1e-12);
//! ```

use nalgebra::DMatrix;

use crate::eigen::{jacobi_sweeps, JACOBI_MAX_SWEEPS};
use crate::error::{LinalgError, Result};
use crate::strided::{self, MatMut, MatRef};
use crate::util::ensure;

/// Relative off-diagonal tolerance of the warm-started Jacobi iteration:
/// `‖offdiag(UᵀBU)‖_F ≤ MODAL_TOL · ‖B‖_F`. The damping ratio of every mode is then
/// exact to about this relative accuracy.
pub const MODAL_TOL: f64 = 1e-10;

/// Jacobi sweeps per warm design (see the module doc).
pub const TRACKING_SWEEPS: usize = 1;

/// Floor on the modal frequencies squared, relative to the largest (see the module doc).
pub const MODAL_FLOOR: f64 = 1e-12;

/// Number of designs after which the warm-start eigenvectors are re-orthonormalised
/// (rotations keep them orthonormal to rounding; this bounds the drift over long runs).
pub const REORTHONORMALIZE_EVERY: u32 = 1000;

/// Workspace and state of the design for one stiffness (`m × m`).
#[derive(Clone, Debug)]
pub struct ModalDamping {
    m: usize,
    /// Lower Cholesky factor of `K`.
    r: DMatrix<f64>,
    /// Whether `R` is diagonal (then `RᵀΦR` and `R U` are scalings).
    r_diagonal: bool,
    b: Vec<f64>,
    u: Vec<f64>,
    t: Vec<f64>,
    warm: bool,
    designs: u32,
    sweeps: usize,
    warm_sweeps: usize,
    residual: f64,
}

impl ModalDamping {
    /// Design for the symmetric positive definite stiffness `k`.
    ///
    /// Errors: `DimensionMismatch` if `k` is not square, `NonFinite`, or
    /// `NotPositiveDefinite` if `k` is not symmetric positive definite.
    pub fn new(k: &DMatrix<f64>) -> Result<Self> {
        let m = k.nrows();
        let mut s = Self {
            m,
            r: DMatrix::zeros(m, m),
            r_diagonal: true,
            b: vec![0.0; m * m],
            u: vec![0.0; m * m],
            t: vec![0.0; m * m],
            warm: false,
            designs: 0,
            sweeps: 0,
            warm_sweeps: TRACKING_SWEEPS,
            residual: 0.0,
        };
        s.set_stiffness(k)?;
        Ok(s)
    }

    /// Changes the stiffness (same dimension). Errors as [`ModalDamping::new`].
    pub fn set_stiffness(&mut self, k: &DMatrix<f64>) -> Result<()> {
        let m = self.m;
        ensure(
            k.nrows() == m && k.ncols() == m,
            "modal damping: stiffness must be m x m",
        )?;
        if !k.iter().all(|x| x.is_finite()) {
            return Err(LinalgError::NonFinite);
        }
        for c in 0..m {
            for r in c + 1..m {
                let tol = 1e-12 * (k[(r, c)].abs() + k[(c, r)].abs()).max(f64::MIN_POSITIVE);
                if (k[(r, c)] - k[(c, r)]).abs() > tol {
                    return Err(LinalgError::InvalidArgument {
                        what: "modal damping: stiffness must be symmetric",
                    });
                }
            }
        }
        let mut r = k.clone();
        let scale = (0..m).map(|i| k[(i, i)].abs()).fold(0.0, f64::max);
        strided::cholesky_in_place(MatMut::from(&mut r), m as f64 * f64::EPSILON * scale)?;
        self.r_diagonal = (0..m).all(|c| (c + 1..m).all(|i| r[(i, c)] == 0.0));
        self.r = r;
        self.warm = false;
        Ok(())
    }

    /// Sets the sweep limit of warm designs (`≥ 1`; `JACOBI_MAX_SWEEPS` makes every design
    /// converge to [`MODAL_TOL`] at a cost that depends on how far `B` moved).
    pub fn with_warm_sweeps(mut self, sweeps: usize) -> Self {
        self.warm_sweeps = sweeps.clamp(1, JACOBI_MAX_SWEEPS);
        self
    }

    /// Relative off-diagonal `‖offdiag(UᵀBU)‖_F / ‖B‖_F` left by the last design.
    pub fn last_residual(&self) -> f64 {
        self.residual
    }

    /// Dimension `m`.
    pub fn dim(&self) -> usize {
        self.m
    }

    /// Jacobi sweeps used by the last design (0 when the warm start was already exact).
    pub fn last_sweeps(&self) -> usize {
        self.sweeps
    }

    /// Forgets the warm start (the next design starts from the identity).
    pub fn reset(&mut self) {
        self.warm = false;
    }

    /// Writes `D = 2 ζ (Φ⁻¹ # K)` into `d` (`m × m`, exactly symmetric, positive
    /// definite) for the inverse inertia `phi` (`m × m`, symmetric positive
    /// semidefinite; its upper and lower triangles are averaged).
    ///
    /// Errors: `DimensionMismatch`, `InvalidArgument` for `zeta` not finite and `> 0`,
    /// `NonFinite`, `NotPositiveSemidefinite` if `Φ` has a clearly negative eigenvalue,
    /// `NoConvergence` (bounded by [`JACOBI_MAX_SWEEPS`]). On error `d` is zero-filled
    /// and the warm start is dropped. No allocation.
    pub fn design(&mut self, phi: MatRef<'_>, zeta: f64, mut d: MatMut<'_>) -> Result<()> {
        let r = self.design_inner(phi, zeta, d.reborrow());
        if r.is_err() {
            d.fill(0.0);
            self.warm = false;
        }
        r
    }

    fn design_inner(&mut self, phi: MatRef<'_>, zeta: f64, mut d: MatMut<'_>) -> Result<()> {
        let m = self.m;
        ensure(
            phi.nrows() == m && phi.ncols() == m && d.nrows() == m && d.ncols() == m,
            "modal damping: phi and d must be m x m",
        )?;
        if !(zeta.is_finite() && zeta > 0.0) {
            return Err(LinalgError::InvalidArgument {
                what: "modal damping: zeta must be finite and > 0",
            });
        }
        if m == 0 {
            return Ok(());
        }
        // B = Rᵀ Φ R (symmetrised).
        let rs = self.r.as_slice();
        if self.r_diagonal {
            for c in 0..m {
                for i in 0..m {
                    let v = 0.5 * (phi.at(i, c) + phi.at(c, i));
                    self.b[i + c * m] = rs[i + i * m] * v * rs[c + c * m];
                }
            }
        } else {
            // t = Φ R, then B = Rᵀ t.
            strided::gemm(
                1.0,
                phi,
                crate::Op::N,
                MatRef::from(&self.r),
                crate::Op::N,
                0.0,
                MatMut::new(&mut self.t, m, m, m)?,
            )?;
            strided::gemm(
                1.0,
                MatRef::from(&self.r),
                crate::Op::T,
                MatRef::new(&self.t, m, m, m)?,
                crate::Op::N,
                0.0,
                MatMut::new(&mut self.b, m, m, m)?,
            )?;
            symmetrize(&mut self.b, m);
        }
        if !self.b.iter().all(|x| x.is_finite()) {
            return Err(LinalgError::NonFinite);
        }
        let fro = self.b.iter().map(|x| x * x).sum::<f64>().sqrt();
        if self.designs.is_multiple_of(REORTHONORMALIZE_EVERY) && self.warm {
            gram_schmidt(&mut self.u, m);
        }
        self.designs = self.designs.wrapping_add(1);
        if self.warm {
            // b ← Uᵀ B U (t = B U).
            strided::gemm(
                1.0,
                MatRef::new(&self.b, m, m, m)?,
                crate::Op::N,
                MatRef::new(&self.u, m, m, m)?,
                crate::Op::N,
                0.0,
                MatMut::new(&mut self.t, m, m, m)?,
            )?;
            strided::gemm_tn_symmetric(
                1.0,
                MatRef::new(&self.u, m, m, m)?,
                MatRef::new(&self.t, m, m, m)?,
                MatMut::new(&mut self.b, m, m, m)?,
            )?;
        } else {
            self.u.fill(0.0);
            for i in 0..m {
                self.u[i + i * m] = 1.0;
            }
        }
        let limit = if self.warm {
            self.warm_sweeps
        } else {
            JACOBI_MAX_SWEEPS
        };
        let tol = MODAL_TOL * fro;
        let (sweeps, off) = jacobi_sweeps(&mut self.b, &mut self.u, &mut self.t, m, tol, limit);
        if off > tol && limit >= JACOBI_MAX_SWEEPS {
            return Err(LinalgError::NoConvergence { sweeps });
        }
        self.sweeps = sweeps;
        self.residual = if fro > 0.0 { off / fro } else { 0.0 };
        self.warm = true;
        // Gains per mode 2ζ / sqrt(s_j), s floored; a clearly negative s is an error.
        let smax = (0..m).map(|j| self.b[j + j * m]).fold(0.0, f64::max);
        if smax.is_nan() || smax <= 0.0 {
            return Err(LinalgError::NotPositiveSemidefinite { index: 0 });
        }
        // T = R U diag(sqrt(2ζ / sqrt(s))), D = T Tᵀ = Sᵀ S with S = Tᵀ (row j of S is
        // column j of T), so D is a symmetric product of contiguous columns.
        for j in 0..m {
            let s = self.b[j + j * m];
            if s < -crate::eigen::PSD_REL_TOL * smax {
                return Err(LinalgError::NotPositiveSemidefinite { index: j });
            }
            let g = (2.0 * zeta / s.max(MODAL_FLOOR * smax).sqrt()).sqrt();
            let uj = &self.u[j * m..j * m + m];
            for i in 0..m {
                let tij = if self.r_diagonal {
                    rs[i + i * m] * uj[i]
                } else {
                    // (R u_j)_i = Σ_{l ≤ i} R_il u_lj
                    (0..=i).map(|l| rs[i + l * m] * uj[l]).sum::<f64>()
                };
                self.t[j + i * m] = tij * g;
            }
        }
        let st = MatRef::new(&self.t, m, m, m)?;
        strided::gemm_tn_symmetric(1.0, st, st, d.reborrow())?;
        Ok(())
    }
}

fn symmetrize(a: &mut [f64], m: usize) {
    for c in 0..m {
        for i in c + 1..m {
            let v = 0.5 * (a[i + c * m] + a[c + i * m]);
            a[i + c * m] = v;
            a[c + i * m] = v;
        }
    }
}

/// Modified Gram–Schmidt on the columns of a contiguous `m × m` matrix.
fn gram_schmidt(u: &mut [f64], m: usize) {
    for j in 0..m {
        let (done, rest) = u.split_at_mut(j * m);
        let uj = &mut rest[..m];
        for p in 0..j {
            let up = &done[p * m..p * m + m];
            let c = strided::dot(up, uj);
            strided::axpy(-c, up, uj);
        }
        let nrm = strided::dot(uj, uj).sqrt();
        if nrm > 0.0 {
            for x in uj.iter_mut() {
                *x /= nrm;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eigen::{damping_from_ratio, GeneralizedEigenWorkspace};

    fn spd(m: usize, seed: u64, diag: f64) -> DMatrix<f64> {
        let mut s = seed;
        let a = DMatrix::from_fn(m, m, |_, _| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        });
        &a * a.transpose() + DMatrix::identity(m, m) * diag
    }

    #[test]
    fn matches_the_generalized_eigen_design_cold_and_warm() {
        for m in [1, 2, 3, 6, 12, 17] {
            for (k, kind) in [
                (DMatrix::from_diagonal_element(m, m, 50.0), "diagonal"),
                (spd(m, 7, 1.0) * 100.0, "full"),
            ] {
                let mut converged = ModalDamping::new(&k)
                    .unwrap()
                    .with_warm_sweeps(JACOBI_MAX_SWEEPS);
                let mut tracking = ModalDamping::new(&k).unwrap();
                let mut ws = GeneralizedEigenWorkspace::new(m);
                let mut lambda = spd(m, 11, 0.5);
                for step in 0..6 {
                    // A 1 % change per call (fast motion at 1 kHz is ~0.1 %), then the
                    // same inertia three times.
                    if step < 3 {
                        lambda += DMatrix::identity(m, m) * (0.01 * step as f64);
                    }
                    let phi = lambda.clone().try_inverse().unwrap();
                    let mut want = DMatrix::zeros(m, m);
                    damping_from_ratio(&k, &lambda, 0.7, &mut want, &mut ws).unwrap();
                    for (design, exact) in [(&mut converged, true), (&mut tracking, false)] {
                        let mut d = DMatrix::zeros(m, m);
                        design
                            .design(MatRef::from(&phi), 0.7, MatMut::from(&mut d))
                            .unwrap();
                        let err = (&d - &want).norm() / want.norm();
                        let bound = if exact || step >= 5 { 1e-9 } else { 1e-4 };
                        assert!(err < bound, "{kind} m={m} step {step} exact {exact}: {err}");
                        assert!(design.last_residual() < 1e-3);
                        assert_eq!(d, d.transpose());
                        assert!(
                            d.clone().cholesky().is_some(),
                            "D must be positive definite"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn singular_inverse_inertia_gives_bounded_damping() {
        let k = DMatrix::from_diagonal_element(2, 2, 100.0);
        let phi = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        let mut design = ModalDamping::new(&k).unwrap();
        let mut d = DMatrix::zeros(2, 2);
        design
            .design(MatRef::from(&phi), 1.0, MatMut::from(&mut d))
            .unwrap();
        assert!(d.iter().all(|x| x.is_finite()));
        assert!(d.norm() < 1e10);
        assert!(d.clone().cholesky().is_some());
    }

    #[test]
    fn rejects_bad_input() {
        assert!(ModalDamping::new(&DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0])).is_err());
        assert!(ModalDamping::new(&DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0])).is_err());
        let mut design = ModalDamping::new(&DMatrix::identity(2, 2)).unwrap();
        let mut d = DMatrix::zeros(2, 2);
        let nan = DMatrix::from_element(2, 2, f64::NAN);
        assert!(design
            .design(MatRef::from(&nan), 0.7, MatMut::from(&mut d))
            .is_err());
        assert_eq!(d, DMatrix::zeros(2, 2));
        let phi = DMatrix::identity(2, 2);
        assert!(design
            .design(MatRef::from(&phi), 0.0, MatMut::from(&mut d))
            .is_err());
        let neg = -DMatrix::identity(2, 2);
        assert!(design
            .design(MatRef::from(&neg), 0.7, MatMut::from(&mut d))
            .is_err());
    }
}
