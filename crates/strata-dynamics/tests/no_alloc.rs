//! After `Data::new`, no algorithm allocates: a counting global allocator (this test
//! binary only) proves it for the built-in planar robot and for iCub-17 from URDF.

use nalgebra::{DVector, Matrix6xX};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use strata_dynamics::{
    coriolis_matrix, crba, forward_dynamics, frame_jacobian, frame_jacobian_dot, frame_placement,
    frame_velocity, gravity_torque, kinetic_energy, mass_matrix_derivative, potential_energy, rnea,
    update_kinematics, Data, Model, ReferenceFrame,
};

/// Counts the allocations of threads that switched counting on.
///
/// `GlobalAlloc` is an `unsafe` trait (the allocator promises to return valid memory),
/// so a custom global allocator needs `unsafe impl`; it only forwards to the system
/// allocator. This is the only `unsafe` of the crate and exists only in this test.
struct Counting;

thread_local! {
    // Const-initialised and without destructor, so reading them never allocates. The
    // count is per thread too: tests run in parallel, and one test's deliberate
    // allocations must not land in another test's window.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    if COUNTING.with(Cell::get) {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note();
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Number of allocations (and frees) made by `f` on this thread.
fn allocations(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.with(Cell::get) - before
}

/// Runs every algorithm once with counting on and asserts that none allocated.
fn check(model: &Model, frames: &[&str]) {
    let n = model.nv();
    let frames: Vec<usize> = frames
        .iter()
        .map(|f| model.frame_index(f).unwrap())
        .collect();
    let mut data = Data::new(model);
    let q = DVector::from_fn(n, |i, _| 0.3 * (i as f64 + 1.0).sin());
    let qd = DVector::from_fn(n, |i, _| 0.5 * (i as f64 * 0.7).cos());
    let qdd = DVector::from_fn(n, |i, _| 0.2 * i as f64 - 0.5);
    let tau = DVector::from_fn(n, |i, _| 1.0 - 0.1 * i as f64);
    let mut j = Matrix6xX::zeros(n);
    let mut out = 0.0;
    // Warm up (lazy one-time initialisation of the standard library, if any).
    update_kinematics(model, &mut data, &q, &qd).unwrap();
    let mut counts: Vec<(&str, usize)> = Vec::new();
    let mut count = |name, f: &mut dyn FnMut()| counts.push((name, allocations(f)));
    count("update_kinematics", &mut || {
        update_kinematics(model, &mut data, &q, &qd).unwrap()
    });
    count("crba", &mut || crba(model, &mut data));
    count("coriolis_matrix", &mut || coriolis_matrix(model, &mut data));
    count("mass_matrix_derivative", &mut || {
        mass_matrix_derivative(model, &mut data)
    });
    count("gravity_torque", &mut || gravity_torque(model, &mut data));
    count("rnea", &mut || rnea(model, &mut data, &qdd).unwrap());
    count("forward_dynamics", &mut || {
        forward_dynamics(model, &mut data, &tau).unwrap()
    });
    count("compute_all_terms", &mut || {
        strata_dynamics::compute_all_terms(model, &mut data, &q, &qd).unwrap()
    });
    for &f in &frames {
        for r in [
            ReferenceFrame::LocalWorldAligned,
            ReferenceFrame::Local,
            ReferenceFrame::World,
        ] {
            count("frame_jacobian", &mut || {
                frame_jacobian(model, &data, f, r, &mut j).unwrap()
            });
            count("frame_jacobian_dot", &mut || {
                frame_jacobian_dot(model, &data, f, r, &mut j).unwrap()
            });
        }
        count("frame_placement", &mut || {
            out += frame_placement(model, &data, f).translation.x
        });
        count("frame_velocity", &mut || {
            out += frame_velocity(model, &data, f).x
        });
    }
    count("kinetic_energy", &mut || {
        out += kinetic_energy(model, &data)
    });
    count("potential_energy", &mut || {
        out += potential_energy(model, &data)
    });
    // Errors allocate nothing either (they carry only static strings).
    let short = DVector::zeros(0);
    count("update_kinematics (error)", &mut || {
        assert!(update_kinematics(model, &mut data, &short, &qd).is_err())
    });
    assert!(out.is_finite());
    let bad: Vec<_> = counts.iter().filter(|(_, c)| *c > 0).collect();
    assert!(bad.is_empty(), "{}: allocations {bad:?}", model.name());
}

#[test]
fn the_counter_sees_allocations() {
    let n = allocations(|| {
        let v: Vec<u64> = std::hint::black_box(vec![1, 2, 3]);
        std::hint::black_box(&v);
    });
    assert!(n >= 2, "allocation and free of a Vec: counted {n}");
    // Data::new allocates, of course.
    let model = strata_dynamics::builtin::paper_planar6();
    assert!(allocations(|| drop(std::hint::black_box(Data::new(&model)))) > 0);
}

#[test]
fn planar_robot_allocates_nothing() {
    check(
        &strata_dynamics::builtin::paper_planar6(),
        &["tcp", "link3", "base"],
    );
}

#[test]
fn urdf_robot_allocates_nothing() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/third_party");
    let icub = root.join("icub/icub.urdf");
    if icub.exists() {
        let keep = [
            "torso_pitch",
            "torso_roll",
            "torso_yaw",
            "l_shoulder_pitch",
            "l_shoulder_roll",
            "l_shoulder_yaw",
            "l_elbow",
            "l_wrist_prosup",
            "l_wrist_pitch",
            "l_wrist_yaw",
            "r_shoulder_pitch",
            "r_shoulder_roll",
            "r_shoulder_yaw",
            "r_elbow",
            "r_wrist_prosup",
            "r_wrist_pitch",
            "r_wrist_yaw",
        ];
        let desc = strata_dynamics::urdf::description_from_urdf_file(&icub).unwrap();
        let locks: Vec<(String, f64)> = desc
            .joints
            .iter()
            .filter(|j| !matches!(j.kind, strata_dynamics::JointKind::Fixed))
            .filter(|j| !keep.contains(&j.name.as_str()))
            .map(|j| (j.name.clone(), 0.0))
            .collect();
        let model = Model::from_description_with_locks(&desc, &locks).unwrap();
        assert_eq!(model.nv(), 17);
        check(&model, &["l_hand", "r_hand", "chest"]);
    } else {
        eprintln!("{} not found: using a built 17-dof tree", icub.display());
        check(&built_tree(), &["left_tip", "right_tip"]);
    }
    let panda = root.join("panda/panda.urdf");
    if panda.exists() {
        let locks = [
            ("panda_finger_joint1".to_owned(), 0.0),
            ("panda_finger_joint2".to_owned(), 0.0),
        ];
        check(
            &Model::from_urdf_file_with_locks(&panda, &locks).unwrap(),
            &["panda_hand"],
        );
        // With the fingers free: a mimic joint (per-body results reduced to q).
        check(
            &Model::from_urdf_file(&panda).unwrap(),
            &["panda_hand", "panda_rightfinger"],
        );
    }
}

#[test]
fn built_tree_allocates_nothing() {
    check(&built_tree(), &["left_tip", "right_tip"]);
}

/// A 17-dof upper body made with the builder: 3-dof torso, two 7-dof arms.
fn built_tree() -> Model {
    use nalgebra::{Matrix3, Vector3};
    use strata_dynamics::{JointKind, LinkInertial, RobotBuilder, Transform};
    let body = |m: f64| {
        Some(LinkInertial {
            mass: m,
            com: Vector3::new(0.01, 0.02, 0.1),
            inertia: Matrix3::from_diagonal(&Vector3::new(0.02, 0.03, 0.01)) * m,
        })
    };
    let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
    let mut b = RobotBuilder::new("tree17").link("root", None);
    let mut parent = "root".to_owned();
    for (k, axis) in axes.iter().enumerate() {
        let name = format!("torso{k}");
        b = b.link(&name, body(3.0)).joint(
            &format!("torso_j{k}"),
            JointKind::Revolute { axis: *axis },
            &parent,
            &name,
            Transform::from_xyz_rpy([0.0, 0.0, 0.1], [0.0; 3]),
        );
        parent = name;
    }
    for (side, y) in [("left", 0.2), ("right", -0.2)] {
        let mut p = parent.clone();
        for k in 0..7 {
            let name = format!("{side}{k}");
            let origin = if k == 0 {
                [0.0, y, 0.3]
            } else {
                [0.0, 0.0, 0.15]
            };
            b = b.link(&name, body(1.0)).joint(
                &format!("{side}_j{k}"),
                JointKind::Revolute {
                    axis: axes[(k + 1) % 3],
                },
                &p,
                &name,
                Transform::from_xyz_rpy(origin, [0.1 * k as f64, 0.0, 0.0]),
            );
            p = name;
        }
        b = b.link(&format!("{side}_tip"), None).joint(
            &format!("{side}_tip_joint"),
            JointKind::Fixed,
            &p,
            &format!("{side}_tip"),
            Transform::from_xyz_rpy([0.0, 0.0, 0.1], [0.0; 3]),
        );
    }
    let model = Model::from_description(&b.build()).unwrap();
    assert_eq!(model.nv(), 17);
    model
}
