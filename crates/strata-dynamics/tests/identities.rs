//! Identities of rigid-body dynamics at random states of random chains and random
//! branched trees (revolute, continuous and prismatic joints with random axes, random
//! origins, random inertias including massless links and fixed joints, 1–22 dof).
//!
//! Every property prints the largest residual it met (`cargo test -- --nocapture`).

mod common;

use common::*;
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6xX, SymmetricEigen, Vector3};
use strata_dynamics::{
    coriolis_matrix, crba, forward_dynamics, frame_jacobian, frame_jacobian_dot, frame_placement,
    frame_velocity, gravity_torque, kinetic_energy, mass_matrix_derivative, potential_energy, rnea,
    update_kinematics, Data, Model, ReferenceFrame,
};

const REFERENCES: [ReferenceFrame; 3] = [
    ReferenceFrame::LocalWorldAligned,
    ReferenceFrame::Local,
    ReferenceFrame::World,
];

/// Data after a kinematics update at `(q, q̇)`.
fn at(model: &Model, q: &DVector<f64>, qd: &DVector<f64>) -> Data {
    let mut data = Data::new(model);
    update_kinematics(model, &mut data, q, qd).unwrap();
    data
}

fn mass_matrix(model: &Model, q: &DVector<f64>) -> DMatrix<f64> {
    let mut data = at(model, q, &DVector::zeros(model.nv()));
    crba(model, &mut data);
    data.mass_matrix
}

fn jacobian(model: &Model, data: &Data, frame: usize, r: ReferenceFrame) -> Matrix6xX<f64> {
    let mut j = Matrix6xX::zeros(model.nv());
    frame_jacobian(model, data, frame, r, &mut j).unwrap();
    j
}

/// Step for central differences along a direction of norm ≤ ~√n.
const H: f64 = 1e-5;

#[test]
fn coriolis_matrix_vanishes_at_zero_velocity() {
    check_identity("C(q, 0) = 0 (exactly)", 0.0, |c| {
        let (model, q, _, _) = c.setup();
        let mut data = at(&model, &q, &DVector::zeros(model.nv()));
        coriolis_matrix(&model, &mut data);
        max_abs(&data.coriolis_matrix)
    });
}

#[test]
fn coriolis_vector_plus_gravity_is_rnea_at_zero_acceleration() {
    check_identity("C q̇ + g = RNEA(q, q̇, 0)", 1e-12, |c| {
        let (model, q, qd, _) = c.setup();
        let mut data = at(&model, &q, &qd);
        coriolis_matrix(&model, &mut data);
        gravity_torque(&model, &mut data);
        let lhs = &data.coriolis_matrix * &qd + &data.gravity_torque;
        rnea(&model, &mut data, &DVector::zeros(model.nv())).unwrap();
        rel_v(&lhs, &data.tau)
    });
}

#[test]
fn mass_matrix_derivative_is_c_plus_ct_and_matches_finite_differences() {
    check_identity("Ṁ = C + Cᵀ vs central FD of M", 1e-6, |c| {
        let (model, q, qd, _) = c.setup();
        let mut data = at(&model, &q, &qd);
        mass_matrix_derivative(&model, &mut data);
        let c_ct = &data.coriolis_matrix + data.coriolis_matrix.transpose();
        // The output of mass_matrix_derivative is exactly C + Cᵀ.
        if data.mass_matrix_dot != c_ct {
            return f64::INFINITY;
        }
        let fd = (mass_matrix(&model, &(&q + &qd * H)) - mass_matrix(&model, &(&q - &qd * H)))
            / (2.0 * H);
        rel(&data.mass_matrix_dot, &fd)
    });
}

#[test]
fn jacobian_matches_finite_differences_of_the_frame_placement() {
    check_identity("J (LWA) vs central FD of placement", 1e-7, |c| {
        let (model, q, qd, _) = c.setup();
        let n = model.nv();
        let frame = c.frame.index(model.frames().len());
        let data = at(&model, &q, &qd);
        let j = jacobian(&model, &data, frame, ReferenceFrame::LocalWorldAligned);
        let mut fd = Matrix6xX::zeros(n);
        let h = 1e-6;
        for i in 0..n {
            let mut dq = DVector::zeros(n);
            dq[i] = h;
            let xp = frame_placement(&model, &at(&model, &(&q + &dq), &qd), frame);
            let xm = frame_placement(&model, &at(&model, &(&q - &dq), &qd), frame);
            let dp = (xp.translation - xm.translation) / (2.0 * h);
            // R₊ R₋ᵀ = exp(2h [ω]) + O(h³); its skew part is sin(2h|ω|) ω/|ω| (accurate
            // for tiny angles, unlike an arccos of the trace).
            let d = xp.rotation * xm.rotation.transpose();
            let w = Vector3::new(
                d[(2, 1)] - d[(1, 2)],
                d[(0, 2)] - d[(2, 0)],
                d[(1, 0)] - d[(0, 1)],
            ) / (4.0 * h);
            fd.fixed_view_mut::<3, 1>(0, i).copy_from(&dp);
            fd.fixed_view_mut::<3, 1>(3, i).copy_from(&w);
        }
        rel6(&j, &fd)
    });
}

#[test]
fn jacobians_in_the_three_reference_frames_are_consistent() {
    check_identity("J LOCAL/WORLD from J LWA; v = J q̇", 1e-13, |c| {
        let (model, q, qd, _) = c.setup();
        let frame = c.frame.index(model.frames().len());
        let data = at(&model, &q, &qd);
        let x = frame_placement(&model, &data, frame);
        let lwa = jacobian(&model, &data, frame, ReferenceFrame::LocalWorldAligned);
        let local = jacobian(&model, &data, frame, ReferenceFrame::Local);
        let world = jacobian(&model, &data, frame, ReferenceFrame::World);
        let rt = x.rotation.transpose();
        let p = x.translation;
        let mut worst = 0.0f64;
        for i in 0..model.nv() {
            let l = lwa.fixed_view::<3, 1>(0, i).into_owned();
            let w = lwa.fixed_view::<3, 1>(3, i).into_owned();
            let ll = local.fixed_view::<3, 1>(0, i).into_owned();
            let lw = local.fixed_view::<3, 1>(3, i).into_owned();
            let wl = world.fixed_view::<3, 1>(0, i).into_owned();
            let ww = world.fixed_view::<3, 1>(3, i).into_owned();
            let scale = lwa.amax().max(1.0);
            worst = worst
                .max((ll - rt * l).amax() / scale)
                .max((lw - rt * w).amax() / scale)
                .max((wl - (l - w.cross(&p))).amax() / scale)
                .max((ww - w).amax() / scale);
        }
        let v = frame_velocity(&model, &data, frame);
        let jv = &lwa * &qd;
        worst.max((v - jv).amax() / jv.amax().max(1.0))
    });
}

#[test]
fn jacobian_derivatives_match_finite_differences() {
    check_identity("J̇ (LWA, LOCAL, WORLD) vs central FD of J", 1e-6, |c| {
        let (model, q, qd, _) = c.setup();
        let n = model.nv();
        let frame = c.frame.index(model.frames().len());
        let data = at(&model, &q, &qd);
        let dp = at(&model, &(&q + &qd * H), &qd);
        let dm = at(&model, &(&q - &qd * H), &qd);
        let mut worst = 0.0f64;
        for r in REFERENCES {
            let mut jd = Matrix6xX::zeros(n);
            frame_jacobian_dot(&model, &data, frame, r, &mut jd).unwrap();
            let fd =
                (jacobian(&model, &dp, frame, r) - jacobian(&model, &dm, frame, r)) / (2.0 * H);
            worst = worst.max(rel6(&jd, &fd));
        }
        worst
    });
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    check_identity("M = Mᵀ exactly, λ_min(M) > 0", 0.0, |c| {
        let (model, q, _, _) = c.setup();
        let m = mass_matrix(&model, &q);
        let eig = SymmetricEigen::new(m.clone()).eigenvalues;
        let lmin = eig.min();
        if lmin.is_nan() || lmin <= 1e-12 * eig.max() {
            return f64::INFINITY;
        }
        max_abs(&(&m - m.transpose()))
    });
}

#[test]
fn rnea_is_the_equation_of_motion() {
    check_identity("M q̈ + C q̇ + g = RNEA(q, q̇, q̈)", 1e-12, |c| {
        let (model, q, qd, qdd) = c.setup();
        let mut data = at(&model, &q, &qd);
        crba(&model, &mut data);
        coriolis_matrix(&model, &mut data);
        gravity_torque(&model, &mut data);
        let lhs = &data.mass_matrix * &qdd + &data.coriolis_matrix * &qd + &data.gravity_torque;
        rnea(&model, &mut data, &qdd).unwrap();
        rel_v(&lhs, &data.tau)
    });
}

#[test]
fn forward_dynamics_inverts_rnea() {
    // Forward error: bounded by cond(M)·ε; the generator keeps M reasonably conditioned.
    check_identity("FD(RNEA(q̈)) = q̈", 1e-8, |c| {
        let (model, q, qd, qdd) = c.setup();
        let mut data = at(&model, &q, &qd);
        rnea(&model, &mut data, &qdd).unwrap();
        let tau = data.tau.clone();
        forward_dynamics(&model, &mut data, &tau).unwrap();
        rel_v(&data.qdd, &qdd)
    });
}

#[test]
fn kinetic_energy_is_the_quadratic_form_of_m() {
    check_identity("T = ½ q̇ᵀ M q̇", 1e-13, |c| {
        let (model, q, qd, _) = c.setup();
        let mut data = at(&model, &q, &qd);
        crba(&model, &mut data);
        let t = 0.5 * qd.dot(&(&data.mass_matrix * &qd));
        (kinetic_energy(&model, &data) - t).abs() / t.max(1.0)
    });
}

/// `(q̇, q̈)` of the unforced motion.
fn unforced(model: &Model, data: &mut Data, q: &DVector<f64>, qd: &DVector<f64>) -> DVector<f64> {
    update_kinematics(model, data, q, qd).unwrap();
    forward_dynamics(model, data, &DVector::zeros(model.nv())).unwrap();
    data.qdd.clone()
}

/// Relative energy drift of the unforced motion after 0.25 s of classic RK4 with step `dt`.
fn rk4_energy_drift(model: &Model, q0: &DVector<f64>, qd0: &DVector<f64>, dt: f64) -> f64 {
    let mut data = Data::new(model);
    let energy = |data: &mut Data, q: &DVector<f64>, qd: &DVector<f64>| {
        update_kinematics(model, data, q, qd).unwrap();
        kinetic_energy(model, data) + potential_energy(model, data)
    };
    let e0 = energy(&mut data, q0, qd0);
    let (mut q, mut qd) = (q0.clone(), qd0.clone());
    for _ in 0..(0.25 / dt).round() as usize {
        let a1 = unforced(model, &mut data, &q, &qd);
        let (q2, v2) = (&q + &qd * (dt / 2.0), &qd + &a1 * (dt / 2.0));
        let a2 = unforced(model, &mut data, &q2, &v2);
        let (q3, v3) = (&q + &v2 * (dt / 2.0), &qd + &a2 * (dt / 2.0));
        let a3 = unforced(model, &mut data, &q3, &v3);
        let (q4, v4) = (&q + &v3 * dt, &qd + &a3 * dt);
        let a4 = unforced(model, &mut data, &q4, &v4);
        q += (&qd + &v2 * 2.0 + &v3 * 2.0 + &v4) * (dt / 6.0);
        qd += (&a1 + &a2 * 2.0 + &a3 * 2.0 + &a4) * (dt / 6.0);
    }
    let e1 = energy(&mut data, &q, &qd);
    (e1 - e0).abs() / e0.max(1e-3)
}

#[test]
fn energy_of_unforced_motion_without_gravity_is_conserved() {
    // The exact motion conserves energy, so any drift must be the integrator's: either
    // negligible (< 1e-9 relative with dt = 0.5 ms) or shrinking like RK4's O(dt⁴) — at
    // least 8× when dt is halved. (A fixed tolerance alone fails for random robots whose
    // light links spin fast enough that 1 ms is coarse; their drift still converges.)
    // Residual: min(drift(dt/2) / 1e-9, 8 · drift(dt/2) / drift(dt)), must be ≤ 1.
    check_identity("energy drift tiny or O(dt⁴) (RK4, 0.25 s)", 1.0, |c| {
        let (model, q0, qd0, _) = c.setup();
        let model = model.with_gravity(Vector3::zeros()).unwrap();
        let coarse = rk4_energy_drift(&model, &q0, &qd0, 1e-3);
        let fine = rk4_energy_drift(&model, &q0, &qd0, 5e-4);
        (fine / 1e-9).min(8.0 * fine / coarse.max(f64::MIN_POSITIVE))
    });
}

#[test]
fn potential_energy_gradient_is_gravity_torque() {
    check_identity("∂V/∂q = g (central FD)", 1e-7, |c| {
        let (model, q, qd, _) = c.setup();
        let n = model.nv();
        let mut data = at(&model, &q, &qd);
        gravity_torque(&model, &mut data);
        let h = 1e-6;
        let mut fd = DVector::zeros(n);
        for i in 0..n {
            let mut dq = DVector::zeros(n);
            dq[i] = h;
            let vp = potential_energy(&model, &at(&model, &(&q + &dq), &qd));
            let vm = potential_energy(&model, &at(&model, &(&q - &dq), &qd));
            fd[i] = (vp - vm) / (2.0 * h);
        }
        rel_v(&data.gravity_torque, &fd)
    });
}

#[test]
fn random_inertias_are_physical() {
    // The generator itself: principal moments of every full inertia obey the triangle
    // inequality, so the models are valid (and Model::from_description accepts them).
    check_identity("generator: models compile", 0.0, |c| {
        let desc = c.tree.description();
        for l in &desc.links {
            if let Some(i) = &l.inertial {
                let e = SymmetricEigen::new(i.inertia).eigenvalues;
                let m: Matrix3<f64> = i.inertia;
                if e.min() < -1e-15 || (m - m.transpose()).amax() > 0.0 {
                    return 1.0;
                }
            }
        }
        let n = Model::from_description(&desc).map_or(0, |m| m.nv());
        if (1..=MAX_DOF).contains(&n) {
            0.0
        } else {
            1.0
        }
    });
}

#[test]
fn compute_all_terms_equals_the_separate_algorithms_bit_for_bit() {
    check_identity("compute_all_terms = crba, C, Ṁ, g (bits)", 0.0, |c| {
        let (model, q, qd, _) = c.setup();
        let mut a = at(&model, &q, &qd);
        crba(&model, &mut a);
        mass_matrix_derivative(&model, &mut a);
        gravity_torque(&model, &mut a);
        let mut b = Data::new(&model);
        strata_dynamics::compute_all_terms(&model, &mut b, &q, &qd).unwrap();
        let same = a.mass_matrix == b.mass_matrix
            && a.coriolis_matrix == b.coriolis_matrix
            && a.mass_matrix_dot == b.mass_matrix_dot
            && a.gravity_torque == b.gravity_torque;
        let frame = c.frame.index(model.frames().len());
        let same_j = REFERENCES
            .iter()
            .all(|&r| jacobian(&model, &a, frame, r) == jacobian(&model, &b, frame, r));
        if same && same_j {
            0.0
        } else {
            1.0
        }
    });
}
