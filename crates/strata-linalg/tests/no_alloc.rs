//! Every hot kernel allocates nothing once its workspace exists.
//!
//! This test binary installs a counting global allocator (per-thread counter, so the test
//! harness's own threads do not interfere) and measures each call separately.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::{DMatrix, DVector};
use strata_linalg::*;

struct Counting;

thread_local! {
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    let _ = COUNT.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards every request unchanged to the system allocator; the counter is a
// const-initialised thread-local `Cell` (no allocation, no destructor).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        bump();
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count() -> usize {
    COUNT.with(|c| c.get())
}

/// Run `f` and return how many allocator calls (alloc, realloc, dealloc) it made.
fn allocations<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = count();
    let r = f();
    (count() - before, r)
}

macro_rules! assert_no_alloc {
    ($name:expr, $e:expr) => {{
        let (n, r) = allocations(|| $e);
        assert_eq!(n, 0, "{} made {} allocator calls", $name, n);
        r
    }};
}

/// Deterministic pseudo-random matrix (no allocation-heavy RNG in the measured part).
fn filled(rows: usize, cols: usize, seed: u64) -> DMatrix<f64> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    DMatrix::from_fn(rows, cols, |_, _| {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    })
}

#[test]
fn counter_sees_allocations() {
    let (n, v) = allocations(|| vec![1.0f64; 100]);
    assert!(n >= 1, "the counting allocator must count");
    drop(v);
}

#[test]
fn hot_kernels_do_not_allocate() {
    const MAX: usize = 40;
    // Setup (allocates): workspaces and buffers sized for the maximum dimension.
    let mut eig_ws = EigenWorkspace::new(MAX);
    let mut gen_ws = GeneralizedEigenWorkspace::new(MAX);
    let mut warm_ws = GeneralizedEigenWorkspace::new(MAX).with_warm_start(true);
    let mut buf_a = DMatrix::<f64>::zeros(MAX, MAX);
    let mut buf_b = DMatrix::<f64>::zeros(MAX, MAX);
    let mut buf_c = DMatrix::<f64>::zeros(MAX, MAX);
    let mut buf_d = DMatrix::<f64>::zeros(MAX, MAX);
    let mut vec_a = DVector::<f64>::zeros(MAX);

    for &(n, m) in &[
        (1usize, 1usize),
        (6, 2),
        (17, 12),
        (17, 3),
        (32, 40),
        (40, 40),
    ] {
        let b = filled(n, n, n as u64);
        let spd = b.transpose() * &b + DMatrix::identity(n, n) * 0.1;
        let k_psd = {
            let c = filled(n / 2 + 1, n, 7);
            c.transpose() * c
        };
        let jac = filled(m, n, 11);
        let rhs = filled(n, 3, 5);

        // Cholesky family.
        buf_a.view_mut((0, 0), (n, n)).copy_from(&spd);
        assert_no_alloc!(
            "cholesky_in_place",
            cholesky_in_place(&mut buf_a.view_mut((0, 0), (n, n)))
        )
        .unwrap();
        let l = buf_a.view((0, 0), (n, n));
        buf_b.view_mut((0, 0), (n, 3)).copy_from(&rhs);
        assert_no_alloc!(
            "cholesky_solve_in_place (matrix)",
            cholesky_solve_in_place(&l, &mut buf_b.view_mut((0, 0), (n, 3)))
        )
        .unwrap();
        vec_a.rows_mut(0, n).copy_from(&rhs.column(0));
        assert_no_alloc!(
            "cholesky_solve_in_place (vector)",
            cholesky_solve_in_place(&l, &mut vec_a.rows_mut(0, n))
        )
        .unwrap();
        assert_no_alloc!(
            "solve_lower_in_place",
            solve_lower_in_place(&l, &mut vec_a.rows_mut(0, n))
        )
        .unwrap();
        assert_no_alloc!(
            "solve_lower_transpose_in_place",
            solve_lower_transpose_in_place(&l, &mut vec_a.rows_mut(0, n))
        )
        .unwrap();
        assert_no_alloc!(
            "cholesky_inverse",
            cholesky_inverse(&l, &mut buf_c.view_mut((0, 0), (n, n)))
        )
        .unwrap();

        // Eigen family.
        buf_a.view_mut((0, 0), (n, n)).copy_from(&spd);
        let a = buf_a.view((0, 0), (n, n));
        assert_no_alloc!(
            "symmetric_eigen",
            symmetric_eigen(
                &a,
                &mut vec_a.rows_mut(0, n),
                &mut buf_b.view_mut((0, 0), (n, n)),
                &mut eig_ws
            )
        )
        .unwrap();
        assert_no_alloc!(
            "symmetric_eigen_warm",
            symmetric_eigen_warm(
                &a,
                &mut vec_a.rows_mut(0, n),
                &mut buf_b.view_mut((0, 0), (n, n)),
                &mut eig_ws
            )
        )
        .unwrap();
        buf_c.view_mut((0, 0), (n, n)).copy_from(&k_psd);
        let k = buf_c.view((0, 0), (n, n));
        assert_no_alloc!(
            "generalized_symmetric_eigen",
            generalized_symmetric_eigen(
                &k,
                &a,
                &mut vec_a.rows_mut(0, n),
                &mut buf_b.view_mut((0, 0), (n, n)),
                &mut gen_ws
            )
        )
        .unwrap();
        assert_no_alloc!(
            "damping_from_ratio",
            damping_from_ratio(
                &k,
                &a,
                0.7,
                &mut buf_d.view_mut((0, 0), (n, n)),
                &mut gen_ws
            )
        )
        .unwrap();
        for _ in 0..2 {
            assert_no_alloc!(
                "damping_from_ratio (warm start)",
                damping_from_ratio(
                    &k,
                    &a,
                    0.7,
                    &mut buf_d.view_mut((0, 0), (n, n)),
                    &mut warm_ws
                )
            )
            .unwrap();
        }
        assert_no_alloc!(
            "damping_from_ratio_floored",
            damping_from_ratio_floored(
                &k,
                &a,
                0.7,
                1.0,
                &mut buf_d.view_mut((0, 0), (n, n)),
                &mut gen_ws
            )
        )
        .unwrap();

        // Strided products and Cholesky kernels on an m × n "Jacobian".
        buf_a.view_mut((0, 0), (m, n)).copy_from(&jac);
        let jv = strided::MatRef::from(&buf_a).block(0, 0, m, n);
        assert_no_alloc!(
            "strided::gemm",
            strided::gemm(
                1.0,
                jv,
                Op::N,
                strided::MatRef::from(&spd),
                Op::N,
                0.0,
                strided::MatMut::from(&mut buf_b).block(0, 0, m, n)
            )
        )
        .unwrap();
        assert_no_alloc!(
            "strided::gemm_tn_symmetric",
            strided::gemm_tn_symmetric(
                1.0,
                jv,
                jv,
                strided::MatMut::from(&mut buf_c).block(0, 0, n, n)
            )
        )
        .unwrap();
        buf_d.view_mut((0, 0), (n, n)).copy_from(&spd);
        assert_no_alloc!(
            "strided::cholesky_in_place",
            strided::cholesky_in_place(strided::MatMut::from(&mut buf_d).block(0, 0, n, n), 0.0)
        )
        .unwrap();
        let ls = strided::MatRef::from(&buf_d).block(0, 0, n, n);
        assert_no_alloc!(
            "strided::cholesky_solve_in_place",
            strided::cholesky_solve_in_place(
                ls,
                strided::MatMut::from(&mut buf_b).block(0, 0, n, 2)
            )
        )
        .unwrap();
        assert_no_alloc!(
            "strided::cholesky_solve_right_in_place",
            strided::cholesky_solve_right_in_place(
                ls,
                strided::MatMut::from(&mut buf_b).block(0, 0, m, n)
            )
        )
        .unwrap();
        assert_no_alloc!(
            "strided::cholesky_inverse",
            strided::cholesky_inverse(ls, strided::MatMut::from(&mut buf_c).block(0, 0, n, n))
        )
        .unwrap();
    }

    // Error paths do not allocate either.
    let mut bad = DMatrix::from_element(4, 4, f64::NAN);
    assert_no_alloc!("cholesky error", cholesky_in_place(&mut bad)).unwrap_err();
    let mut not_pd = -DMatrix::<f64>::identity(4, 4);
    assert_no_alloc!("cholesky not PD", cholesky_in_place(&mut not_pd)).unwrap_err();
    let e = assert_no_alloc!(
        "error display",
        LinalgError::NonFinite == LinalgError::NonFinite
    );
    assert!(e);
}
