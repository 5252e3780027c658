//! Shared strategies and helpers for the property tests (included with `mod common;`).
#![allow(dead_code)]

use nalgebra::DMatrix;
use proptest::prelude::*;

/// Matrix with entries uniform in [-1, 1).
pub fn mat(r: usize, c: usize) -> impl Strategy<Value = DMatrix<f64>> {
    prop::collection::vec(-1.0f64..1.0, r * c).prop_map(move |v| DMatrix::from_vec(r, c, v))
}

/// Square matrix of random size 1..=max_n.
pub fn square(max_n: usize) -> impl Strategy<Value = DMatrix<f64>> {
    (1..=max_n).prop_flat_map(|n| mat(n, n))
}

/// SPD matrix `BᵀB + εI` with ε in [eps_lo, 1], size 1..=max_n.
pub fn spd(max_n: usize, eps_lo: f64) -> impl Strategy<Value = DMatrix<f64>> {
    (1..=max_n)
        .prop_flat_map(move |n| (mat(n, n), eps_lo..1.0f64))
        .prop_map(|(b, eps)| {
            let n = b.nrows();
            b.transpose() * &b + DMatrix::identity(n, n) * eps
        })
}

/// Symmetric matrix `(B + Bᵀ)/2`.
pub fn symmetric(max_n: usize) -> impl Strategy<Value = DMatrix<f64>> {
    square(max_n).prop_map(|b| (&b + b.transpose()) * 0.5)
}

/// 2-norm condition number of an SPD matrix.
pub fn cond_spd(a: &DMatrix<f64>) -> f64 {
    let e = a.clone().symmetric_eigen();
    e.eigenvalues.max() / e.eigenvalues.min()
}

/// Frobenius norm (alias for readability).
pub fn fro(a: &DMatrix<f64>) -> f64 {
    a.norm()
}

/// `true` if all entries are zero.
pub fn all_zero(a: &DMatrix<f64>) -> bool {
    a.iter().all(|&x| x == 0.0)
}

/// Proptest configuration used throughout (keeps `cargo test` fast). A fixed RNG seed,
/// so that every run (CI included) tests the same random cases; `PROPTEST_RNG_SEED=<u64>`
/// explores others.
pub fn config() -> ProptestConfig {
    use proptest::test_runner::RngSeed;
    let rng_seed = match ProptestConfig::default().rng_seed {
        RngSeed::Random => RngSeed::Fixed(0x5354_5241_5441),
        chosen => chosen,
    };
    ProptestConfig {
        cases: 64,
        rng_seed,
        ..ProptestConfig::default()
    }
}
