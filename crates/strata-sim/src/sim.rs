//! The closed loop of eq. (1), `M q̈ + C q̇ + g = τ + τ_ext`, with one controller, by
//! fixed-step classical Runge–Kutta (RK4, [`crate::integrator`]), in two modes:
//!
//! - [`Mode::Continuous`]: the RK4 state is `(q, q̇, controller state, ext_work)`; every
//!   stage reads the stage's controller state (`x̂_i`, tank energies) into the
//!   controller, evaluates the law and its state derivative. The clutch β is latched at
//!   the start of a step and released after it (β is discontinuous in E); the overflow
//!   valve and the `E ≥ 0` bound on β are evaluated in every stage; the controller's
//!   period is set to the RK4 step (the horizon of that bound). After each step the
//!   tanks are clamped to `[0, E_max]` and the energy the clamp moved is recorded. The
//!   controller knows the model exactly (the paper's idealised system), so the plant
//!   takes the rigid-body terms of the controller's evaluation at the same state.
//! - [`Mode::Sampled`]: the controller runs at the control rate with
//!   [`Controller::step`] (explicit Euler on its state), its torque is held (zero-order
//!   hold) while the plant is integrated with `substeps` RK4 steps per period, with its
//!   own pass over the model.
//!
//! In both modes the external power `q̇ᵀτ_ext` is integrated as a state of the same
//! RK4 (`ext_work`), so that the energy audit `total − ext_work` compares like with like.
//! The audit runs on every control period (not only on logged rows).

use crate::controller_io as cio;
use crate::error::{control_at, SimError, SimResult};
use crate::integrator::{finite, Rk4, System};
use crate::log::{Log, NOISE_THRESHOLD};
use crate::plant::Plant;
use crate::recorder::{Books, PlantSample, Recorder, RunInfo};
use crate::scenario::{Mode, Scenario};
use crate::summary::Summary;
use nalgebra::DVector;
use std::time::Instant;
use strata_control::{Controller, ControllerKind};

/// One finished run.
#[derive(Debug)]
pub struct Run {
    /// Controller.
    pub kind: ControllerKind,
    /// Mode.
    pub mode: Mode,
    /// Logged rows.
    pub log: Log,
    /// Results.
    pub summary: Summary,
}

/// Runs `sc` with controller `kind` in `mode`. `progress` is called with the fraction
/// done (about a hundred times).
pub fn simulate(
    sc: &Scenario,
    kind: ControllerKind,
    mode: Mode,
    progress: &mut dyn FnMut(f64),
) -> SimResult<Run> {
    let start = Instant::now();
    let mut ctrl =
        Controller::new(sc.model.clone(), sc.controller_config(kind)).map_err(control_at(0.0))?;
    let (q, qd) = (sc.q0.clone(), sc.qd0.clone());
    ctrl.evaluate(&q, &qd).map_err(control_at(0.0))?;
    let periods = sc.control_steps();
    let mut lp = Loop {
        sc,
        rec: Recorder::new(kind, sc, &ctrl, periods / sc.log_every + 2),
        books: Books::default(),
        next_setpoint: 0,
        report_every: (periods / 100).max(1),
        progress,
        refined_steps: 0,
        integrator_error: 0.0,
    };
    let ctrl = match mode {
        Mode::Continuous => lp.continuous(ctrl, q, qd),
        Mode::Sampled => lp.sampled(ctrl, q, qd),
    }
    .map_err(|e| lp.explain(e))?;
    (lp.progress)(1.0);
    let info = RunInfo {
        mode,
        steps: periods * sc.substeps,
        wall_time_s: start.elapsed().as_secs_f64(),
        books: lp.books,
        refined_steps: lp.refined_steps,
        integrator_error: lp.integrator_error,
    };
    let (log, summary) = lp.rec.finish(sc, &ctrl, info);
    Ok(Run {
        kind,
        mode,
        log,
        summary,
    })
}

/// A run whose kinetic energy exceeds its budget ([`Recorder::kinetic_over_budget`]) this
/// many times has diverged: no law comes near it (the tank laws stay at 1 up to their
/// generation, the classical one far below this even when sampling costs it energy).
const DIVERGED: f64 = 1e6;

/// Above this many times its budget, a numerical failure of the controller or the plant
/// is reported as the run's divergence.
const DIVERGING: f64 = 10.0;

/// What both modes carry along a run.
struct Loop<'a, 'p> {
    sc: &'a Scenario,
    rec: Recorder,
    books: Books,
    next_setpoint: usize,
    report_every: usize,
    progress: &'p mut dyn FnMut(f64),
    /// Continuous mode, tank laws: steps whose audited energy rose by more than the
    /// audit's noise threshold (redone, [`Loop::refine_step`]), and the rise the
    /// redone steps did not repeat (J): the integrator's error, not the controller's.
    refined_steps: usize,
    integrator_error: f64,
}

/// A step whose audited energy rose is redone in this many steps …
const EVENT_SPLIT: usize = 16;
/// … and those of them in which it rose again or a clutch switched, down to this many
/// levels (`h / 256`).
const EVENT_DEPTH: u32 = 2;

/// Continuous mode's RK4 system: the state `(q, q̇, controller state, ext_work)`.
struct ClosedLoop<'a> {
    ctrl: Controller,
    plant: Plant<'a>,
    q: DVector<f64>,
    qd: DVector<f64>,
    tau: DVector<f64>,
    /// Joints and controller state length.
    n: usize,
    ns: usize,
}

impl ClosedLoop<'_> {
    /// Reads `q`, `q̇` from the RK4 state.
    fn set_joints(&mut self, y: &[f64]) {
        read_joints(y, &mut self.q, &mut self.qd);
    }

    /// The audited energy at the state `y`, from `probe`: a second controller of the same
    /// law and set-points, so that evaluating there leaves the running controller's warm
    /// starts as they were.
    fn audited_energy_with(&mut self, probe: &mut Controller, y: &[f64], t: f64) -> SimResult<f64> {
        let (is, iw) = (2 * self.n, 2 * self.n + self.ns);
        self.set_joints(y);
        probe.read_state(&y[is..iw]).map_err(control_at(t))?;
        probe.evaluate(&self.q, &self.qd).map_err(control_at(t))?;
        let terms = cio::rigid_body_terms(probe);
        Ok(self.plant.kinetic_at(terms.kinematics) + probe.report().storage() - y[iw])
    }
}

/// The plant energy gained from `(z0, e0)` to `(z1, e1)` beyond the work of the held
/// torque and the loads (`z[2n]`, the loads' work so far).
fn made_up(tau: &DVector<f64>, (z0, e0): (&[f64], f64), (z1, e1): (&[f64], f64), n: usize) -> f64 {
    let work: f64 = (0..n).map(|i| tau[i] * (z1[i] - z0[i])).sum();
    e1 - e0 - work - (z1[2 * n] - z0[2 * n])
}

/// `q`, `q̇` from the leading `2n` numbers of an RK4 state.
fn read_joints(y: &[f64], q: &mut DVector<f64>, qd: &mut DVector<f64>) {
    let n = q.len();
    q.as_mut_slice().copy_from_slice(&y[..n]);
    qd.as_mut_slice().copy_from_slice(&y[n..2 * n]);
}

impl System for ClosedLoop<'_> {
    type Error = SimError;

    fn derivative(&mut self, t: f64, ys: &[f64], dy: &mut [f64]) -> SimResult<()> {
        let (n, ns) = (self.n, self.ns);
        let (iq, iqd, is, iw) = (0, n, 2 * n, 2 * n + ns);
        self.set_joints(ys);
        self.ctrl
            .read_state(&ys[is..is + ns])
            .map_err(control_at(t))?;
        self.tau.copy_from(
            self.ctrl
                .evaluate(&self.q, &self.qd)
                .map_err(control_at(t))?,
        );
        let terms = cio::rigid_body_terms(&self.ctrl);
        let power = self.plant.load_at(t, &self.qd, terms.kinematics)?;
        self.plant.accel_from_terms(t, &self.tau, &terms)?;
        dy[iq..iq + n].copy_from_slice(&ys[iqd..iqd + n]);
        dy[iqd..iqd + n].copy_from_slice(self.plant.qdd());
        self.ctrl
            .write_state_derivative(&mut dy[is..is + ns])
            .map_err(control_at(t))?;
        dy[iw] = power;
        Ok(())
    }

    fn at_step_end(&mut self, at_end: bool) {
        self.plant.set_step_end(at_end);
    }
}

/// Sampled mode's RK4 system between two controller samples: `(q, q̇, ext_work)` under
/// the held torque `tau`.
struct HeldTorque<'a> {
    plant: Plant<'a>,
    q: DVector<f64>,
    qd: DVector<f64>,
    tau: DVector<f64>,
    n: usize,
    /// The start of the step being taken at each refinement depth, to redo it from.
    starts: Vec<Vec<f64>>,
}

impl HeldTorque<'_> {
    /// Reads `q`, `q̇` from the RK4 state.
    fn set_joints(&mut self, z: &[f64]) {
        read_joints(z, &mut self.q, &mut self.qd);
    }

    /// The plant's energy `T + U_g` at the state `z`.
    fn energy(&mut self, t: f64, z: &[f64]) -> SimResult<f64> {
        self.set_joints(z);
        self.plant.energy(t, &self.q, &self.qd)
    }
}

impl System for HeldTorque<'_> {
    type Error = SimError;

    fn derivative(&mut self, t: f64, zs: &[f64], dz: &mut [f64]) -> SimResult<()> {
        let n = self.n;
        self.set_joints(zs);
        let power = self.plant.load(t, &self.q, &self.qd)?;
        self.plant.accel(t, &self.tau)?;
        dz[..n].copy_from_slice(&zs[n..2 * n]);
        dz[n..2 * n].copy_from_slice(self.plant.qdd());
        dz[2 * n] = power;
        Ok(())
    }

    fn at_step_end(&mut self, at_end: bool) {
        self.plant.set_step_end(at_end);
    }
}

impl Loop<'_, '_> {
    /// Continuous mode from `(q, q̇)`; returns the controller after its last evaluation
    /// (at the final state).
    fn continuous(
        &mut self,
        mut ctrl: Controller,
        q: DVector<f64>,
        qd: DVector<f64>,
    ) -> SimResult<Controller> {
        let sc = self.sc;
        let (n, h, substeps) = (sc.model.nv(), sc.step(), sc.substeps);
        let steps = sc.control_steps() * substeps;
        ctrl.set_period(h).map_err(control_at(0.0))?;
        let ns = ctrl.state_len();
        let len = 2 * n + ns + 1;
        let (is, iw) = (2 * n, 2 * n + ns);
        let mut y = vec![0.0; len];
        y[..n].copy_from_slice(q.as_slice());
        y[n..2 * n].copy_from_slice(qd.as_slice());
        ctrl.write_state(&mut y[is..is + ns])
            .map_err(control_at(0.0))?;
        let mut sys = ClosedLoop {
            ctrl,
            plant: Plant::new(&sc.model, &sc.external),
            q,
            qd,
            tau: DVector::zeros(n),
            n,
            ns,
        };
        let mut rk = Rk4::new(len);
        let mut y_start = vec![0.0; len];
        // A second controller of the same law measures the audited energy at the ends of
        // every step (the classical law generates energy by design and is not refined).
        let mut probe = match sys.ctrl.kind() {
            ControllerKind::Classical => None,
            kind => Some(
                Controller::new(sc.model.clone(), sc.controller_config(kind))
                    .map_err(control_at(0.0))?,
            ),
        };
        // The audited energy at the start of the next step, when the last step's end
        // still holds it (no clamp, no refinement).
        let mut start_energy: Option<f64> = None;
        // The audit's noise threshold is per control period: per RK4 step, its share.
        let noise = NOISE_THRESHOLD / substeps as f64;
        for step in 0..steps {
            let t = step as f64 * h;
            sys.set_joints(&y);
            let applied = self.next_setpoint;
            self.books.setpoint_work += self.setpoints(t, h, &mut sys.ctrl, &sys.q, &sys.qd)?;
            if let Some(probe) = probe.as_mut() {
                for p in &sc.setpoints[applied..self.next_setpoint] {
                    probe
                        .set_target(p.level, p.task, &p.target)
                        .map_err(control_at(t))?;
                }
            }
            y_start.copy_from_slice(&y);
            sys.ctrl.latch_clutch();
            rk.first_stage(&mut sys, t, &y)?;
            if step.is_multiple_of(substeps) {
                let period = step / substeps;
                self.books.ext_work = y[iw];
                self.record_from_controller(&sys, t, Some(period))?;
            }
            rk.finish_step(&mut sys, t, h, &mut y)?;
            let t1 = t + h;
            if !finite(&y) {
                return Err(SimError::not_finite(t1));
            }
            sys.ctrl
                .read_state(&y[is..is + ns])
                .map_err(control_at(t1))?;
            let end = match probe.as_mut() {
                Some(probe) => Some(sys.audited_energy_with(probe, &y, t1)?),
                None => None,
            };
            let start = match (probe.as_mut(), start_energy.take()) {
                (Some(_), Some(e)) if applied == self.next_setpoint => Some(e),
                (Some(probe), _) => Some(sys.audited_energy_with(probe, &y_start, t)?),
                _ => None,
            };
            sys.ctrl.release_clutch();
            match (probe.as_mut(), start, end) {
                (Some(probe), Some(e0), Some(e1)) if e1 - e0 > noise => {
                    // The audited energy rose: redo the step in shorter ones, shortest
                    // where it still rises, and book what the long step made up as the
                    // integrator's.
                    y.copy_from_slice(&y_start);
                    self.refined_steps += 1;
                    let span = (t, h, noise / EVENT_SPLIT as f64);
                    self.refine_step(&mut sys, probe, &mut rk, span, &mut y, EVENT_DEPTH)?;
                    let e = sys.audited_energy_with(probe, &y, t1)?;
                    self.integrator_error += (e1 - e0) - (e - e0).max(0.0).min(e1 - e0);
                    start_energy = Some(e);
                }
                _ => {
                    let clamped = self.clamp_tanks(&mut sys.ctrl, &mut y[is..is + ns], t1)?;
                    start_energy = if clamped == 0.0 { end } else { None };
                }
            }
        }
        let t = steps as f64 * h;
        sys.set_joints(&y);
        sys.ctrl.evaluate(&sys.q, &sys.qd).map_err(control_at(t))?;
        let kinematics = cio::rigid_body_terms(&sys.ctrl).kinematics;
        sys.plant.load_at(t, &sys.qd, kinematics)?;
        self.books.ext_work = y[iw];
        self.record_from_controller(&sys, t, None)?;
        Ok(sys.ctrl)
    }

    /// Integrates `[t, t + h]` from `y` in [`EVENT_SPLIT`] steps, each with the clutch
    /// latched at its own start, and splits again (down to `depth` levels) a step inside
    /// which a clutch switched or the audited energy rose by more than the noise
    /// threshold: a clutch switch, a valve, a rank change or a load edge is then met by
    /// steps of `h / EVENT_SPLIT^depth`, and the steps around it, where the dynamics
    /// change fastest, are short.
    fn refine_step(
        &mut self,
        sys: &mut ClosedLoop,
        probe: &mut Controller,
        rk: &mut Rk4,
        (t, h, noise): (f64, f64, f64),
        y: &mut [f64],
        depth: u32,
    ) -> SimResult<()> {
        let dt = h / EVENT_SPLIT as f64;
        let mut y_start = y.to_vec();
        let mut e0 = sys.audited_energy_with(probe, y, t)?;
        for j in 0..EVENT_SPLIT {
            let tj = t + j as f64 * dt;
            y_start.copy_from_slice(y);
            let switched = self.latched_step(sys, rk, tj, dt, y)?;
            let e1 = sys.audited_energy_with(probe, y, tj + dt)?;
            if depth > 1 && (switched || e1 - e0 > noise) {
                y.copy_from_slice(&y_start);
                let span = (tj, dt, noise / EVENT_SPLIT as f64);
                self.refine_step(sys, probe, rk, span, y, depth - 1)?;
                e0 = sys.audited_energy_with(probe, y, tj + dt)?;
            } else {
                let clamped = self.finish_latched(sys, y, tj + dt)?;
                e0 = if clamped == 0.0 {
                    e1
                } else {
                    sys.audited_energy_with(probe, y, tj + dt)?
                };
            }
        }
        sys.ctrl.set_period(h).map_err(control_at(t + h))
    }

    /// One RK4 step of `dt` from `(t, y)` with the clutch latched at its start (the
    /// controller's period set to `dt`, the horizon of its empty-tank bound); returns
    /// whether a clutch switched inside it. Leaves the clutch latched.
    fn latched_step(
        &mut self,
        sys: &mut ClosedLoop,
        rk: &mut Rk4,
        t: f64,
        dt: f64,
        y: &mut [f64],
    ) -> SimResult<bool> {
        let (is, ns) = (2 * sys.n, sys.ns);
        sys.ctrl.set_period(dt).map_err(control_at(t))?;
        sys.ctrl.release_clutch();
        sys.set_joints(y);
        sys.ctrl
            .read_state(&y[is..is + ns])
            .map_err(control_at(t))?;
        sys.ctrl.latch_clutch();
        rk.step(sys, t, dt, y)?;
        if !finite(y) {
            return Err(SimError::not_finite(t + dt));
        }
        sys.ctrl
            .read_state(&y[is..is + ns])
            .map_err(control_at(t + dt))?;
        Ok(sys.ctrl.clutch_switch_pending())
    }

    /// Ends a latched step at `t`: releases the clutch and clamps the tanks; returns the
    /// energy the clamp moved.
    fn finish_latched(&mut self, sys: &mut ClosedLoop, y: &mut [f64], t: f64) -> SimResult<f64> {
        let (is, ns) = (2 * sys.n, sys.ns);
        sys.ctrl.release_clutch();
        self.clamp_tanks(&mut sys.ctrl, &mut y[is..is + ns], t)
    }

    /// Records the controller's last evaluation with the plant's load at its state (the
    /// RK4 stage just evaluated there); `period`: the control period (`None`: the final
    /// row).
    fn record_from_controller(
        &mut self,
        sys: &ClosedLoop,
        t: f64,
        period: Option<usize>,
    ) -> SimResult<()> {
        let terms = cio::rigid_body_terms(&sys.ctrl);
        let sample = PlantSample {
            t,
            kinetic: sys.plant.kinetic_at(terms.kinematics),
            q: &sys.q,
            qd: &sys.qd,
            tau_ext: sys.plant.tau_ext(),
        };
        self.record(&sys.ctrl, sample, period)
    }

    /// Feeds the recorder at control period `period` (`None`: the final row); logs
    /// every `log_every`-th period and the final row, reports progress. Fails when the
    /// kinetic energy has grown [`DIVERGED`] times beyond its budget.
    fn record(
        &mut self,
        ctrl: &Controller,
        sample: PlantSample,
        period: Option<usize>,
    ) -> SimResult<()> {
        let (t, kinetic) = (sample.t, sample.kinetic);
        let log_it = period.is_none_or(|p| p.is_multiple_of(self.sc.log_every));
        self.rec.record(ctrl, sample, &self.books, log_it);
        if let Some(p) = period.filter(|p| p.is_multiple_of(self.report_every)) {
            (self.progress)(p as f64 / self.sc.control_steps() as f64);
        }
        let (ratio, budget) = self.rec.kinetic_over_budget(&self.books);
        if ratio > DIVERGED {
            return Err(SimError::Diverged {
                t,
                what: format!(
                    "the kinetic energy is {kinetic:.3e} J, more than {DIVERGED:.0e} times \
                     the energy the run started with and was given ({budget:.3e} J)"
                ),
            });
        }
        Ok(())
    }

    /// A failure of the controller or the plant at a state whose kinetic energy is far
    /// beyond its budget is the run's divergence, not a numerical fault of that state.
    fn explain(&self, e: SimError) -> SimError {
        let (ratio, budget) = self.rec.kinetic_over_budget(&self.books);
        match e {
            SimError::Control { t, .. } | SimError::Dynamics { t, .. } if ratio > DIVERGING => {
                SimError::Diverged {
                    t,
                    what: format!(
                        "the kinetic energy reached {:.3e} J against a budget of {budget:.3e} J \
                         just before the failure ({e})",
                        ratio * budget
                    ),
                }
            }
            e => e,
        }
    }

    /// Clamps the tanks in the controller state `s` to `[0, E_max]` after a step and
    /// books the energy the clamp moved (returned).
    fn clamp_tanks(&mut self, ctrl: &mut Controller, s: &mut [f64], t: f64) -> SimResult<f64> {
        ctrl.read_state(s).map_err(control_at(t))?;
        let c = ctrl.clamp_state();
        if c > 0.0 {
            self.books.clamp_added += c;
        } else {
            self.books.clamp_removed -= c;
        }
        ctrl.write_state(s).map_err(control_at(t))?;
        Ok(c)
    }

    /// One RK4 step of the plant under the held torque from `(t, z)` with plant energy
    /// `e0`; returns the energy at its end. Held torque and loads deliver exactly
    /// `τᵀΔq + ΔW_ext`, so an energy rise beyond that of more than the noise threshold
    /// is the integrator's (a load edge, a near-singular `M`, dynamics faster than the
    /// step): the step is redone in [`EVENT_SPLIT`] (down to `depth` levels) and what the
    /// long one made up is booked as the integrator's error.
    fn hold_step(
        &mut self,
        sys: &mut HeldTorque,
        rk: &mut Rk4,
        (t, h, noise): (f64, f64, f64),
        z: &mut [f64],
        e0: f64,
        depth: u32,
    ) -> SimResult<f64> {
        let (n, d) = (sys.n, depth as usize);
        sys.starts[d].copy_from_slice(z);
        rk.step(sys, t, h, z)?;
        if !finite(z) {
            return Err(SimError::not_finite(t + h));
        }
        let e1 = sys.energy(t + h, z)?;
        let rise = made_up(&sys.tau, (&sys.starts[d], e0), (z, e1), n);
        if depth == 0 || rise <= noise {
            return Ok(e1);
        }
        z.copy_from_slice(&sys.starts[d]);
        self.refined_steps += 1;
        let dt = h / EVENT_SPLIT as f64;
        let mut e = e0;
        for j in 0..EVENT_SPLIT {
            let span = (t + j as f64 * dt, dt, noise / EVENT_SPLIT as f64);
            e = self.hold_step(sys, rk, span, z, e, depth - 1)?;
        }
        let refined = made_up(&sys.tau, (&sys.starts[d], e0), (z, e), n);
        self.integrator_error += rise - refined.clamp(0.0, rise);
        Ok(e)
    }

    /// Sampled mode from `(q, q̇)`; returns the controller after its last evaluation (at
    /// the final state).
    fn sampled(
        &mut self,
        mut ctrl: Controller,
        q: DVector<f64>,
        qd: DVector<f64>,
    ) -> SimResult<Controller> {
        let sc = self.sc;
        let (n, h, substeps) = (sc.model.nv(), sc.step(), sc.substeps);
        let periods = sc.control_steps();
        let dt = 1.0 / sc.control_rate;
        let len = 2 * n + 1;
        let mut z = vec![0.0; len];
        z[..n].copy_from_slice(q.as_slice());
        z[n..2 * n].copy_from_slice(qd.as_slice());
        let mut sys = HeldTorque {
            plant: Plant::new(&sc.model, &sc.external),
            q,
            qd,
            tau: DVector::zeros(n),
            n,
            starts: vec![vec![0.0; len]; EVENT_DEPTH as usize + 1],
        };
        let mut rk = Rk4::new(len);
        let mut energy = sys.energy(0.0, &z)?;
        // The audit's noise threshold is per control period: per RK4 step, its share.
        let noise = NOISE_THRESHOLD / substeps as f64;
        for period in 0..periods {
            let t = period as f64 * dt;
            sys.set_joints(&z);
            self.books.setpoint_work += self.setpoints(t, dt, &mut ctrl, &sys.q, &sys.qd)?;
            // The sample (with the port of the last one settled) is recorded before
            // `advance` moves x̂ and the tanks on.
            sys.tau
                .copy_from(ctrl.sample(&sys.q, &sys.qd).map_err(control_at(t))?);
            sys.plant.load(t, &sys.q, &sys.qd)?;
            self.books.ext_work = z[2 * n];
            let sample = plant_sample(&sys, t);
            self.record(&ctrl, sample, Some(period))?;
            ctrl.advance();
            for sub in 0..substeps {
                let ts = t + sub as f64 * h;
                let span = (ts, h, noise);
                energy = self.hold_step(&mut sys, &mut rk, span, &mut z, energy, EVENT_DEPTH)?;
            }
        }
        let t = periods as f64 / sc.control_rate;
        sys.set_joints(&z);
        // The final state is a sample like any other: the tank laws settle the last
        // held torque's delivered energy before it is recorded.
        ctrl.sample(&sys.q, &sys.qd).map_err(control_at(t))?;
        sys.plant.load(t, &sys.q, &sys.qd)?;
        self.books.ext_work = z[2 * n];
        let sample = plant_sample(&sys, t);
        self.record(&ctrl, sample, None)?;
        Ok(ctrl)
    }

    /// Set-point changes due at time `t` (up to rounding of the grid of step `h`):
    /// applies them and returns the energy they put in (the potential jump at the
    /// current state).
    fn setpoints(
        &mut self,
        t: f64,
        h: f64,
        ctrl: &mut Controller,
        q: &DVector<f64>,
        qd: &DVector<f64>,
    ) -> SimResult<f64> {
        let sp = &self.sc.setpoints;
        let next = &mut self.next_setpoint;
        if *next >= sp.len() || sp[*next].time > t + 1e-9 * h {
            return Ok(0.0);
        }
        ctrl.evaluate(q, qd).map_err(control_at(t))?;
        let before = cio::potential_sum(ctrl);
        while *next < sp.len() && sp[*next].time <= t + 1e-9 * h {
            let p = &sp[*next];
            ctrl.set_target(p.level, p.task, &p.target)
                .map_err(control_at(t))?;
            *next += 1;
        }
        ctrl.evaluate(q, qd).map_err(control_at(t))?;
        Ok(cio::potential_sum(ctrl) - before)
    }
}

/// The held-torque plant's state after its own [`Plant::load`] at `t`.
fn plant_sample<'s>(sys: &'s HeldTorque, t: f64) -> PlantSample<'s> {
    PlantSample {
        t,
        kinetic: sys.plant.kinetic(),
        q: &sys.q,
        qd: &sys.qd,
        tau_ext: sys.plant.tau_ext(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::EMBEDDED;

    /// Every embedded scenario's controllers give a finite torque at random states far
    /// from any trajectory (jumps between unrelated states, up to ±1.5 rad and ±6 rad/s
    /// around `q0`), with warm starts carried from one state to the next.
    #[test]
    fn controllers_stay_finite_at_random_states() {
        let mut seed: u64 = 12345;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for (name, _) in EMBEDDED {
            let sc = Scenario::embedded(name).unwrap().unwrap();
            let n = sc.model.nv();
            for kind in [
                ControllerKind::Classical,
                ControllerKind::LocalTanks,
                ControllerKind::GlobalTank,
            ] {
                let mut ctrl =
                    Controller::new(sc.model.clone(), sc.controller_config(kind)).unwrap();
                for amp in [0.1, 1.0, 3.0] {
                    for _ in 0..100 {
                        let q = DVector::from_fn(n, |j, _| sc.q0[j] + amp * rnd());
                        let qd = DVector::from_fn(n, |_, _| 4.0 * amp * rnd());
                        let tau = ctrl
                            .step(&q, &qd)
                            .unwrap_or_else(|e| panic!("{name} {kind:?} amp {amp}: {e}"));
                        assert!(tau.iter().all(|x| x.is_finite()));
                    }
                }
            }
        }
    }
}
