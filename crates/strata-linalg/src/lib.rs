//! # strata-linalg
//!
//! Small, allocation-free dense linear-algebra kernels for the real-time controller of
//! Strata: every hot function works in place on caller-provided storage (nalgebra
//! matrices or views into larger preallocated buffers), never allocates after its
//! workspace is created, runs in time bounded by a fixed function of the dimensions
//! (iterations are capped), and never returns NaN or infinity in an `Ok` result.
//!
//! | module | contents |
//! |---|---|
//! | [`cholesky`] | `A = L Lᵀ`, triangular solves, inverse, log-determinant |
//! | [`eigen`] | cyclic Jacobi symmetric eigen (optionally warm-started), `K φ = ω² Λ φ`, modal damping design |
//! | [`modal`] | real-time modal damping design `D = 2ζ (Λ # K)` from `K`'s Cholesky factor and `Λ⁻¹`, warm-started |
//! | [`qr`] | Householder QR with column pivoting, row/column/null-space bases, rank |
//! | [`svd`] | one-sided Jacobi SVD, damped / smoothly truncated pseudo-inverses |
//! | [`blas`] | allocation-free matrix products (nalgebra's allocate for dims > 5) |
//! | [`strided`] | the fast hot-path kernels: products, Cholesky, solves on column-major slices with a leading dimension |
//!
//! ## Conventions
//!
//! - Arguments are generic nalgebra [`Matrix`](nalgebra::Matrix) types with any storage:
//!   pass `&mut m` for an owned `DMatrix`, or `&mut buf.view_mut((0, 0), (r, c))` to work on
//!   the top-left block of a bigger buffer. The problem size is taken from the argument
//!   shapes; workspaces only bound it from above.
//! - Errors are [`LinalgError`] (no heap data). On `Err`, outputs (in-place arguments
//!   included) are zero-filled unless documented otherwise.
//! - Non-finite input (NaN, ±∞) is rejected with [`LinalgError::NonFinite`]; finite input of
//!   extreme magnitude is rescaled internally by exact powers of two.
//! - Thresholds are named constants: [`cholesky::CHOLESKY_TOL_FACTOR`],
//!   [`eigen::JACOBI_MAX_SWEEPS`], [`eigen::JACOBI_TOL`], [`eigen::JACOBI_LOOSE_TOL`],
//!   [`eigen::PSD_REL_TOL`], [`eigen::WARM_START_ORTHO_TOL`], [`qr::DEFAULT_RANK_REL_TOL`],
//!   [`svd::SVD_MAX_SWEEPS`], [`svd::SVD_ORTHO_TOL`], [`svd::SVD_LOOSE_TOL`].
//! - Cost (release build, one core, measured): symmetric eigen / damping design of
//!   dimension 12 ≈ 30–60 µs, 17 ≈ 80–130 µs (warm start: ≈ 1.6× faster); row/null-space
//!   basis of a 15 × 17 matrix ≈ 7 µs; Cholesky + inverse of 17 × 17 ≈ 10 µs.
//!
//! ```
//! use nalgebra::{DMatrix, DVector};
//! use strata_linalg::{cholesky, eigen};
//! // SPD inertia and stiffness of a 2-D task: damping with ratio 0.7 in both modes.
//! let lambda = DMatrix::from_row_slice(2, 2, &[2.0, 0.3, 0.3, 1.0]);
//! let k = DMatrix::from_row_slice(2, 2, &[400.0, 0.0, 0.0, 100.0]);
//! let mut ws = eigen::GeneralizedEigenWorkspace::new(6); // once, at setup
//! let mut d = DMatrix::zeros(6, 6);                       // preallocated buffer
//! eigen::damping_from_ratio(&k, &lambda, 0.7, &mut d.view_mut((0, 0), (2, 2)), &mut ws)?;
//! // Solve Λ x = b with a Cholesky factor, in place.
//! let mut l = lambda.clone();
//! cholesky::cholesky_in_place(&mut l)?;
//! let mut x = DVector::from_vec(vec![1.0, 0.0]);
//! cholesky::cholesky_solve_in_place(&l, &mut x)?;
//! assert!((&lambda * &x - DVector::from_vec(vec![1.0, 0.0])).norm() < 1e-14);
//! # Ok::<(), strata_linalg::LinalgError>(())
//! ```

#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod blas;
pub mod cholesky;
pub mod eigen;
mod error;
pub mod modal;
pub mod qr;
pub mod strided;
pub mod svd;
mod util;

pub use error::{LinalgError, Result};

pub use blas::{gemm, mul_nt_to, mul_tn_to, mul_to, Op};
pub use cholesky::{
    cholesky_in_place, cholesky_in_place_with_tol, cholesky_inverse, cholesky_log_det,
    cholesky_solve_in_place, solve_lower_in_place, solve_lower_transpose_in_place,
};
pub use eigen::{
    damping_from_ratio, damping_from_ratio_floored, generalized_symmetric_eigen, symmetric_eigen,
    symmetric_eigen_warm, EigenWorkspace, GeneralizedEigenWorkspace,
};
pub use qr::{
    column_space_basis, null_space_basis, qr_col_pivot_in_place, qr_extract_r, qr_form_q, qr_rank,
    row_space_basis, QrWorkspace, RankTol,
};
pub use svd::{
    damped_reciprocal, smooth_truncated_reciprocal, svd_filtered_inverse, svd_jacobi, SvdWorkspace,
};
