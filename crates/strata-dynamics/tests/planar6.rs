//! The built-in planar robot of the paper (`builtin::paper_planar6`) against the
//! conventions of the paper's simulation (scenario `paper-sim`, Table I of Dietrich et
//! al.), computed independently here by hand-written planar kinematics, and against its
//! URDF twin `robots/planar6`.

use nalgebra::{DMatrix, DVector, Matrix6xX, Vector2, Vector3};
use proptest::prelude::*;
use strata_dynamics::builtin::{paper_planar6, PAPER_PLANAR6_Q0, PAPER_PLANAR6_TCP};
use strata_dynamics::{
    crba, frame_jacobian, frame_placement, gravity_torque, kinetic_energy, update_kinematics, Data,
    Model, ReferenceFrame,
};

/// Planar kinematics of paper-sim.md: positions of the six point masses and the TCP,
/// and their Jacobians (2 × 6), written out from the scenario text.
struct Planar {
    masses: Vec<(Vector2<f64>, DMatrix<f64>)>,
    tcp: (Vector2<f64>, DMatrix<f64>),
}

fn planar(q: &[f64]) -> Planar {
    let e = |t: f64| Vector2::new(t.sin(), t.cos());
    let de = |t: f64| Vector2::new(t.cos(), -t.sin());
    let theta: Vec<f64> = (2..=6).map(|k| q[1..k].iter().sum()).collect(); // θ_2..θ_6
                                                                           // A point on link k (2..=6) at distance `s` from its joint.
    let point = |k: usize, s: f64| {
        let mut p = Vector2::new(q[0], 0.25);
        let mut jac = DMatrix::zeros(2, 6);
        jac[(0, 0)] = 1.0;
        for m in 2..=k {
            let len = if m == k { s } else { 0.5 };
            let t = theta[m - 2];
            p += e(t) * len;
            // θ_m depends on q_2..q_m with unit weights.
            for col in 1..m {
                jac[(0, col)] += de(t)[0] * len;
                jac[(1, col)] += de(t)[1] * len;
            }
        }
        (p, jac)
    };
    let mut leg = DMatrix::zeros(2, 6);
    leg[(0, 0)] = 1.0;
    let mut masses = vec![(Vector2::new(q[0], 0.125), leg)];
    for k in 2..=6 {
        masses.push(point(k, 0.25));
    }
    Planar {
        masses,
        tcp: point(6, 0.5),
    }
}

fn q0() -> DVector<f64> {
    DVector::from_column_slice(&PAPER_PLANAR6_Q0)
}

fn jacobian(model: &Model, data: &Data, r: ReferenceFrame) -> Matrix6xX<f64> {
    let tcp = model.frame_index(PAPER_PLANAR6_TCP).unwrap();
    let mut j = Matrix6xX::zeros(model.nv());
    frame_jacobian(model, data, tcp, r, &mut j).unwrap();
    j
}

#[test]
fn initial_configuration_matches_table_one() {
    let model = paper_planar6();
    let mut data = Data::new(&model);
    update_kinematics(&model, &mut data, &q0(), &DVector::zeros(6)).unwrap();
    let tcp = model.frame_index(PAPER_PLANAR6_TCP).unwrap();
    let p = frame_placement(&model, &data, tcp).translation;
    assert!(
        (p - Vector3::new(1.34, 2.29, 0.0)).amax() < 1e-12,
        "TCP {p}"
    );
    let sum: f64 = PAPER_PLANAR6_Q0[1..].iter().sum();
    assert!((sum - 0.65).abs() < 1e-12, "Σq = {sum}");
    assert_eq!(PAPER_PLANAR6_Q0[0], 0.4);
    assert_eq!(PAPER_PLANAR6_Q0[1], -0.4);

    let j = jacobian(&model, &data, ReferenceFrame::LocalWorldAligned);
    // Axis −z: the angular z row is −(0, 1, 1, 1, 1, 1); rows z, ωx, ωy vanish.
    for c in 0..6 {
        let expect = if c == 0 { 0.0 } else { -1.0 };
        assert_eq!(j[(5, c)], expect);
        for r in 2..5 {
            assert!(j[(r, c)].abs() < 1e-15);
        }
    }
    // 3×6 planar Jacobian, rows (x, y, Σq₂…₆).
    let mut j3 = DMatrix::zeros(3, 6);
    for c in 0..6 {
        j3[(0, c)] = j[(0, c)];
        j3[(1, c)] = j[(1, c)];
        j3[(2, c)] = -j[(5, c)];
    }
    let m_kin = (&j3 * j3.transpose()).determinant().sqrt();
    assert!((m_kin - 1.89).abs() < 1e-12, "m_kin = {m_kin}");
    eprintln!(
        "[residual] paper-sim at q0: TCP {:.1e}, Σq {:.1e}, m_kin {:.1e}",
        (p - Vector3::new(1.34, 2.29, 0.0)).amax(),
        (sum - 0.65).abs(),
        (m_kin - 1.89).abs()
    );
    // The same from the hand-written kinematics.
    let hand = planar(&PAPER_PLANAR6_Q0);
    let mut h3 = DMatrix::zeros(3, 6);
    h3.view_mut((0, 0), (2, 6)).copy_from(&hand.tcp.1);
    for c in 1..6 {
        h3[(2, c)] = 1.0;
    }
    assert!((&h3 - &j3).amax() < 1e-14);
    assert!((hand.tcp.0 - Vector2::new(1.34, 2.29)).amax() < 1e-12);
}

fn state() -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    (
        prop::collection::vec(-3.2..3.2f64, 6),
        prop::collection::vec(-2.0..2.0f64, 6),
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(0x5354_5241_5441), ..ProptestConfig::default() })]

    /// Kinetic energy Σ ½ m ‖ṗ_k‖² with point velocities ṗ_k = J_k q̇ of the hand-written
    /// kinematics; also M = Σ m J_kᵀ J_k, the TCP position and its Jacobian.
    #[test]
    fn kinematics_and_kinetic_energy_match_hand_written_planar_model((q, qd) in state()) {
        let model = paper_planar6();
        let mut data = Data::new(&model);
        let (qv, qdv) = (DVector::from_column_slice(&q), DVector::from_column_slice(&qd));
        update_kinematics(&model, &mut data, &qv, &qdv).unwrap();
        crba(&model, &mut data);
        let hand = planar(&q);
        let t_hand: f64 = hand.masses.iter().map(|(_, jk)| 0.5 * (jk * &qdv).norm_squared()).sum();
        let t = kinetic_energy(&model, &data);
        prop_assert!((t - t_hand).abs() <= 1e-13 * t_hand.max(1.0), "T {t} vs {t_hand}");
        let m_hand: DMatrix<f64> = hand.masses.iter().map(|(_, jk)| jk.transpose() * jk).sum();
        prop_assert!((&data.mass_matrix - &m_hand).amax() < 1e-13);
        let tcp = model.frame_index(PAPER_PLANAR6_TCP).unwrap();
        let p = frame_placement(&model, &data, tcp).translation;
        prop_assert!((p.xy() - hand.tcp.0).amax() < 1e-13 && p.z == 0.0);
        let j = jacobian(&model, &data, ReferenceFrame::LocalWorldAligned);
        prop_assert!((j.rows(0, 2).into_owned() - &hand.tcp.1).amax() < 1e-13);
        // Point masses along the bars: the centre of mass of the moving bodies.
        let com_hand: Vector2<f64> = hand.masses.iter().map(|(p, _)| *p).sum::<Vector2<f64>>() / 6.0;
        let first_moment: Vector3<f64> = (0..6).map(|i| {
            let b = &model.bodies()[i];
            let x = data.body_placement(i);
            x.rotation * b.inertia.first_moment + x.translation * b.inertia.mass
        }).sum();
        prop_assert!((first_moment.xy() / 6.0 - com_hand).amax() < 1e-13);
    }
}

fn urdf_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/planar6/planar6.urdf")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(0x5354_5241_5441), ..ProptestConfig::default() })]

    /// The URDF twin of the built-in robot gives the same M, g and TCP Jacobians.
    #[test]
    fn urdf_model_equals_builtin((q, qd) in state()) {
        let path = urdf_path();
        if !path.exists() {
            eprintln!("skipped: {} not found", path.display());
            return Ok(());
        }
        let gravity = Vector3::new(0.0, -9.81, 0.0);
        let builtin = paper_planar6().with_gravity(gravity).unwrap();
        let urdf = Model::from_urdf_file(&path).unwrap().with_gravity(gravity).unwrap();
        prop_assert_eq!(urdf.nv(), 6);
        prop_assert!(builtin.joint_names().eq(urdf.joint_names()));
        let (qv, qdv) = (DVector::from_column_slice(&q), DVector::from_column_slice(&qd));
        let mut worst = 0.0f64;
        let eval = |model: &Model| {
            let mut data = Data::new(model);
            update_kinematics(model, &mut data, &qv, &qdv).unwrap();
            crba(model, &mut data);
            gravity_torque(model, &mut data);
            let tcp = model.frame_index(PAPER_PLANAR6_TCP).unwrap();
            (
                data.mass_matrix.clone(),
                data.gravity_torque.clone(),
                jacobian(model, &data, ReferenceFrame::LocalWorldAligned),
                jacobian(model, &data, ReferenceFrame::Local),
                frame_placement(model, &data, tcp),
            )
        };
        let (a, b) = (eval(&builtin), eval(&urdf));
        worst = worst.max((&a.0 - &b.0).amax()).max((&a.1 - &b.1).amax());
        worst = worst.max((&a.2 - &b.2).amax()).max((&a.3 - &b.3).amax());
        worst = worst.max((a.4.translation - b.4.translation).amax());
        worst = worst.max((a.4.rotation - b.4.rotation).amax());
        prop_assert!(worst < 1e-13, "builtin vs URDF differ by {worst:e}");
    }
}
