//! Property tests of the Cholesky kernels.

mod common;

use common::*;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use strata_linalg::cholesky::*;
use strata_linalg::LinalgError;

proptest! {
    #![proptest_config(config())]

    #[test]
    fn factor_reproduces_matrix(a in spd(20, 1e-3)) {
        let mut l = a.clone();
        cholesky_in_place(&mut l).unwrap();
        let n = a.nrows();
        for j in 0..n {
            prop_assert!(l[(j, j)] > 0.0);
            for i in 0..j {
                prop_assert_eq!(l[(i, j)], 0.0, "upper triangle must be zero");
            }
        }
        let err = fro(&(&l * l.transpose() - &a)) / fro(&a);
        prop_assert!(err <= 1e-12, "relative ||L L^T - A|| = {err:e}");
    }

    #[test]
    fn upper_triangle_is_ignored(a in spd(12, 1e-3), junk in -1e3f64..1e3) {
        let mut l1 = a.clone();
        let mut l2 = a.clone();
        for j in 1..a.ncols() {
            for i in 0..j {
                l2[(i, j)] = junk;
            }
        }
        cholesky_in_place(&mut l1).unwrap();
        cholesky_in_place(&mut l2).unwrap();
        prop_assert_eq!(l1, l2);
    }

    #[test]
    fn solves_and_inverse(a in spd(20, 1e-3), seed in mat(20, 3)) {
        let n = a.nrows();
        let mut l = a.clone();
        cholesky_in_place(&mut l).unwrap();
        let kappa = cond_spd(&a);
        // Vector right-hand side.
        let b = DVector::from_iterator(n, seed.column(0).iter().take(n).copied());
        let mut x = b.clone();
        cholesky_solve_in_place(&l, &mut x).unwrap();
        let res = (&a * &x - &b).norm() / (fro(&a) * x.norm() + b.norm());
        prop_assert!(res <= 1e-13, "vector residual {res:e}");
        // Matrix right-hand side (3 columns) through a view of a bigger buffer.
        let bm = seed.rows(0, n).into_owned();
        let mut buf = DMatrix::from_element(n + 4, 5, f64::NAN);
        buf.view_mut((0, 0), (n, 3)).copy_from(&bm);
        cholesky_solve_in_place(&l, &mut buf.view_mut((0, 0), (n, 3))).unwrap();
        let xm = buf.view((0, 0), (n, 3)).into_owned();
        let res = fro(&(&a * &xm - &bm)) / (fro(&a) * fro(&xm) + fro(&bm));
        prop_assert!(res <= 1e-13, "matrix residual {res:e}");
        prop_assert!(buf[(n, 0)].is_nan(), "outside the view untouched");
        // Triangular helpers separately.
        let mut y = b.clone();
        solve_lower_in_place(&l, &mut y).unwrap();
        prop_assert!((&l * &y - &b).norm() <= 1e-12 * (fro(&l) * y.norm() + b.norm()));
        let mut z = b.clone();
        solve_lower_transpose_in_place(&l, &mut z).unwrap();
        prop_assert!((l.transpose() * &z - &b).norm() <= 1e-12 * (fro(&l) * z.norm() + b.norm()));
        // Inverse.
        let mut inv = DMatrix::zeros(n, n);
        cholesky_inverse(&l, &mut inv).unwrap();
        prop_assert_eq!(inv.clone(), inv.transpose());
        let err = fro(&(&inv * &a - DMatrix::identity(n, n)));
        prop_assert!(err <= 1e-14 * n as f64 * kappa, "inverse error {err:e}, kappa {kappa:e}");
    }

    #[test]
    fn rejects_non_pd_at_the_right_pivot(
        (n, k) in (1usize..=20).prop_flat_map(|n| (Just(n), 0..n)),
        raw in mat(20, 20),
        delta in 0.05f64..1.0,
    ) {
        // A = L Lᵀ with the k-th pivot pushed to −δ: leading minors before k stay PD.
        let mut l = raw.view((0, 0), (n, n)).lower_triangle();
        for i in 0..n {
            l[(i, i)] = 0.5 + l[(i, i)].abs();
        }
        let mut a = &l * l.transpose();
        a[(k, k)] -= l[(k, k)] * l[(k, k)] + delta;
        let mut f = a.clone();
        prop_assert_eq!(cholesky_in_place(&mut f), Err(LinalgError::NotPositiveDefinite { pivot: k }));
        prop_assert!(all_zero(&f), "zero-filled on error");
    }
}

#[test]
fn singular_matrix_is_rejected_by_relative_threshold() {
    // Exactly singular PSD matrix: rank 1.
    let v = DVector::from_vec(vec![1.0, 2.0, 3.0]);
    let mut a = &v * v.transpose();
    assert_eq!(
        cholesky_in_place(&mut a),
        Err(LinalgError::NotPositiveDefinite { pivot: 1 })
    );
    // Tiny but positive pivot: accepted with rel_tol 0, rejected by default.
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1e-17]);
    assert!(cholesky_in_place(&mut a.clone()).is_err());
    assert!(cholesky_in_place_with_tol(&mut a.clone(), 0.0).is_ok());
    assert!(cholesky_in_place_with_tol(&mut a.clone(), -1.0).is_err());
}

#[test]
fn factor_with_bad_diagonal_is_rejected_by_solves() {
    let l = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 1.0, 0.0]);
    let mut b = DVector::from_vec(vec![1.0, 1.0]);
    assert_eq!(
        cholesky_solve_in_place(&l, &mut b),
        Err(LinalgError::NotPositiveDefinite { pivot: 1 })
    );
    assert_eq!(b, DVector::zeros(2));
}

#[test]
fn extreme_scales() {
    for s in [1e-300, 1e-200, 1e200, 1e300] {
        let a0 = DMatrix::from_row_slice(3, 3, &[4.0, 2.0, 0.5, 2.0, 3.0, 0.1, 0.5, 0.1, 2.0]);
        let mut l = &a0 * s;
        cholesky_in_place(&mut l).unwrap();
        let mut l0 = a0.clone();
        cholesky_in_place(&mut l0).unwrap();
        let err = fro(&(&l / s.sqrt() - &l0)) / fro(&l0);
        assert!(err < 1e-14, "scale {s:e}: {err:e}");
    }
}
