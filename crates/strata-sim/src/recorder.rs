//! The recorder of a run: builds the log rows (column layout below), feeds the energy
//! audits on every control period, tracks per-level extremes, and turns it all into the
//! run's [`Summary`] at the end.
//!
//! Columns: `t, kinetic, total, ext_work, tank_global`; per level `i`: `kinetic_i,
//! potential_i, tank_i, level_i, error_i, deviation_i, beta_i, alpha_i, rank_i`; per
//! joint `q_j`, `qd_j`, `tau_j`; `audit, setpoint_work, clamp_energy, power_ext,
//! beta_global, alpha_global, kinetic_residual`, `tau_ext_j`; then the task coordinates
//! `x_i_k`, `xhat_i_k` and set-points `xd_i_k`.

use crate::causes::Events;
use crate::controller_io as cio;
use crate::log::{Audit, Log, NOISE_THRESHOLD};
use crate::metrics::Settling;
use crate::scenario::{controller_name, Mode, Scenario};
use crate::summary::{LevelSummary, Summary};
use nalgebra::DVector;
use strata_control::{Controller, ControllerKind};

/// Column indices of the log.
struct Layout {
    n: usize,
    levels: usize,
    level0: usize,
    q0: usize,
    extra0: usize,
    x0: usize,
    coord_lens: Vec<usize>,
    ncols: usize,
}

const PER_LEVEL: usize = 9;

impl Layout {
    fn new(n: usize, ctrl: &Controller) -> (Self, Vec<String>) {
        let mut names: Vec<String> = ["t", "kinetic", "total", "ext_work", "tank_global"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let r = cio::level_count(ctrl);
        for i in 1..=r {
            for c in [
                "kinetic",
                "potential",
                "tank",
                "level",
                "error",
                "deviation",
                "beta",
                "alpha",
                "rank",
            ] {
                names.push(format!("{c}_{i}"));
            }
        }
        let q0 = names.len();
        for c in ["q", "qd", "tau"] {
            for j in 1..=n {
                names.push(format!("{c}_{j}"));
            }
        }
        let extra0 = names.len();
        for c in [
            "audit",
            "setpoint_work",
            "clamp_energy",
            "power_ext",
            "beta_global",
            "alpha_global",
            "kinetic_residual",
        ] {
            names.push(c.into());
        }
        for j in 1..=n {
            names.push(format!("tau_ext_{j}"));
        }
        let x0 = names.len();
        let coord_lens: Vec<usize> = (0..r).map(|i| cio::level(ctrl, i).x.len()).collect();
        for prefix in ["x", "xhat", "xd"] {
            for (i, &m) in coord_lens.iter().enumerate() {
                for k in 1..=m {
                    names.push(format!("{prefix}_{}_{k}", i + 1));
                }
            }
        }
        let ncols = names.len();
        (
            Self {
                n,
                levels: r,
                level0: 5,
                q0,
                extra0,
                x0,
                coord_lens,
                ncols,
            },
            names,
        )
    }
}

/// Energy bookkeeping carried along a run.
#[derive(Default, Clone, Copy, Debug)]
pub struct Books {
    /// `∫ q̇ᵀ τ_ext dt` so far (J).
    pub ext_work: f64,
    /// Energy put in by set-point changes so far (J).
    pub setpoint_work: f64,
    /// Energy added to tanks by clamping them to `[0, E_max]` (J, ≥ 0).
    pub clamp_added: f64,
    /// Energy removed by that clamping (J, ≥ 0).
    pub clamp_removed: f64,
}

/// The plant's side of a recorded state.
#[derive(Clone, Copy, Debug)]
pub struct PlantSample<'a> {
    /// Time (s).
    pub t: f64,
    /// Kinetic energy (J).
    pub kinetic: f64,
    /// Joint positions.
    pub q: &'a DVector<f64>,
    /// Joint velocities.
    pub qd: &'a DVector<f64>,
    /// External joint torque.
    pub tau_ext: &'a DVector<f64>,
}

/// Builds rows, feeds the audits, keeps the log.
pub struct Recorder {
    kind: ControllerKind,
    lay: Layout,
    row: Vec<f64>,
    log: Log,
    total: Audit,
    levels: Vec<Audit>,
    max_dev: Vec<f64>,
    min_tank: Vec<f64>,
    rank_min: Vec<usize>,
    rank_max: Vec<usize>,
    min_global: f64,
    min_port_scale: f64,
    first_total: Option<f64>,
    first_levels: Vec<f64>,
    tanks: Vec<f64>,
    last_kinetic: f64,
    settling: Vec<Settling>,
    events: Events,
}

impl Recorder {
    /// A recorder for `ctrl` (already evaluated once) of kind `kind` on `n` joints.
    pub fn new(kind: ControllerKind, sc: &Scenario, ctrl: &Controller, rows_hint: usize) -> Self {
        let (lay, names) = Layout::new(sc.model.nv(), ctrl);
        let settling = (0..lay.levels)
            .map(|i| Settling::new(&sc.levels[i], lay.coord_lens[i]))
            .collect();
        let r = lay.levels;
        let ncols = lay.ncols;
        Self {
            kind,
            lay,
            row: vec![0.0; ncols],
            log: Log::with_capacity(names, rows_hint),
            total: Audit::new(NOISE_THRESHOLD),
            levels: (0..r).map(|_| Audit::new(NOISE_THRESHOLD)).collect(),
            max_dev: vec![0.0; r],
            min_tank: vec![f64::INFINITY; r],
            rank_min: vec![usize::MAX; r],
            rank_max: vec![0; r],
            min_global: f64::INFINITY,
            min_port_scale: 1.0,
            first_total: None,
            first_levels: vec![0.0; r],
            tanks: vec![0.0; r],
            last_kinetic: 0.0,
            settling,
            events: Events::default(),
        }
    }

    /// Records the state of the last controller evaluation (the audits on every call, a
    /// log row if `log_it`).
    pub fn record(&mut self, ctrl: &Controller, p: PlantSample, books: &Books, log_it: bool) {
        let (t, kinetic) = (p.t, p.kinetic);
        self.last_kinetic = kinetic;
        let r = self.lay.levels;
        let g = cio::global(ctrl);
        let global = g.energy;
        for i in 0..r {
            self.tanks[i] = cio::level(ctrl, i).tank;
        }
        let (reserve, scale) = cio::port(ctrl);
        self.min_port_scale = self.min_port_scale.min(scale);
        let mut total = kinetic + global + reserve;
        let mut level_kinetic = 0.0;
        for i in 0..r {
            let l = cio::level(ctrl, i);
            let c = self.lay.level0 + PER_LEVEL * i;
            let tank = self.tanks[i];
            let s = l.kinetic + l.potential + tank;
            let row = &mut self.row;
            row[c] = l.kinetic;
            row[c + 1] = l.potential;
            row[c + 2] = tank;
            row[c + 3] = s;
            row[c + 4] = l.error;
            row[c + 5] = l.deviation;
            row[c + 6] = l.beta;
            row[c + 7] = l.alpha;
            row[c + 8] = l.rank as f64;
            total += l.potential + tank;
            level_kinetic += l.kinetic;
            self.levels[i].push(t, s);
            self.max_dev[i] = self.max_dev[i].max(l.deviation);
            if self.kind == ControllerKind::LocalTanks && i > 0 {
                self.min_tank[i] = self.min_tank[i].min(tank);
            }
            self.rank_min[i] = self.rank_min[i].min(l.rank);
            self.settling[i].push(t, l.x, l.target);
            self.rank_max[i] = self.rank_max[i].max(l.rank);
            if self.first_total.is_none() {
                self.first_levels[i] = s;
            }
        }
        if self.kind == ControllerKind::GlobalTank {
            self.min_global = self.min_global.min(global);
        }
        let row = &mut self.row;
        row[0] = t;
        row[1] = kinetic;
        row[2] = total;
        row[3] = books.ext_work;
        row[4] = global;
        let audit = total - books.ext_work - books.setpoint_work;
        self.total.push(t, audit);
        self.events.observe(t, ctrl);
        if self.first_total.is_none() {
            self.first_total = Some(total);
        }
        if log_it {
            let beta_g = if self.kind == ControllerKind::GlobalTank {
                g.beta
            } else {
                1.0
            };
            self.fill_row(
                ctrl,
                &p,
                books,
                audit,
                [beta_g, g.alpha],
                kinetic - level_kinetic,
            );
            self.log.push_row(&self.row);
        }
    }

    /// How far the kinetic energy of the last recorded state exceeds what the run could
    /// have given it: `K ÷ (max(S(0), 0) + 1 J + |W_ext| + |W_setpoints| + clamped-in)`,
    /// with `S(0)` the first recorded total. Every law stays below 1 up to its own
    /// generation; a run far above has diverged.
    pub fn kinetic_over_budget(&self, books: &Books) -> (f64, f64) {
        let budget = self.first_total.unwrap_or(0.0).max(0.0)
            + 1.0
            + books.ext_work.abs()
            + books.setpoint_work.abs()
            + books.clamp_added;
        (self.last_kinetic / budget, budget)
    }

    /// The rest of a logged row: joints, audit terms, task coordinates.
    fn fill_row(
        &mut self,
        ctrl: &Controller,
        p: &PlantSample,
        books: &Books,
        audit: f64,
        [beta_g, alpha_g]: [f64; 2],
        kinetic_residual: f64,
    ) {
        let lay = &self.lay;
        let n = lay.n;
        let row = &mut self.row;
        let tau = cio::torque(ctrl);
        for j in 0..n {
            row[lay.q0 + j] = p.q[j];
            row[lay.q0 + n + j] = p.qd[j];
            row[lay.q0 + 2 * n + j] = tau[j];
        }
        let e = lay.extra0;
        row[e] = audit;
        row[e + 1] = books.setpoint_work;
        row[e + 2] = books.clamp_added - books.clamp_removed;
        row[e + 3] = p.qd.dot(p.tau_ext);
        row[e + 4] = beta_g;
        row[e + 5] = alpha_g;
        row[e + 6] = kinetic_residual;
        for j in 0..n {
            row[e + 7 + j] = p.tau_ext[j];
        }
        let mut c = lay.x0;
        for i in 0..lay.levels {
            let x = cio::level(ctrl, i).x;
            debug_assert_eq!(x.len(), lay.coord_lens[i]);
            row[c..c + x.len()].copy_from_slice(x);
            c += x.len();
        }
        for i in 0..lay.levels {
            let x_hat = cio::level(ctrl, i).x_hat;
            row[c..c + x_hat.len()].copy_from_slice(x_hat);
            c += x_hat.len();
        }
        for i in 0..lay.levels {
            let target = cio::level(ctrl, i).target;
            row[c..c + target.len()].copy_from_slice(target);
            c += target.len();
        }
    }

    /// The log and the summary of the finished run (`ctrl` after its last evaluation).
    pub fn finish(self, sc: &Scenario, ctrl: &Controller, run: RunInfo) -> (Log, Summary) {
        let levels = (0..self.lay.levels)
            .map(|i| {
                let a = &self.levels[i];
                let l = cio::level(ctrl, i);
                let (settling_time, overshoot) = self.settling[i].result();
                LevelSummary {
                    level: i + 1,
                    name: sc.levels[i].name.clone(),
                    max_level_energy: a.max_value,
                    max_level_energy_increase: a.max_rise,
                    level_energy_generated: a.generated,
                    active_intervals: a.intervals.clone(),
                    initial_level_energy: self.first_levels[i],
                    final_level_energy: a.last,
                    final_error: l.error,
                    max_deviation: self.max_dev[i],
                    min_tank: (self.min_tank[i].is_finite()).then_some(self.min_tank[i]),
                    beta_switches: l.beta_switches,
                    rank_min: self.rank_min[i],
                    rank_max: self.rank_max[i],
                    settling_time,
                    overshoot,
                }
            })
            .collect();
        let books = run.books;
        let summary = Summary {
            scenario: sc.name.clone(),
            controller: controller_name(self.kind).into(),
            mode: run.mode.name().into(),
            duration: sc.duration,
            control_rate: sc.control_rate,
            substeps: sc.substeps,
            integration_step: sc.step(),
            log_every: sc.log_every,
            steps: run.steps,
            wall_time_s: run.wall_time_s,
            energy_generated: self.total.generated,
            energy_generated_above_noise: self.total.generated_above_noise,
            max_energy_increase: self.total.max_rise,
            active_intervals: self.total.intervals.clone(),
            rise_causes: self
                .events
                .explain(sc, &self.total.intervals, &self.total.rises),
            noise_threshold: NOISE_THRESHOLD,
            initial_total: self.first_total.unwrap_or(0.0),
            final_total: self.row[2],
            ext_work: books.ext_work,
            setpoint_work: books.setpoint_work,
            clamp_added: books.clamp_added,
            clamp_removed: books.clamp_removed,
            min_global_tank: self.min_global.is_finite().then_some(self.min_global),
            global_beta_switches: cio::global(ctrl).beta_switches,
            residual_level: cio::has_residual_level(ctrl),
            port_paid: ctrl.report().port_paid(),
            port_deficit: ctrl.report().port_deficit(),
            port_reserve: cio::port(ctrl).0,
            refined_steps: run.refined_steps,
            integrator_error: run.integrator_error,
            min_port_scale: self.min_port_scale,
            port_limited_samples: ctrl.report().port_limited_samples(),
            integrator_energy_error: None,
            levels,
        };
        (self.log, summary)
    }
}

/// What the loop knows of a finished run besides the recorded rows.
#[derive(Clone, Copy, Debug)]
pub struct RunInfo {
    /// Mode.
    pub mode: Mode,
    /// RK4 steps taken.
    pub steps: usize,
    /// Wall time of the loop (s).
    pub wall_time_s: f64,
    /// Energy bookkeeping at the end.
    pub books: Books,
    /// Continuous mode, tank laws: steps redone in shorter ones because the audited
    /// energy rose over them.
    pub refined_steps: usize,
    /// The rise of those steps that the shorter ones did not repeat (J).
    pub integrator_error: f64,
}
