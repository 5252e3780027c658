//! The integrator's own energy error: the unforced robot, gravity compensated, with the
//! run's RK4 step.

use crate::error::{dynamics_at, SimError, SimResult};
use crate::integrator::{finite, Rk4, System};
use crate::scenario::Scenario;
use crate::summary::IntegratorCheck;
use nalgebra::DVector;
use strata_dynamics::{Data, Model};

/// `(q, q̇)` of the robot under `τ = g(q)`; every evaluation also leaves the kinetic
/// energy at its state.
struct Unforced<'a> {
    model: &'a Model,
    data: Data,
    g: DVector<f64>,
    q: DVector<f64>,
    qd: DVector<f64>,
    kinetic: f64,
}

impl System for Unforced<'_> {
    type Error = SimError;

    fn derivative(&mut self, t: f64, ys: &[f64], dy: &mut [f64]) -> SimResult<()> {
        let n = self.q.len();
        let (model, data) = (self.model, &mut self.data);
        self.q.as_mut_slice().copy_from_slice(&ys[..n]);
        self.qd.as_mut_slice().copy_from_slice(&ys[n..]);
        strata_dynamics::update_kinematics(model, data, &self.q, &self.qd)
            .map_err(dynamics_at(t))?;
        self.kinetic = strata_dynamics::kinetic_energy(model, data);
        strata_dynamics::gravity_torque(model, data);
        self.g.copy_from(&data.gravity_torque);
        strata_dynamics::forward_dynamics(model, data, &self.g).map_err(dynamics_at(t))?;
        dy[..n].copy_from_slice(&ys[n..]);
        dy[n..].copy_from_slice(data.qdd.as_slice());
        Ok(())
    }
}

/// The integrator's own energy error: the robot of `sc` from `q0` with an initial
/// velocity along (1, −1, 1, …) scaled to kinetic energy `energy` (J), torque `g(q)`
/// (gravity compensated; without gravity: zero), no controller, RK4 step `sc.step()`,
/// for `duration` seconds. The kinetic energy is then a constant of the motion.
pub fn integrator_check(sc: &Scenario, energy: f64, duration: f64) -> SimResult<IntegratorCheck> {
    let n = sc.model.nv();
    let model = &sc.model;
    let mut data = Data::new(model);
    let h = sc.step();
    let steps = (duration / h).round() as usize;
    let q = sc.q0.clone();
    let dir = DVector::from_fn(n, |i, _| if i % 2 == 0 { 1.0 } else { -1.0 });
    strata_dynamics::update_kinematics(model, &mut data, &q, &dir).map_err(dynamics_at(0.0))?;
    let e1 = strata_dynamics::kinetic_energy(model, &data);
    let qd = dir * (energy / e1).sqrt();
    let mut y = vec![0.0; 2 * n];
    y[..n].copy_from_slice(q.as_slice());
    y[n..].copy_from_slice(qd.as_slice());
    let mut sys = Unforced {
        model,
        data,
        g: DVector::zeros(n),
        q,
        qd,
        kinetic: 0.0,
    };
    let mut rk = Rk4::new(2 * n);
    let mut e0 = None;
    let mut worst: f64 = 0.0;
    let mut last = 0.0;
    for step in 0..=steps {
        let t = step as f64 * h;
        rk.first_stage(&mut sys, t, &y)?;
        let e = sys.kinetic;
        let e0v = *e0.get_or_insert(e);
        worst = worst.max((e - e0v).abs());
        last = e - e0v;
        if step == steps {
            break;
        }
        rk.finish_step(&mut sys, t, h, &mut y)?;
        if !finite(&y) {
            return Err(SimError::not_finite(t + h));
        }
    }
    let e0 = e0.unwrap_or(0.0);
    Ok(IntegratorCheck {
        duration,
        step: h,
        initial_kinetic: e0,
        max_abs_error: worst,
        max_rel_error: worst / e0.max(1e-300),
        final_error: last,
    })
}
