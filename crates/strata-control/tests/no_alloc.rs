//! One controller step allocates nothing (counting global allocator), for the paper's
//! 5-level planar hierarchy and the 17-DOF upper body with three levels.

mod common;

use nalgebra::DVector;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use strata_control::*;
use strata_dynamics::builtin;

struct Counting;

thread_local! {
    // Per thread and const-initialised (reading it never allocates): the test harness's
    // own threads must not be counted.
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    ALLOCS.with(|a| a.set(a.get() + 1));
}

// SAFETY: `unsafe impl GlobalAlloc` is the only way to observe allocations; every call
// is forwarded unchanged to the system allocator, we only count.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

fn count(f: impl FnOnce()) -> usize {
    let before = ALLOCS.with(Cell::get);
    f();
    ALLOCS.with(Cell::get) - before
}

#[test]
fn control_step_does_not_allocate() {
    for kind in [
        ControllerKind::Classical,
        ControllerKind::LocalTanks,
        ControllerKind::GlobalTank,
    ] {
        let mut c = common::planar_controller(kind);
        let q = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
        let qd = DVector::from_element(6, 0.3);
        c.step(&q, &qd).unwrap();
        let mut s = vec![0.0; c.state_len()];
        let n = count(|| {
            for _ in 0..10 {
                c.step(&q, &qd).unwrap();
                c.evaluate(&q, &qd).unwrap();
                c.write_state(&mut s).unwrap();
                c.read_state(&s).unwrap();
                c.write_state_derivative(&mut s).unwrap();
                c.latch_clutch();
                c.release_clutch();
            }
        });
        assert_eq!(n, 0, "planar {kind:?}: {n} allocations");

        // Along a moving path, so the warm-started damping design really iterates.
        let (mut c, q0) = common::icub_controller(kind);
        let states = common::moving_states(&q0, 20);
        c.step(&states[0].0, &states[0].1).unwrap();
        let n = count(|| {
            for (q, qd) in &states {
                c.step(q, qd).unwrap();
            }
        });
        assert_eq!(n, 0, "icub17 {kind:?}: {n} allocations");

        // Two levels only: a residual damping level takes the 3 directions left.
        let (model, mut cfg) = common::planar_config(kind);
        cfg.levels.truncate(2);
        let mut c = Controller::new(model, cfg).unwrap();
        let q = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
        let qd = DVector::from_element(6, 0.3);
        c.step(&q, &qd).unwrap();
        assert_eq!(
            c.diagnostics().hierarchy().residual().map(|r| r.rank()),
            Some(3)
        );
        let n = count(|| {
            for _ in 0..10 {
                c.step(&q, &qd).unwrap();
            }
        });
        assert_eq!(
            n, 0,
            "planar, 2 levels + residual, {kind:?}: {n} allocations"
        );

        // More levels than joints (the paper's five, then its levels 2–5 again, which get
        // rank 0).
        let (model, mut cfg) = common::planar_config(kind);
        cfg.levels.extend(
            presets::paper_simulation_levels(&model)
                .unwrap()
                .into_iter()
                .skip(1),
        );
        let mut c = Controller::new(model, cfg).unwrap();
        c.step(&q, &qd).unwrap();
        let n = count(|| {
            for _ in 0..10 {
                c.step(&q, &qd).unwrap();
            }
        });
        assert_eq!(n, 0, "planar, 9 levels, {kind:?}: {n} allocations");
    }
}
