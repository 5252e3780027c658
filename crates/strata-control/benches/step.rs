//! One full controller step (dynamics + decoupling + τ_μ + tanks): the paper's
//! simulation (6 DOF, 5 levels) and the 17-DOF upper body with the experiment's 3
//! levels, for the three control laws.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DVector;
use std::hint::black_box;
use strata_control::*;
use strata_dynamics::builtin;

#[path = "../tests/common/mod.rs"]
mod common;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("controller_step");
    for (name, kind) in [
        ("classical", ControllerKind::Classical),
        ("local", ControllerKind::LocalTanks),
        ("global", ControllerKind::GlobalTank),
    ] {
        // Each iteration steps to the next state of a smooth path (1 kHz), so warm starts
        // see the changes of a real motion rather than a repeated state.
        let mut ctrl = common::planar_controller(kind);
        let q = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
        let states = common::moving_states(&q, 1000);
        let mut k = 0;
        g.bench_function(format!("planar6_5levels/{name}"), |b| {
            b.iter(|| {
                let (q, qd) = &states[k % states.len()];
                k += 1;
                ctrl.step(black_box(q), black_box(qd)).unwrap();
            })
        });
        let (mut ctrl, q0) = common::icub_controller(kind);
        let states = common::moving_states(&q0, 1000);
        let mut k = 0;
        g.bench_function(format!("icub17_3levels/{name}"), |b| {
            b.iter(|| {
                let (q, qd) = &states[k % states.len()];
                k += 1;
                ctrl.step(black_box(q), black_box(qd)).unwrap();
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
