//! `summary.json` of a run: the energy audit, per-level results and the integrator's own
//! energy error.

use crate::causes::RiseCause;
use serde::Serialize;

/// Per-level results of a run.
#[derive(Clone, Debug, Serialize)]
pub struct LevelSummary {
    /// Level number (1 = highest).
    pub level: usize,
    /// Level name.
    pub name: String,
    /// Largest level energy `S_i` (J).
    pub max_level_energy: f64,
    /// Largest rise of `S_i` over any interval (J).
    pub max_level_energy_increase: f64,
    /// Sum of the rises of `S_i` (J).
    pub level_energy_generated: f64,
    /// Intervals where `S_i` rises by more than the noise threshold per control period.
    pub active_intervals: Vec<[f64; 2]>,
    /// `S_i` at the start and at the end (J).
    pub initial_level_energy: f64,
    /// `S_i` at the end (J).
    pub final_level_energy: f64,
    /// `‖x_i − x_i^d‖` at the end.
    pub final_error: f64,
    /// Largest `‖x̂_i − x_i‖`.
    pub max_deviation: f64,
    /// Smallest local tank energy (J; null without a local tank).
    pub min_tank: Option<f64>,
    /// Clutch switches (local tank).
    pub beta_switches: u64,
    /// Smallest and largest rank used.
    pub rank_min: usize,
    /// Largest rank used.
    pub rank_max: usize,
    /// Last logged time at which `‖x_i − x_i^d‖` exceeds 2 % of its initial value (s;
    /// null for unilateral or rotation levels, or a zero initial error).
    pub settling_time: Option<f64>,
    /// Largest overshoot: how far the error goes past zero along its initial direction,
    /// relative to the initial error (null as for `settling_time`).
    pub overshoot: Option<f64>,
}

/// The integrator's own energy error: the unforced robot, τ = g(q) (gravity compensated,
/// so `½ q̇ᵀMq̇` is conserved), no controller, same RK4 step.
#[derive(Clone, Debug, Serialize)]
pub struct IntegratorCheck {
    /// Simulated time (s).
    pub duration: f64,
    /// RK4 step (s).
    pub step: f64,
    /// Initial kinetic energy (J).
    pub initial_kinetic: f64,
    /// `max |E(t) − E(0)|` (J).
    pub max_abs_error: f64,
    /// The same relative to `E(0)`.
    pub max_rel_error: f64,
    /// `E(T) − E(0)` (J).
    pub final_error: f64,
}

/// `summary.json` of one run.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// `classical`, `local` or `global`.
    pub controller: String,
    /// `continuous` or `sampled`.
    pub mode: String,
    /// Simulated time (s).
    pub duration: f64,
    /// Control rate (Hz).
    pub control_rate: f64,
    /// RK4 steps per control period.
    pub substeps: usize,
    /// RK4 step (s).
    pub integration_step: f64,
    /// Logged every k-th control period.
    pub log_every: usize,
    /// Number of RK4 steps taken.
    pub steps: usize,
    /// Wall time of the simulation loop (s).
    pub wall_time_s: f64,
    /// Sum of the increases of `total − ext_work − setpoint_work` over control periods (J).
    pub energy_generated: f64,
    /// The same, only counting rises above the noise threshold (J).
    pub energy_generated_above_noise: f64,
    /// Largest rise of `total − ext_work − setpoint_work` over any interval (J).
    pub max_energy_increase: f64,
    /// Merged intervals `[t0, t1]` where it rises by more than `noise_threshold` per
    /// control period.
    pub active_intervals: Vec<[f64; 2]>,
    /// The intervals whose rise is at least 1e-6 J, each with the events around it (rank
    /// changes, clutch switches, load steps, set-point changes): the likely causes.
    pub rise_causes: Vec<RiseCause>,
    /// The noise threshold (J per control period).
    pub noise_threshold: f64,
    /// Total storage `S` at the start and the end (J).
    pub initial_total: f64,
    /// `S` at the end (J).
    pub final_total: f64,
    /// `∫ q̇ᵀ τ_ext dt` (J).
    pub ext_work: f64,
    /// Energy put in by set-point changes (jumps of the potentials, J).
    pub setpoint_work: f64,
    /// Energy added to tanks by clamping to `[0, E_max]` after RK4 steps (J, ≥ 0).
    pub clamp_added: f64,
    /// Energy removed by that clamping (J, ≥ 0).
    pub clamp_removed: f64,
    /// Smallest global tank energy (J; null without).
    pub min_global_tank: Option<f64>,
    /// Global clutch switches.
    pub global_beta_switches: u64,
    /// Whether a residual (damping-only) level was added.
    pub residual_level: bool,
    /// Sampled mode, tank laws: energy the port guard paid from its reserve, the tanks
    /// and the potentials (J; the excess of the storage change over the energy the held
    /// torque delivered).
    pub port_paid: f64,
    /// Sampled mode, tank laws: generated energy nothing could pay (J; 0 when
    /// discrete-time passivity held at every sample).
    pub port_deficit: f64,
    /// Continuous mode, tank laws: integration steps over which the audited energy rose
    /// by more than 1e-9 J, redone in steps of `h/16` (`h/256` where it rose again or a
    /// clutch switched), so that switches, valves, rank changes and load edges are met
    /// by short steps.
    pub refined_steps: usize,
    /// Continuous mode, tank laws: the integrator's energy error the refinement found,
    /// the rise of the long steps that the short ones did not repeat (J; not counted in
    /// `energy_generated`, which comes from the refined trajectory).
    pub integrator_error: f64,
    /// Sampled mode, tank laws: the port reserve at the end (J).
    pub port_reserve: f64,
    /// Sampled mode, tank laws: samples whose torque the look-ahead softened before it
    /// was held (its predicted work exceeded half the controller's storage).
    pub port_limited_samples: u64,
    /// Sampled mode, tank laws: the smallest port scale `γ` of the run (1 when the
    /// potentials never paid).
    pub min_port_scale: f64,
    /// The integrator's energy error on the unforced robot (filled by the caller).
    pub integrator_energy_error: Option<IntegratorCheck>,
    /// Per level.
    pub levels: Vec<LevelSummary>,
}
