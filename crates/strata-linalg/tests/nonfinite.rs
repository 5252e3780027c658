//! Non-finite input (NaN, ±∞) and overflow: every kernel returns an error, never panics,
//! and leaves zeros (never NaN) in its outputs.

mod common;

use common::*;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use strata_linalg::*;

fn bad_value() -> impl Strategy<Value = f64> {
    prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
}

/// An SPD matrix of size n with one bad value placed at (i, j), i ≥ j (lower triangle).
fn poisoned_spd() -> impl Strategy<Value = (DMatrix<f64>, DMatrix<f64>, usize, usize, f64)> {
    spd(8, 0.1)
        .prop_flat_map(|a| {
            let n = a.nrows();
            (Just(a), 0..n, 0..n, bad_value())
        })
        .prop_map(|(a, i, j, bad)| {
            let (i, j) = if i >= j { (i, j) } else { (j, i) };
            let mut p = a.clone();
            p[(i, j)] = bad;
            p[(j, i)] = bad;
            (a, p, i, j, bad)
        })
}

fn is_clean(a: &DMatrix<f64>) -> bool {
    all_zero(a)
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn cholesky_family((a, p, _i, _j, bad) in poisoned_spd()) {
        let n = a.nrows();
        let mut f = p.clone();
        prop_assert_eq!(cholesky_in_place(&mut f), Err(LinalgError::NonFinite));
        prop_assert!(is_clean(&f));
        let mut l = a.clone();
        cholesky_in_place(&mut l).unwrap();
        // Bad right-hand side.
        let mut b = DVector::from_element(n, 1.0);
        b[n / 2] = bad;
        prop_assert_eq!(cholesky_solve_in_place(&l, &mut b), Err(LinalgError::NonFinite));
        prop_assert!(b.iter().all(|&x| x == 0.0));
        // Bad factor.
        let mut lp = p.lower_triangle();
        let mut b = DMatrix::from_element(n, 2, 1.0);
        let r = solve_lower_in_place(&lp, &mut b);
        prop_assert!(r.is_err());
        prop_assert!(is_clean(&b));
        let mut inv = DMatrix::from_element(n, n, 3.0);
        prop_assert!(cholesky_inverse(&lp, &mut inv).is_err());
        prop_assert!(is_clean(&inv));
        lp.fill(1.0);
    }

    #[test]
    fn eigen_family((a, p, _i, _j, _bad) in poisoned_spd()) {
        let n = a.nrows();
        let mut ws = EigenWorkspace::new(8);
        let mut w = DVector::from_element(n, 1.0);
        let mut v = DMatrix::from_element(n, n, 1.0);
        prop_assert_eq!(symmetric_eigen(&p, &mut w, &mut v, &mut ws), Err(LinalgError::NonFinite));
        prop_assert!(w.iter().all(|&x| x == 0.0) && is_clean(&v));
        let mut gws = GeneralizedEigenWorkspace::new(8);
        let mut phi = DMatrix::from_element(n, n, 1.0);
        prop_assert_eq!(generalized_symmetric_eigen(&p, &a, &mut w, &mut phi, &mut gws), Err(LinalgError::NonFinite));
        prop_assert!(is_clean(&phi));
        prop_assert_eq!(generalized_symmetric_eigen(&a, &p, &mut w, &mut phi, &mut gws), Err(LinalgError::NonFinite));
        let mut d = DMatrix::from_element(n, n, 1.0);
        prop_assert_eq!(damping_from_ratio(&p, &a, 0.7, &mut d, &mut gws), Err(LinalgError::NonFinite));
        prop_assert!(is_clean(&d));
        prop_assert_eq!(damping_from_ratio(&a, &p, 0.7, &mut d, &mut gws), Err(LinalgError::NonFinite));
        prop_assert!(is_clean(&d));
    }
}

#[test]
fn overflow_is_reported_not_returned() {
    // Tiny pivots in a supplied factor: the solution overflows.
    let l = DMatrix::from_row_slice(2, 2, &[1e-200, 0.0, 1.0, 1e-200]);
    let mut b = DVector::from_vec(vec![1e200, 1e200]);
    assert_eq!(
        solve_lower_in_place(&l, &mut b),
        Err(LinalgError::NonFinite)
    );
    assert_eq!(b, DVector::zeros(2));
    let mut inv = DMatrix::zeros(2, 2);
    assert_eq!(cholesky_inverse(&l, &mut inv), Err(LinalgError::NonFinite));
    assert_eq!(inv, DMatrix::zeros(2, 2));
    // Largest finite entries: results stay finite (internal rescaling).
    let big = DMatrix::from_row_slice(
        2,
        2,
        &[
            f64::MAX / 2.0,
            f64::MAX / 4.0,
            f64::MAX / 4.0,
            f64::MAX / 2.0,
        ],
    );
    let mut ews = EigenWorkspace::new(2);
    let mut w = DVector::zeros(2);
    let mut v = DMatrix::zeros(2, 2);
    symmetric_eigen(&big, &mut w, &mut v, &mut ews).unwrap();
    assert!(w.iter().all(|x| x.is_finite()));
    assert!((w[0] / f64::MAX - 0.75).abs() < 1e-15 && (w[1] / f64::MAX - 0.25).abs() < 1e-15);
    // w[0] = 1.5 · f64::MAX is not representable: reported, not returned.
    let big2 = DMatrix::from_row_slice(2, 2, &[f64::MAX, f64::MAX, f64::MAX, f64::MAX]);
    assert_eq!(
        symmetric_eigen(&big2, &mut w, &mut v, &mut ews),
        Err(LinalgError::NonFinite)
    );
    let mut l = big.clone();
    cholesky_in_place(&mut l).unwrap();
    assert!(l.iter().all(|x| x.is_finite()));
}

#[test]
fn errors_display() {
    let msgs = [
        LinalgError::NotPositiveDefinite { pivot: 3 }.to_string(),
        LinalgError::NonFinite.to_string(),
        LinalgError::NoConvergence { sweeps: 30 }.to_string(),
        LinalgError::WorkspaceTooSmall {
            needed: 5,
            capacity: 4,
        }
        .to_string(),
    ];
    assert!(msgs[0].contains("pivot 3"));
    assert!(msgs.iter().all(|m| !m.is_empty()));
    let e: Box<dyn std::error::Error> = Box::new(LinalgError::NonFinite);
    assert!(e.to_string().contains("non-finite"));
}
