//! # strata-linalg
//!
//! Small, allocation-free dense linear-algebra kernels for the real-time controller of
//! Strata: every hot function works in place on caller-provided storage (nalgebra
//! matrices, views into larger preallocated buffers, or column-major slices with a
//! leading dimension), never allocates after its workspace is created, runs in time
//! bounded by a fixed function of the dimensions (iterations are capped), and never
//! returns NaN or infinity in an `Ok` result.
//!
//! | module | contents |
//! |---|---|
//! | [`strided`] | the hot-path kernels on column-major slices: products (`gemm`, symmetric `aᵀ b`), `dot`/`axpy`, Cholesky factor, solves from the left and right, inverse |
//! | [`cholesky`] | `A = L Lᵀ` with a relative pivot threshold, triangular solves and inverse on any nalgebra storage |
//! | [`eigen`] | cyclic Jacobi symmetric eigen (optionally warm-started), `K φ = ω² Λ φ`, the reference damping design `D = 2ζ (Λ # K)` |
//! | [`modal`] | the real-time damping design from `K`'s Cholesky factor and `Λ⁻¹`, warm-started across control steps |
//!
//! Every kernel is written once, for any size; there are no copies specialised to a
//! compile-time dimension.
//!
//! ## Conventions
//!
//! - The [`cholesky`] and [`eigen`] kernels take generic nalgebra
//!   [`Matrix`](nalgebra::Matrix) arguments with any storage: pass `&mut m` for an owned
//!   `DMatrix`, or `&mut buf.view_mut((0, 0), (r, c))` to work on the top-left block of a
//!   bigger buffer. The problem size is taken from the argument shapes; workspaces only
//!   bound it from above. The [`strided`] kernels take [`strided::MatRef`] /
//!   [`strided::MatMut`] blocks.
//! - Errors are [`LinalgError`] (no heap data). On `Err`, the outputs of the [`cholesky`]
//!   and [`eigen`] kernels (in-place arguments included) are zero-filled unless
//!   documented otherwise.
//! - Non-finite input (NaN, ±∞) is rejected with [`LinalgError::NonFinite`]; finite input of
//!   extreme magnitude is rescaled internally by exact powers of two.
//! - Thresholds are named constants: [`cholesky::CHOLESKY_TOL_FACTOR`],
//!   [`eigen::JACOBI_MAX_SWEEPS`], [`eigen::JACOBI_TOL`], [`eigen::JACOBI_LOOSE_TOL`],
//!   [`eigen::PSD_REL_TOL`], [`eigen::WARM_START_ORTHO_TOL`].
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

pub mod cholesky;
pub mod eigen;
mod error;
pub mod modal;
pub mod strided;
mod util;

pub use error::{LinalgError, Result};

pub use cholesky::{
    cholesky_in_place, cholesky_in_place_with_tol, cholesky_inverse, cholesky_solve_in_place,
    solve_lower_in_place, solve_lower_transpose_in_place,
};
pub use eigen::{
    damping_from_ratio, damping_from_ratio_floored, generalized_symmetric_eigen, symmetric_eigen,
    symmetric_eigen_warm, EigenWorkspace, GeneralizedEigenWorkspace,
};
pub use strided::Op;
