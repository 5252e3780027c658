//! Mimic joints: the model with followers is the constrained system of the model with
//! every joint free, `q_free = G q + o` (`G[b, dof_b] = multiplier_b`), so its dynamics
//! are `Gᵀ M G`, `Gᵀ C G`, `Gᵀ g`, `Gᵀ τ`, `J G`, `J̇ G`. (The values against Pinocchio
//! are in `tests/fixtures/{panda_mimic,mimic6}.json`.)

use nalgebra::{DMatrix, DVector, Matrix6xX};
use std::path::PathBuf;
use strata_dynamics::*;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn mimic6() -> RobotDescription {
    urdf::description_from_urdf_file(root().join("robots/mimic6/mimic6.urdf")).unwrap()
}

/// The same robot with every joint free.
fn freed(desc: &RobotDescription) -> Model {
    let mut free = desc.clone();
    for j in &mut free.joints {
        j.mimic = None;
    }
    Model::from_description(&free).unwrap()
}

/// `G` and `o` of the model (free-model coordinates are the model's body indices).
fn map(model: &Model) -> (DMatrix<f64>, DVector<f64>) {
    let nb = model.nbodies();
    let mut g = DMatrix::zeros(nb, model.nv());
    let mut o = DVector::zeros(nb);
    for (b, body) in model.bodies().iter().enumerate() {
        g[(b, body.dof)] = body.multiplier;
        o[b] = body.offset;
    }
    (g, o)
}

fn diff(a: [[f64; 4]; 4], b: [[f64; 4]; 4]) -> f64 {
    let rows = a.iter().zip(&b);
    rows.flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs()))
        .fold(0.0, f64::max)
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(1.0)
}

fn col(v: &DVector<f64>) -> DMatrix<f64> {
    DMatrix::from_column_slice(v.len(), 1, v.as_slice())
}

fn jac(model: &Model, data: &Data, f: usize, r: ReferenceFrame, dot: bool) -> DMatrix<f64> {
    let mut j = Matrix6xX::zeros(model.nv());
    if dot {
        frame_jacobian_dot(model, data, f, r, &mut j).unwrap();
    } else {
        frame_jacobian(model, data, f, r, &mut j).unwrap();
    }
    DMatrix::from_column_slice(6, model.nv(), j.as_slice())
}

#[test]
fn mimic6_is_the_constrained_free_model() {
    let desc = mimic6();
    let model = Model::from_description(&desc).unwrap();
    let free = freed(&desc);
    assert_eq!(model.joint_names().collect::<Vec<_>>(), ["j1", "j2", "j4"]);
    assert_eq!(model.nbodies(), 6);
    let bodies: Vec<_> = model
        .bodies()
        .iter()
        .map(|b| (b.joint_name.as_str(), b.dof))
        .collect();
    assert_eq!(
        bodies,
        [
            ("j1", 0),
            ("j2", 1),
            ("j3", 1),
            ("j4", 2),
            ("j6", 1),
            ("j5", 2)
        ]
    );
    let (g, o) = map(&model);
    let (mut data, mut fdata) = (Data::new(&model), Data::new(&free));
    let states = [
        ([0.3, -0.7, 0.05], [0.9, -1.3, 0.4], [0.2, 0.5, -1.0]),
        ([-1.1, 0.4, -0.12], [-0.5, 0.8, -0.7], [1.0, -0.3, 0.6]),
    ];
    let mut worst = 0.0f64;
    for (q, qd, qdd) in states {
        let (q, qd, qdd) = (
            DVector::from_column_slice(&q),
            DVector::from_column_slice(&qd),
            DVector::from_column_slice(&qdd),
        );
        let (fq, fqd, fqdd) = (&g * &q + &o, &g * &qd, &g * &qdd);
        update_kinematics(&model, &mut data, &q, &qd).unwrap();
        update_kinematics(&free, &mut fdata, &fq, &fqd).unwrap();
        crba(&model, &mut data);
        crba(&free, &mut fdata);
        mass_matrix_derivative(&model, &mut data);
        mass_matrix_derivative(&free, &mut fdata);
        gravity_torque(&model, &mut data);
        gravity_torque(&free, &mut fdata);
        rnea(&model, &mut data, &qdd).unwrap();
        rnea(&free, &mut fdata, &fqdd).unwrap();
        let gt = g.transpose();
        let pairs = [
            (data.mass_matrix.clone(), &gt * &fdata.mass_matrix * &g),
            (
                data.coriolis_matrix.clone(),
                &gt * &fdata.coriolis_matrix * &g,
            ),
            (
                data.mass_matrix_dot.clone(),
                &gt * &fdata.mass_matrix_dot * &g,
            ),
            (
                col(&data.gravity_torque),
                col(&(&gt * &fdata.gravity_torque)),
            ),
            (col(&data.tau), col(&(&gt * &fdata.tau))),
        ];
        for (ours, want) in &pairs {
            worst = worst.max(rel(ours, want));
        }
        assert_eq!(
            data.mass_matrix,
            data.mass_matrix.transpose(),
            "M exactly symmetric"
        );
        for name in ["tip3", "tip5", "l6", "l2", "j3", "base"] {
            let (f, ff) = (
                model.frame_index(name).unwrap(),
                free.frame_index(name).unwrap(),
            );
            for r in [
                ReferenceFrame::World,
                ReferenceFrame::Local,
                ReferenceFrame::LocalWorldAligned,
            ] {
                for dot in [false, true] {
                    let want = jac(&free, &fdata, ff, r, dot) * &g;
                    worst = worst.max(rel(&jac(&model, &data, f, r, dot), &want));
                }
            }
            let p = frame_placement(&model, &data, f).homogeneous();
            let fp = frame_placement(&free, &fdata, ff).homogeneous();
            worst = worst.max(diff(p, fp));
        }
        worst = worst.max((kinetic_energy(&model, &data) - kinetic_energy(&free, &fdata)).abs());
        worst =
            worst.max((potential_energy(&model, &data) - potential_energy(&free, &fdata)).abs());
        let ke = 0.5 * qd.dot(&(&data.mass_matrix * &qd));
        worst = worst.max((kinetic_energy(&model, &data) - ke).abs());
        // The one-pass bundle gives the same numbers bit for bit.
        let (m, c, md, gv) = (
            data.mass_matrix.clone(),
            data.coriolis_matrix.clone(),
            data.mass_matrix_dot.clone(),
            data.gravity_torque.clone(),
        );
        compute_all_terms(&model, &mut data, &q, &qd).unwrap();
        assert_eq!(
            (m, c, md, gv),
            (
                data.mass_matrix.clone(),
                data.coriolis_matrix.clone(),
                data.mass_matrix_dot.clone(),
                data.gravity_torque.clone()
            )
        );
        // Forward dynamics inverts RNEA.
        rnea(&model, &mut data, &qdd).unwrap();
        let tau = data.tau.clone();
        forward_dynamics(&model, &mut data, &tau).unwrap();
        worst = worst.max((&data.qdd - &qdd).amax());
    }
    assert!(
        worst < 1e-12,
        "largest deviation from the reduced free model: {worst:e}"
    );
}

#[test]
fn gravity_and_jacobian_are_derivatives_along_q() {
    let model = Model::from_description(&mimic6()).unwrap();
    let mut data = Data::new(&model);
    let q = DVector::from_column_slice(&[0.4, -0.6, 0.07]);
    let zero = DVector::zeros(3);
    update_kinematics(&model, &mut data, &q, &zero).unwrap();
    gravity_torque(&model, &mut data);
    let tip = model.frame_index("tip3").unwrap();
    let j = jac(&model, &data, tip, ReferenceFrame::LocalWorldAligned, false);
    let h = 1e-6;
    for i in 0..3 {
        let mut at = |s: f64| {
            let mut qq = q.clone();
            qq[i] += s * h;
            update_kinematics(&model, &mut data, &qq, &zero).unwrap();
            (
                potential_energy(&model, &data),
                frame_placement(&model, &data, tip).translation,
            )
        };
        let ((vp, pp), (vm, pm)) = (at(1.0), at(-1.0));
        let dv = (vp - vm) / (2.0 * h);
        let dp = (pp - pm) / (2.0 * h);
        assert!((dv - data.gravity_torque[i]).abs() < 1e-7, "g[{i}]");
        for r in 0..3 {
            assert!((dp[r] - j[(r, i)]).abs() < 1e-7, "J[{r}, {i}]");
        }
    }
}

fn panda() -> PathBuf {
    root().join("robots/third_party/panda/panda.urdf")
}

#[test]
fn panda_fingers_are_one_coordinate() {
    let model = Model::from_urdf_file(panda()).unwrap();
    assert_eq!(model.nv(), 8);
    assert_eq!(model.joint_names().last(), Some("panda_finger_joint1"));
    assert_eq!(
        model.mimic_joints().collect::<Vec<_>>(),
        [("panda_finger_joint2", "panda_finger_joint1", 1.0, 0.0)]
    );
    match model.joint_index("panda_finger_joint2") {
        Err(e @ DynamicsError::MimicJoint { .. }) => {
            assert!(e.to_string().contains("use 'panda_finger_joint1'"), "{e}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn locking_a_source_locks_its_followers() {
    let lock = |locks: &[(&str, f64)]| {
        let locks: Vec<(String, f64)> = locks.iter().map(|(n, v)| (n.to_string(), *v)).collect();
        Model::from_urdf_file_with_locks(panda(), &locks)
    };
    let source = lock(&[("panda_finger_joint1", 0.02)]).unwrap();
    assert_eq!(source.nv(), 7);
    assert!(!source.has_mimic());
    // Listing the follower at the position its source gives it is the same model.
    let both = lock(&[("panda_finger_joint1", 0.02), ("panda_finger_joint2", 0.02)]).unwrap();
    assert_eq!(source, both);
    let err = lock(&[("panda_finger_joint2", 0.0)]).unwrap_err();
    assert!(
        matches!(&err, DynamicsError::LockedFollower { joint, source_joint }
            if joint == "panda_finger_joint2" && source_joint == "panda_finger_joint1"),
        "{err:?}"
    );
    assert!(
        err.to_string()
            .contains("lock 'panda_finger_joint1' instead"),
        "{err}"
    );
    let err = lock(&[("panda_finger_joint1", 0.02), ("panda_finger_joint2", 0.0)]).unwrap_err();
    assert!(err.to_string().contains("puts it at 0.02"), "{err}");
    // The follower's child is where the source puts it.
    let (mut data, f) = (
        Data::new(&source),
        source.frame_index("panda_rightfinger").unwrap(),
    );
    let free = Model::from_urdf_file(panda()).unwrap();
    let (mut fdata, ff) = (
        Data::new(&free),
        free.frame_index("panda_rightfinger").unwrap(),
    );
    let q = DVector::from_column_slice(&[0.1, -0.2, 0.3, -1.5, 0.2, 1.1, 0.4]);
    let mut fq = DVector::zeros(8);
    fq.rows_mut(0, 7).copy_from(&q);
    fq[7] = 0.02;
    update_kinematics(&source, &mut data, &q, &DVector::zeros(7)).unwrap();
    update_kinematics(&free, &mut fdata, &fq, &DVector::zeros(8)).unwrap();
    let d = diff(
        frame_placement(&source, &data, f).homogeneous(),
        frame_placement(&free, &fdata, ff).homogeneous(),
    );
    assert!(d < 1e-15, "{d:e}");
}

fn chain(mimics: &[(&str, &str, f64, f64)]) -> RobotDescription {
    let mass = Some(LinkInertial {
        mass: 1.0,
        com: nalgebra::Vector3::new(0.1, 0.0, 0.0),
        inertia: nalgebra::Matrix3::identity() * 0.01,
    });
    let mut b = RobotBuilder::new("chain").link("base", None);
    let mut parent = "base".to_owned();
    for (k, name) in ["a", "b", "c", "d"].iter().enumerate() {
        let child = format!("l{k}");
        b = b.link(&child, mass).joint(
            name,
            JointKind::Revolute {
                axis: nalgebra::Vector3::z(),
            },
            &parent,
            &child,
            Transform::from_xyz_rpy([0.2, 0.0, 0.0], [0.0, 0.3, 0.0]),
        );
        if let Some(&(_, source, m, o)) = mimics.iter().find(|(f, ..)| f == name) {
            b = b.mimic(source, m, o);
        }
        parent = child;
    }
    b.build()
}

#[test]
fn chains_of_mimics_compose() {
    // c follows b (q_c = 2 q_b + 0.1), b follows a (q_b = −0.5 q_a + 0.3):
    // q_c = −q_a + 0.7.
    let model =
        Model::from_description(&chain(&[("c", "b", 2.0, 0.1), ("b", "a", -0.5, 0.3)])).unwrap();
    assert_eq!(model.joint_names().collect::<Vec<_>>(), ["a", "d"]);
    let c = &model.bodies()[2];
    assert_eq!((c.dof, c.mimics.as_deref()), (0, Some("a")));
    assert!((c.multiplier + 1.0).abs() < 1e-15 && (c.offset - 0.7).abs() < 1e-15);
}

#[test]
fn bad_mimics_are_errors() {
    let err = |d: RobotDescription| Model::from_description(&d).unwrap_err().to_string();
    let e = err(chain(&[("b", "nope", 1.0, 0.0)]));
    assert!(
        e.contains("joint 'b' <mimic>") && e.contains("unknown joint 'nope'"),
        "{e}"
    );
    let e = err(chain(&[("b", "c", 1.0, 0.0), ("c", "b", 1.0, 0.0)]));
    assert!(e.contains("cycle"), "{e}");
    let e = err(chain(&[("b", "a", f64::NAN, 0.0)]));
    assert!(e.contains("non-finite"), "{e}");
    let mut d = chain(&[("b", "a", 1.0, 0.0)]);
    d.joints[0].kind = JointKind::Fixed;
    let e = err(d);
    assert!(e.contains("a fixed joint"), "{e}");
    // A <mimic> on a fixed joint means nothing.
    let mut d = chain(&[("b", "a", 1.0, 0.0)]);
    d.joints[1].kind = JointKind::Fixed;
    assert_eq!(Model::from_description(&d).unwrap().nv(), 3);
}
