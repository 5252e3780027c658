//! Repeats one strided product, for instruction counts with callgrind.
//! `cargo run --release -p strata-linalg --example kernel_loop -- m n k reps [nn|tn]`
use nalgebra::DMatrix;
use std::hint::black_box;
use strata_linalg::strided::{gemm, MatMut, MatRef};
use strata_linalg::Op;

fn main() {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .take(4)
        .map(|s| s.parse().expect("m n k reps"))
        .collect();
    let (m, n, k, reps) = (a[0], a[1], a[2], a[3]);
    let tn = std::env::args().nth(5).as_deref() == Some("tn");
    let am = if tn {
        DMatrix::from_fn(k, m, |i, j| (i + 2 * j) as f64 * 0.01)
    } else {
        DMatrix::from_fn(m, k, |i, j| (i + 2 * j) as f64 * 0.01)
    };
    let b = DMatrix::from_fn(k, n, |i, j| (2 * i + j) as f64 * 0.01);
    let mut c = DMatrix::zeros(m, n);
    let op = if tn { Op::T } else { Op::N };
    let t0 = std::time::Instant::now();
    for _ in 0..reps {
        gemm(
            1.0,
            MatRef::from(black_box(&am)),
            op,
            MatRef::from(&b),
            Op::N,
            0.0,
            MatMut::from(&mut c),
        )
        .unwrap();
        black_box(&mut c);
    }
    let dt = t0.elapsed().as_secs_f64() / reps as f64;
    println!(
        "{m}x{k} * {k}x{n}: {:.1} ns, {:.2} flop-pairs/ns",
        dt * 1e9,
        (m * n * k) as f64 / (dt * 1e9)
    );
}
