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
//! cyclic Jacobi to [`MODAL_TOL`]. A warm design forms `C = UᵀBU` with the previous
//! eigenvectors `U` and makes one *frozen-angle pass*: the Jacobi rotation of every pair
//! `(p, q)` is computed from the entries of this same `C` and accumulated onto `U`, and
//! the eigenvalues are `c_pp ∓ Σ t_pq c_pq` (second order). Near the diagonal the pair
//! angles are independent to first order, so one pass leaves an off-diagonal of order
//! `‖offdiag C‖²`, as a Jacobi sweep does, at a third of its arithmetic and without its
//! serial chain of square roots (a sweep also rotates `C`, so each angle waits for the
//! previous rotation). A second pass runs only when the warm start was far off
//! (relative off-diagonal above [`REPASS_ABOVE`]), at most [`TRACKING_SWEEPS`] passes in
//! all (configurable), so a control step has a fixed bound on its cost. A warm start
//! farther off than [`COLD_ABOVE`] (a jump of the state, e.g. a restarted simulation) is
//! designed by full Jacobi instead, as is one whose tracked eigenvalues come out clearly
//! negative. When `B` changes
//! by a relative `δ` per call the error settles at `O(δ²)` for well-separated modes;
//! nearly equal modes (the two arms of a symmetric robot) are mixed less accurately, but
//! `D` hardly depends on how such modes are split. Measured on a 17-DOF upper body moving
//! at 0.6–1.3 rad/s per joint at 1 kHz (`strata-control/tests/damping_design.rs`): `D`
//! within `5·10⁻⁵` (relative) of the exact design; it converges further whenever the
//! motion slows. Whatever the residual, `D = T Tᵀ` with `T = R U diag(g)` of full rank
//! and `U` orthogonal (a product of rotations), so `D` is always symmetric positive
//! definite — the passivity arguments only need that. [`ModalDamping::last_residual`]
//! reports how far each design's warm start was from diagonal.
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

use crate::eigen::{jacobi_sweeps, rotation_tangent, two_columns, JACOBI_MAX_SWEEPS};
use crate::error::{LinalgError, Result};
use crate::strided::{self, MatMut, MatRef};
use crate::util::ensure;

/// Relative off-diagonal tolerance of the warm-started Jacobi iteration:
/// `‖offdiag(UᵀBU)‖_F ≤ MODAL_TOL · ‖B‖_F`. The damping ratio of every mode is then
/// exact to about this relative accuracy.
pub const MODAL_TOL: f64 = 1e-10;

/// Most frozen-angle passes of a warm design (see the module doc).
pub const TRACKING_SWEEPS: usize = 2;

/// A warm design runs its second pass only when the warm start's relative off-diagonal
/// `‖offdiag(UᵀBU)‖_F / ‖B‖_F` exceeds this (a large change since the last design).
pub const REPASS_ABOVE: f64 = 1e-2;

/// A warm start whose relative off-diagonal exceeds this is a jump of the state rather
/// than a step of a motion: the design then runs full Jacobi (still bounded by
/// [`JACOBI_MAX_SWEEPS`]) instead of tracking.
pub const COLD_ABOVE: f64 = 0.1;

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
    bm: Vec<f64>,
    b: Vec<f64>,
    lam: Vec<f64>,
    u: Vec<f64>,
    t: Vec<f64>,
    sy: Vec<f64>,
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
            bm: vec![0.0; m * m],
            b: vec![0.0; m * m],
            lam: vec![0.0; m],
            u: vec![0.0; m * m],
            t: vec![0.0; m * m],
            sy: vec![0.0; m],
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

    /// Sets the pass limit of warm designs (`≥ 1`; `JACOBI_MAX_SWEEPS` makes every design
    /// run cyclic Jacobi to [`MODAL_TOL`] instead, at a cost that depends on how far `B`
    /// moved).
    pub fn with_warm_sweeps(mut self, sweeps: usize) -> Self {
        self.warm_sweeps = sweeps.clamp(1, JACOBI_MAX_SWEEPS);
        self
    }

    /// Relative off-diagonal `‖offdiag(UᵀBU)‖_F / ‖B‖_F` of the last design's starting
    /// point: for a warm design, the previous eigenvectors on the new `B` (a pass leaves
    /// about its square); for a converged design, what is left after it.
    pub fn last_residual(&self) -> f64 {
        self.residual
    }

    /// Dimension `m`.
    pub fn dim(&self) -> usize {
        self.m
    }

    /// Jacobi sweeps (cold) or frozen-angle passes (warm) of the last design (0 when the
    /// warm start was already exact).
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
        let r = ensure(
            d.nrows() == self.m && d.ncols() == self.m,
            "modal damping: d must be m x m",
        )
        .and_then(|()| self.design_factor(phi, zeta))
        .and_then(|()| self.write_matrix(d.reborrow()));
        if r.is_err() {
            d.fill(0.0);
        }
        r
    }

    /// The design of [`ModalDamping::design`] kept as its factor, `D = T Tᵀ`, without
    /// forming the `m × m` product: a controller only needs `D y`
    /// ([`ModalDamping::apply`]), at `2m²` per product instead of `m³/2` for `D`.
    ///
    /// Errors as [`ModalDamping::design`]; on error the factor is zero (so `D y = 0`)
    /// and the warm start is dropped.
    pub fn design_factor(&mut self, phi: MatRef<'_>, zeta: f64) -> Result<()> {
        let r = self.design_inner(phi, zeta);
        if r.is_err() {
            self.t.fill(0.0);
            self.warm = false;
        }
        r
    }

    /// `out = D y` for the last design (`y`, `out` of length `m`). No allocation.
    pub fn apply(&mut self, y: &[f64], out: &mut [f64]) -> Result<()> {
        let m = self.m;
        ensure(
            y.len() == m && out.len() == m,
            "modal damping: y and out must have length m",
        )?;
        let t = MatRef::new(&self.t, m, m, m)?;
        strided::gemm(
            1.0,
            t,
            crate::Op::T,
            MatRef::from(y),
            crate::Op::N,
            0.0,
            MatMut::new(&mut self.sy, m, 1, m)?,
        )?;
        strided::gemm(
            1.0,
            t,
            crate::Op::N,
            MatRef::from(&self.sy[..]),
            crate::Op::N,
            0.0,
            MatMut::new(out, m, 1, m)?,
        )
    }

    /// Writes the last design's `D` (`m × m`, exactly symmetric) into `d`.
    pub fn write_matrix(&self, d: MatMut<'_>) -> Result<()> {
        let m = self.m;
        strided::syrk_lower(1.0, MatRef::new(&self.t, m, m, m)?, 0.0, d)
    }

    fn design_inner(&mut self, phi: MatRef<'_>, zeta: f64) -> Result<()> {
        let m = self.m;
        ensure(
            phi.nrows() == m && phi.ncols() == m,
            "modal damping: phi must be m x m",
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
                    self.bm[i + c * m] = rs[i + i * m] * v * rs[c + c * m];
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
                MatMut::new(&mut self.bm, m, m, m)?,
            )?;
            symmetrize(&mut self.bm, m);
        }
        if !self.bm.iter().all(|x| x.is_finite()) {
            return Err(LinalgError::NonFinite);
        }
        let fro = self.bm.iter().map(|x| x * x).sum::<f64>().sqrt();
        if self.designs.is_multiple_of(REORTHONORMALIZE_EVERY) && self.warm {
            gram_schmidt(&mut self.u, m);
        }
        self.designs = self.designs.wrapping_add(1);
        if self.warm {
            self.project_onto_u(m)?;
        } else {
            self.b.copy_from_slice(&self.bm);
            self.u.fill(0.0);
            for i in 0..m {
                self.u[i + i * m] = 1.0;
            }
        }
        let tol = MODAL_TOL * fro;
        // The warm start's off-diagonal; far from diagonal (above `COLD_ABOVE`) it is a
        // jump of the state, not a step of a motion, and frozen-angle passes (accurate to
        // second order in it) would leave `D` visibly off the design: a cold design then.
        let off0 = if self.warm {
            off_diagonal_norm(&self.b, m)
        } else {
            f64::INFINITY
        };
        let jump = self.warm && off0 > COLD_ABOVE * fro;
        if jump {
            // Exactly the design of a fresh (cold) instance.
            self.b.copy_from_slice(&self.bm);
            self.u.fill(0.0);
            for i in 0..m {
                self.u[i + i * m] = 1.0;
            }
        }
        let tracking = self.warm && !jump && self.warm_sweeps < JACOBI_MAX_SWEEPS;
        if tracking {
            // Tracking: one pass of rotations with angles all taken from this `UᵀBU`
            // (see the module doc), a second only when the warm start was far off.
            let mut off = off0;
            self.residual = if fro > 0.0 { off / fro } else { 0.0 };
            let mut passes = 0;
            for j in 0..m {
                self.lam[j] = self.b[j + j * m];
            }
            while off > tol && passes < self.warm_sweeps {
                frozen_angle_pass(&self.b, &mut self.u, &mut self.lam, m);
                passes += 1;
                if off <= REPASS_ABOVE * fro || passes == self.warm_sweeps {
                    break;
                }
                self.project_onto_u(m)?;
                off = off_diagonal_norm(&self.b, m);
            }
            self.sweeps = passes;
        } else {
            // Cold (or converged on request): cyclic Jacobi to the tolerance.
            let (sweeps, off) = jacobi_sweeps(
                &mut self.b,
                &mut self.u,
                &mut self.t,
                m,
                tol,
                JACOBI_MAX_SWEEPS,
            );
            if off > tol {
                return Err(LinalgError::NoConvergence { sweeps });
            }
            self.sweeps = sweeps;
            self.residual = if fro > 0.0 { off / fro } else { 0.0 };
            for j in 0..m {
                self.lam[j] = self.b[j + j * m];
            }
        }
        self.warm = true;
        // Gains per mode 2ζ / sqrt(s_j), s floored; a clearly negative s is an error.
        let smax = self.lam.iter().copied().fold(0.0, f64::max);
        let negative = (0..m).find(|&j| self.lam[j] < -crate::eigen::PSD_REL_TOL * smax);
        if smax.is_nan() || smax <= 0.0 || negative.is_some() {
            // Tracked estimates of nearly zero eigenvalues can come out negative (see
            // `negative_tracked_eigenvalues_are_redesigned_cold`): only a converged cold
            // decomposition may declare Φ indefinite.
            if tracking {
                self.warm = false;
                return self.design_inner(phi, zeta);
            }
            return Err(LinalgError::NotPositiveSemidefinite {
                index: negative.unwrap_or(0),
            });
        }
        let rs = self.r.as_slice();
        // T = R U diag(sqrt(2ζ / sqrt(s))), D = T Tᵀ (columns of T contiguous).
        for j in 0..m {
            let s = self.lam[j];
            let g = (2.0 * zeta / s.max(MODAL_FLOOR * smax).sqrt()).sqrt();
            let uj = &self.u[j * m..j * m + m];
            for i in 0..m {
                let tij = if self.r_diagonal {
                    rs[i + i * m] * uj[i]
                } else {
                    // (R u_j)_i = Σ_{l ≤ i} R_il u_lj
                    (0..=i).map(|l| rs[i + l * m] * uj[l]).sum::<f64>()
                };
                self.t[i + j * m] = tij * g;
            }
        }
        Ok(())
    }
}

impl ModalDamping {
    /// `b ← Uᵀ B U` (through `t = B U`).
    fn project_onto_u(&mut self, m: usize) -> Result<()> {
        strided::gemm(
            1.0,
            MatRef::new(&self.bm, m, m, m)?,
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
        )
    }
}

/// `‖offdiag(a)‖_F` of a symmetric contiguous `m × m` matrix.
fn off_diagonal_norm(a: &[f64], m: usize) -> f64 {
    let mut off = 0.0;
    for q in 0..m {
        off += strided::dot(&a[q * m..q * m + q], &a[q * m..q * m + q]);
    }
    (2.0 * off).sqrt()
}

/// One cyclic pass of Jacobi rotations whose angles all come from the given nearly
/// diagonal `c = UᵀBU` (left unchanged), accumulated onto the columns of `u`; `lam`
/// receives the eigenvalue estimates `c_pp ∓ Σ t_pq c_pq`, exact to second order in the
/// off-diagonal like the rotated diagonal of a sweep.
///
/// Why not a sweep: a sweep also rotates `c` itself, so every angle waits for the
/// previous rotation (a serial chain of square roots and divisions) and costs three times
/// the arithmetic. Near the diagonal the angles are independent to first order, so taking
/// them all from the same `c` converges at the same quadratic rate per pass.
fn frozen_angle_pass(c: &[f64], u: &mut [f64], lam: &mut [f64], m: usize) {
    for (j, l) in lam.iter_mut().enumerate() {
        *l = c[j + j * m];
    }
    for q in 1..m {
        let cq = &c[q * m..q * m + m];
        let cqq = cq[q];
        for p in 0..q {
            let cpq = cq[p];
            if cpq == 0.0 {
                continue;
            }
            let t = rotation_tangent((cqq - c[p + p * m]) / (2.0 * cpq));
            let cs = 1.0 / (1.0 + t * t).sqrt();
            let sn = t * cs;
            lam[p] -= t * cpq;
            lam[q] += t * cpq;
            let (up, uq) = two_columns(u, m, p, q);
            for (x, y) in up.iter_mut().zip(uq.iter_mut()) {
                let (a, b) = (*x, *y);
                *x = cs * a - sn * b;
                *y = sn * a + cs * b;
            }
        }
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
                        // How far the warm start was: about the 1 % change, then its
                        // square after a pass on an unchanged inertia.
                        let residual_bound = if exact {
                            1e-9
                        } else if step >= 5 {
                            1e-6
                        } else {
                            2e-2
                        };
                        assert!(
                            design.last_residual() < residual_bound,
                            "{kind} m={m} step {step} exact {exact}: residual {}",
                            design.last_residual()
                        );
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

    /// A state jump (an unrelated Φ after a warm start: rank-deficient, then positive
    /// definite) is designed exactly as by a fresh instance, not tracked (tracking left
    /// `D` 36 % off for the definite one) and not reported indefinite. A truly
    /// indefinite Φ still fails.
    #[test]
    fn a_jump_after_a_warm_start_is_designed_cold() {
        let m = 12;
        let k = spd(m, 3, 1.0) * 100.0;
        let mut tracking = ModalDamping::new(&k).unwrap();
        let mut cold = ModalDamping::new(&k).unwrap();
        let mut d = DMatrix::zeros(m, m);
        tracking
            .design(MatRef::from(&spd(m, 5, 0.5)), 0.7, MatMut::from(&mut d))
            .unwrap();
        // Φ2 = A Aᵀ with A of rank 9: three zero eigenvalues, others spread widely.
        let a = spd(m, 17, 0.0).columns(0, 9).into_owned()
            * DMatrix::from_fn(9, 9, |i, j| {
                if i == j {
                    10f64.powi(-(i as i32) / 2)
                } else {
                    0.0
                }
            });
        let phi2 = &a * a.transpose();
        let mut want = DMatrix::zeros(m, m);
        cold.design(MatRef::from(&phi2), 0.7, MatMut::from(&mut want))
            .unwrap();
        tracking
            .design(MatRef::from(&phi2), 0.7, MatMut::from(&mut d))
            .unwrap();
        assert!(
            d.clone().cholesky().is_some(),
            "D must be positive definite"
        );
        let err = (&d - &want).norm() / want.norm();
        assert!(
            err < 1e-6,
            "jump design differs from the cold one by {err:e}"
        );
        // An unrelated positive definite Φ after a warm start: designed as if cold.
        let phi3 = spd(m, 23, 0.3);
        cold.reset();
        cold.design(MatRef::from(&phi3), 0.7, MatMut::from(&mut want))
            .unwrap();
        tracking
            .design(MatRef::from(&phi3), 0.7, MatMut::from(&mut d))
            .unwrap();
        let err = (&d - &want).norm() / want.norm();
        assert!(
            err < 1e-8,
            "jump to a definite Φ: {err:e} from the cold design"
        );
        let indefinite = &phi2 - DMatrix::identity(m, m) * 0.1;
        assert!(tracking
            .design(MatRef::from(&indefinite), 0.7, MatMut::from(&mut d))
            .is_err());
    }

    /// Within `COLD_ABOVE` the design tracks, and the second-order estimates of nearly
    /// zero eigenvalues can still come out clearly negative: from the warm start `U = I`
    /// (`Φ1 = diag(1, 0, 0)`), `Φ2 = v vᵀ` with `v = (1, ε, ε)`, `ε = 0.004`, is PSD of
    /// rank one; its off-diagonal, about `2ε` of `‖Φ2‖`, is below `REPASS_ABOVE` (one
    /// frozen-angle pass), and with the 45° angle of the degenerate pair (2, 3) the pass
    /// estimates an eigenvalue near `−ε²`. That must send the design cold, not report
    /// `Φ2` indefinite (it did without the fallback).
    #[test]
    fn negative_tracked_eigenvalues_are_redesigned_cold() {
        let k = DMatrix::from_diagonal_element(3, 3, 100.0);
        let mut tracking = ModalDamping::new(&k).unwrap();
        let mut cold = ModalDamping::new(&k).unwrap();
        let (mut d, mut want) = (DMatrix::zeros(3, 3), DMatrix::zeros(3, 3));
        let phi1 = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 0.0, 0.0]));
        tracking
            .design(MatRef::from(&phi1), 0.7, MatMut::from(&mut d))
            .unwrap();
        let v = nalgebra::DVector::from_vec(vec![1.0, 0.004, 0.004]);
        let phi2 = &v * v.transpose();
        tracking
            .design(MatRef::from(&phi2), 0.7, MatMut::from(&mut d))
            .unwrap();
        cold.design(MatRef::from(&phi2), 0.7, MatMut::from(&mut want))
            .unwrap();
        let err = (&d - &want).norm() / want.norm();
        assert!(err < 1e-8, "redesign differs from the cold one by {err:e}");
    }

    #[test]
    fn factor_applies_the_same_damping_as_the_matrix() {
        let k = spd(5, 3, 1.0) * 50.0;
        let phi = spd(5, 5, 0.2);
        let mut design = ModalDamping::new(&k).unwrap();
        let mut d = DMatrix::zeros(5, 5);
        design
            .design(MatRef::from(&phi), 0.7, MatMut::from(&mut d))
            .unwrap();
        let y: Vec<f64> = (0..5).map(|i| 0.3 * i as f64 - 0.5).collect();
        let mut dy = vec![0.0; 5];
        design.apply(&y, &mut dy).unwrap();
        let want = &d * nalgebra::DVector::from_column_slice(&y);
        for (a, b) in dy.iter().zip(want.iter()) {
            assert!((a - b).abs() < 1e-12 * want.norm(), "{a} vs {b}");
        }
        assert!(design.apply(&y[..4], &mut dy).is_err());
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
