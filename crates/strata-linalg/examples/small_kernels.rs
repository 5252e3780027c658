//! Repeats one small strided kernel, for instruction counts with
//! `valgrind --tool=callgrind` (run with two repetition counts and difference the totals
//! to get the cost of one call). The controller's step is dominated by such calls.
//!
//! `cargo run --release -p strata-linalg --example small_kernels -- KERNEL SHAPE... REPS`
//! - `gemm OPA M K N REPS`: `c = op(a) b` with `op(a)` `M × K` (`OPA` is `n` or `t`);
//! - `cholesky N REPS`, `inverse N REPS`, `solve N REPS` on an `N × N` positive definite
//!   matrix (factor, inverse from the factor, solve for one right-hand side).

use nalgebra::DMatrix;
use std::hint::black_box;
use strata_linalg::strided::{
    cholesky_in_place, cholesky_inverse, cholesky_solve_in_place, gemm, MatMut, MatRef,
};
use strata_linalg::Op;

fn usage() -> ! {
    eprintln!("usage: small_kernels gemm n|t M K N REPS | cholesky|inverse|solve N REPS");
    std::process::exit(2)
}

fn number(s: Option<String>) -> usize {
    s.and_then(|s| s.parse().ok()).unwrap_or_else(|| usage())
}

fn main() {
    let mut args = std::env::args().skip(1);
    let kernel = args.next().unwrap_or_else(|| usage());
    if kernel == "gemm" {
        let op = match args.next().as_deref() {
            Some("n") => Op::N,
            Some("t") => Op::T,
            _ => usage(),
        };
        let (m, k, n, reps) = (
            number(args.next()),
            number(args.next()),
            number(args.next()),
            number(args.next()),
        );
        let a = match op {
            Op::N => DMatrix::from_element(m, k, 0.5),
            Op::T => DMatrix::from_element(k, m, 0.5),
        };
        let b = DMatrix::from_element(k, n, 0.25);
        let mut c = DMatrix::zeros(m, n);
        for _ in 0..reps {
            gemm(
                1.0,
                MatRef::from(black_box(&a)),
                op,
                MatRef::from(black_box(&b)),
                Op::N,
                0.0,
                MatMut::from(&mut c),
            )
            .expect("shapes match");
        }
        println!("{}", c[0]);
        return;
    }
    let (n, reps) = (number(args.next()), number(args.next()));
    let b = DMatrix::from_fn(n, n, |i, j| 1.0 / (1.0 + i as f64 + j as f64));
    let a = &b * b.transpose() + DMatrix::identity(n, n);
    let mut l = a.clone();
    cholesky_in_place(MatMut::from(&mut l), 0.0).expect("positive definite");
    let (mut out, mut x, mut w) = (
        DMatrix::zeros(n, n),
        DMatrix::from_element(n, 1, 1.0),
        a.clone(),
    );
    for _ in 0..reps {
        match kernel.as_str() {
            "cholesky" => {
                w.copy_from(black_box(&a));
                cholesky_in_place(MatMut::from(&mut w), 0.0).expect("positive definite");
            }
            "inverse" => cholesky_inverse(MatRef::from(black_box(&l)), MatMut::from(&mut out))
                .expect("shapes match"),
            "solve" => cholesky_solve_in_place(MatRef::from(black_box(&l)), MatMut::from(&mut x))
                .expect("shapes match"),
            _ => usage(),
        }
    }
    println!("{} {} {}", w[0], out[0], x[0]);
}
