//! Passivity in discrete time at the controller's port: with the torque held over each
//! sample, the controller's storage falls at least by the energy it delivered,
//! `S_c(k+1) − S_c(k) ≤ −(τ_kᵀ Δq − ΔU_g)`, at every sample — except by what the tanks
//! could not pay, which the energy report books as the port deficit. Checked in closed
//! loop with a zero-order-hold plant, also one whose masses and gravity the controller
//! does not know.

mod common;

use nalgebra::{DVector, Vector3};
use strata_control::{Controller, ControllerKind};
use strata_dynamics::{self as dynamics, Data, Model};

/// The plant's state after `h` under the held torque `tau` (RK4 in `steps` sub-steps).
fn hold(
    plant: &Model,
    data: &mut Data,
    q: &mut DVector<f64>,
    qd: &mut DVector<f64>,
    tau: &DVector<f64>,
    h: f64,
    steps: usize,
) {
    let dt = h / steps as f64;
    let mut acc = |q: &DVector<f64>, qd: &DVector<f64>| {
        dynamics::update_kinematics(plant, data, q, qd).unwrap();
        dynamics::forward_dynamics(plant, data, tau).unwrap();
        data.qdd.clone()
    };
    for _ in 0..steps {
        let (q0, v0) = (q.clone(), qd.clone());
        let a1 = acc(&q0, &v0);
        let (q2, v2) = (&q0 + &v0 * (dt / 2.0), &v0 + &a1 * (dt / 2.0));
        let a2 = acc(&q2, &v2);
        let (q3, v3) = (&q0 + &v2 * (dt / 2.0), &v0 + &a2 * (dt / 2.0));
        let a3 = acc(&q3, &v3);
        let (q4, v4) = (&q0 + &v3 * dt, &v0 + &a3 * dt);
        let a4 = acc(&q4, &v4);
        *q = &q0 + (&v0 + &v2 * 2.0 + &v3 * 2.0 + &v4) * (dt / 6.0);
        *qd = &v0 + (&a1 + &a2 * 2.0 + &a3 * 2.0 + &a4) * (dt / 6.0);
    }
}

/// What a sampled run showed.
#[derive(Debug)]
struct Outcome {
    /// The largest violation of the port inequality, relative to the storage (the
    /// delivered energy computed here from the plant's `q`, independently of the
    /// controller's books).
    worst: f64,
    /// The controller's port deficit at the end (J).
    deficit: f64,
    /// The smallest port scale `γ` at any sample.
    min_scale: f64,
    /// The largest kinetic energy of the plant (J).
    max_kinetic: f64,
    /// The controller's storage and the plant's kinetic energy at the first sample (J).
    initial_storage: f64,
    initial_kinetic: f64,
}

impl Outcome {
    fn assert_passive(&self, what: &str) {
        assert!(self.worst < 1e-12, "{what}: violation {:e}", self.worst);
        assert_eq!(self.deficit, 0.0, "{what}");
    }
}

/// Runs `samples` samples at `rate` from `(q, qd)`.
fn run_sampled(
    mut ctrl: Controller,
    plant: &Model,
    (mut q, mut qd): (DVector<f64>, DVector<f64>),
    rate: f64,
    samples: usize,
) -> Outcome {
    let n = q.len();
    let h = 1.0 / rate;
    ctrl.set_period(h).unwrap();
    let model = ctrl.model().clone();
    let mut cdata = Data::new(&model);
    let mut pdata = Data::new(plant);
    let ug = |data: &mut Data, q: &DVector<f64>| {
        dynamics::update_kinematics(&model, data, q, &DVector::zeros(n)).unwrap();
        dynamics::potential_energy(&model, data)
    };
    // (S_c, deficit, U_g, q, τ) of the last sample.
    type Sample = (f64, f64, f64, DVector<f64>, DVector<f64>);
    let mut prev: Option<Sample> = None;
    let mut worst: f64 = 0.0;
    let (mut min_scale, mut max_kinetic) = (1.0_f64, 0.0_f64);
    let mut initial_storage = None;
    let mut initial_kinetic = None;
    for _ in 0..samples {
        let tau = ctrl.sample(&q, &qd).unwrap().clone();
        let r = ctrl.report();
        initial_storage.get_or_insert(r.storage());
        min_scale = min_scale.min(r.port_scale());
        let kinetic = 0.5 * qd.dot(&(ctrl.diagnostics().dynamics().mass_matrix.clone() * &qd));
        initial_kinetic.get_or_insert(kinetic);
        max_kinetic = max_kinetic.max(kinetic);
        let (s, deficit, u) = (r.storage(), r.port_deficit(), ug(&mut cdata, &q));
        if let Some((s0, d0, u0, q0, tau0)) = &prev {
            let delivered = tau0.dot(&(&q - q0)) - (u - u0);
            let excess = s - s0 + delivered - (deficit - d0);
            worst = worst.max(excess / s0.abs().max(1.0));
        }
        prev = Some((s, deficit, u, q.clone(), tau.clone()));
        ctrl.advance();
        hold(
            plant,
            &mut pdata,
            &mut q,
            &mut qd,
            &tau,
            h,
            (h * 4000.0).ceil() as usize,
        );
    }
    Outcome {
        worst,
        deficit: ctrl.report().port_deficit(),
        min_scale,
        max_kinetic,
        initial_storage: initial_storage.unwrap_or(0.0),
        initial_kinetic: initial_kinetic.unwrap_or(0.0),
    }
}

#[test]
fn the_port_inequality_holds_at_every_sample() {
    for kind in [ControllerKind::LocalTanks, ControllerKind::GlobalTank] {
        for rate in [1000.0, 200.0, 50.0, 20.0, 10.0] {
            let ctrl = common::planar_controller(kind);
            let q0 = DVector::from_column_slice(&dynamics::builtin::PAPER_PLANAR6_Q0);
            let plant = ctrl.model().clone();
            let start = (q0, DVector::zeros(6));
            let out = run_sampled(ctrl, &plant, start, rate, (2.0 * rate) as usize);
            eprintln!("planar {kind:?} {rate} Hz: {out:?}");
            out.assert_passive(&format!("planar {kind:?} at {rate} Hz"));
            // The plant (the model itself, in the horizontal plane, from rest) can only
            // have the energy the controller gave it. At 20 Hz and 10 Hz the gains are
            // beyond what the rate can hold, and the guard softens.
            assert!(out.max_kinetic <= out.initial_storage, "{out:?}");
            if rate <= 20.0 {
                assert!(out.min_scale < 1.0, "planar {kind:?} at {rate} Hz: {out:?}");
            }

            // The iCub arms, with a plant under stronger gravity than the model. From
            // 200 Hz down the held torque drives this hierarchy unstable, and the guard
            // softens it (γ < 1) rather than let it generate energy: after the fact, and
            // in advance when the torque's predicted work would take too much of the
            // storage. (10 Hz, a tenth of a second per sample for a humanoid's arms, is
            // left out.)
            if rate < 20.0 {
                continue;
            }
            let (ctrl, q0) = common::icub_controller(kind);
            let plant = ctrl
                .model()
                .clone()
                .with_gravity(Vector3::new(0.3, 0.0, -11.0))
                .unwrap();
            let start = (q0.clone(), DVector::zeros(q0.len()));
            let out = run_sampled(ctrl, &plant, start, rate, rate as usize);
            eprintln!("icub {kind:?} {rate} Hz (model error): {out:?}");
            out.assert_passive(&format!("icub {kind:?} at {rate} Hz"));
            if rate <= 200.0 {
                assert!(out.min_scale < 1.0, "icub {kind:?} at {rate} Hz: {out:?}");
            }
        }
    }
}

/// The residual level's damper, held over a long sample on light links: a joint damping
/// far beyond what the rate holds (`T d λ_max(M⁻¹) ≫ 2`) would reverse the residual
/// motion at every sample and pump energy into it. Capped at the deadbeat value, it
/// only slows the motion: the kinetic energy the robot starts with decays, without the
/// port guard having to soften anything.
#[test]
fn a_held_residual_damper_never_pumps_energy() {
    for kind in [ControllerKind::LocalTanks, ControllerKind::GlobalTank] {
        for rate in [200.0, 50.0] {
            let (model, mut cfg) = common::planar_config(kind);
            cfg.levels.truncate(1);
            cfg.residual_damping = 50.0;
            let ctrl = Controller::new(model.clone(), cfg).unwrap();
            let q0 = DVector::from_column_slice(&dynamics::builtin::PAPER_PLANAR6_Q0);
            let qd0 = DVector::from_column_slice(&[0.0, 0.0, 0.5, -1.0, 1.0, -0.5]);
            let out = run_sampled(ctrl, &model, (q0, qd0), rate, rate as usize);
            eprintln!("residual damper {kind:?} {rate} Hz: {out:?}");
            out.assert_passive(&format!("residual damper {kind:?} at {rate} Hz"));
            assert_eq!(out.min_scale, 1.0, "{kind:?} at {rate} Hz: {out:?}");
            // Level 1's spring gives the robot 0.12 J (200 Hz) and 0.17 J (50 Hz);
            // without the cap the held damper pumped 3.5 J into it from the storage.
            assert!(
                out.max_kinetic <= out.initial_kinetic + 0.1 * out.initial_storage,
                "{kind:?} at {rate} Hz: {out:?}"
            );
        }
    }
}
