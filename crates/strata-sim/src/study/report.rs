//! The generic Markdown report of a study: what was run, the energy audit and its
//! integrator check, per-level energies and convergence of every controller, figures,
//! the other-mode and sampled-rate comparisons, the decoupling checks and the scenario's
//! parameters. The paper's checks are added for scenarios that declare `paper_checks`.

use super::figures::FIGURES;
use super::format::{e, intervals};
use super::{paper_experiment, paper_sim, Study};
use crate::log::NOISE_THRESHOLD;
use crate::scenario::{controller_name, Mode, PaperChecks, Scenario};
use std::fmt::Write as _;
use strata_control::Stiffness;

/// The Markdown report of a study.
pub fn report(study: &Study) -> String {
    let mut s = String::new();
    header(&mut s, study);
    summary_table(&mut s, study);
    integrator_and_port(&mut s, study);
    rise_causes(&mut s, study);
    levels_table(&mut s, study);
    convergence_table(&mut s, study);
    match study.scenario.paper_checks {
        Some(PaperChecks::Simulation) => {
            paper_sim::expectations(&mut s, study);
            paper_sim::tank_sizing(&mut s, study);
        }
        Some(PaperChecks::Experiment) => paper_experiment::section(&mut s, study),
        None => {}
    }
    figures(&mut s, &study.scenario);
    other_mode(&mut s, study);
    sampled_rates(&mut s, study);
    decoupling(&mut s, study);
    scenario(&mut s, study);
    s
}

/// Title, what was run, what the energy audit is and the integrator check.
fn header(s: &mut String, study: &Study) {
    let sc = &study.scenario;
    let r = sc.levels.len();
    let mode = study.runs.first().map_or(sc.mode, |r| r.mode);
    let _ = writeln!(s, "# Strata report: `{}`\n", sc.name);
    if !sc.description.is_empty() {
        let _ = writeln!(s, "{}\n", sc.description);
    }
    let _ = writeln!(
        s,
        "Robot `{}` ({} DOF), {} s, mode **{}**, control rate {} Hz, {} RK4 step(s) per control period (step {} s), {} level(s){}.\n",
        sc.robot,
        sc.model.nv(),
        sc.duration,
        mode.name(),
        sc.control_rate,
        sc.substeps,
        sc.step(),
        r,
        if study.runs.iter().any(|r| r.summary.residual_level) {
            " plus a damping-only residual level"
        } else {
            ""
        }
    );
    let _ = writeln!(
        s,
        "Energy audit: `total` = kinetic + Σ V_i + Σ tanks (the storage S of (27) plus the global tank); \
         the audited signal is `total − ext_work − setpoint_work`, checked once per control period. \
         *Energy generated* sums its increases; *max increase* is its largest rise over any interval; \
         *active intervals* are where it rises by more than {:.0e} J per control period.\n",
        NOISE_THRESHOLD
    );
    let ic = &study.integrator;
    let _ = writeln!(
        s,
        "Integrator check (the robot alone, τ = g(q), no controller, same RK4 step, {} s from q0 with kinetic energy {:.3} J): \
         max |ΔE| = {:.2e} J ({:.1e} relative). Energy changes well above this are the controller's, not the integrator's.\n",
        ic.duration, ic.initial_kinetic, ic.max_abs_error, ic.max_rel_error
    );
}

/// Per controller: energy generated, largest rise, active intervals, clamping, final errors.
fn summary_table(s: &mut String, study: &Study) {
    let sc = &study.scenario;
    let r = sc.levels.len();
    let _ = writeln!(s, "## Summary\n");
    if !sc.warnings.is_empty() {
        let _ = writeln!(s, "Warnings about the scenario:\n");
        for w in &sc.warnings {
            let _ = writeln!(s, "- {w}");
        }
        let _ = writeln!(s);
    }
    if !study.failures.is_empty() {
        let _ = writeln!(s, "Runs that failed (not in the tables below):\n");
        for e in &study.failures {
            let _ = writeln!(s, "- {e}");
        }
        let _ = writeln!(s);
    }
    let mut head = "| controller | energy generated [J] | max energy increase [J] | active intervals | clamp +/− [J] |".to_string();
    let mut sep = "|---|---|---|---|---|".to_string();
    for i in 1..=r {
        let _ = write!(head, " final error L{i} |");
        sep.push_str("---|");
    }
    head.push_str(" wall time [s] |");
    sep.push_str("---|");
    let _ = writeln!(s, "{head}\n{sep}");
    for run in &study.runs {
        let m = &run.summary;
        let mut line = format!(
            "| {} | {} | {} | {} | {} / {} |",
            m.controller,
            e(m.energy_generated),
            e(m.max_energy_increase),
            intervals(&m.active_intervals),
            e(m.clamp_added),
            e(m.clamp_removed)
        );
        for l in &m.levels {
            let _ = write!(line, " {} |", e(l.final_error));
        }
        let _ = write!(line, " {:.3} |", m.wall_time_s);
        let _ = writeln!(s, "{line}");
    }
    s.push('\n');
}

/// The tank laws' two separations of the controller's energy from the rest: in
/// continuous mode the steps refined because the audited energy rose and the integrator's
/// error they found; in sampled mode the port guard's books.
fn integrator_and_port(s: &mut String, study: &Study) {
    let tank_runs: Vec<_> = study
        .runs
        .iter()
        .filter(|r| r.kind != strata_control::ControllerKind::Classical)
        .collect();
    let Some(first) = tank_runs.first() else {
        return;
    };
    if first.mode == Mode::Continuous {
        let _ = writeln!(
            s,
            "Integration steps over which the audited energy rose by more than the noise threshold are redone in \
             steps of h/16 (h/256 where it rose again); what the long steps made up is the integrator's error, \
             not counted as generated:\n\n| controller | steps refined | integrator error [J] |\n|---|---|---|"
        );
        for r in &tank_runs {
            let m = &r.summary;
            let _ = writeln!(
                s,
                "| {} | {} of {} | {} |",
                m.controller,
                m.refined_steps,
                m.steps,
                e(m.integrator_error)
            );
        }
    } else {
        let _ = writeln!(
            s,
            "Passivity at the controller's port, sample by sample (the held torque's work against the storage; \
             `docs/theory.md`, passivity in discrete time). A plant step whose energy rose beyond the work of the \
             held torque and the loads is refined as in continuous mode; its error is the integrator's:\n\n\
             | controller | port deficit [J] | paid by the guard [J] | smallest γ | samples softened in advance | \
             steps refined | integrator error [J] |\n|---|---|---|---|---|---|---|"
        );
        for r in &tank_runs {
            let m = &r.summary;
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.3} | {} | {} | {} |",
                m.controller,
                e(m.port_deficit),
                e(m.port_paid),
                m.min_port_scale,
                m.port_limited_samples,
                m.refined_steps,
                e(m.integrator_error)
            );
        }
    }
    s.push('\n');
}

/// The rises of the audited energy of at least 1e-6 J, with the events around each.
fn rise_causes(s: &mut String, study: &Study) {
    let runs: Vec<_> = study
        .runs
        .iter()
        .filter(|r| !r.summary.rise_causes.is_empty())
        .collect();
    if runs.is_empty() {
        return;
    }
    let _ = writeln!(
        s,
        "Rises of the audited energy of {} J or more, with what happened within a control \
         period of them (`rise_causes` in `summary.json`):\n",
        e(crate::causes::EXPLAINED_RISE)
    );
    for run in runs {
        for c in &run.summary.rise_causes {
            let what = if c.causes.is_empty() {
                "no switch, rank change or load step seen there".to_string()
            } else {
                c.causes.join("; ")
            };
            let _ = writeln!(
                s,
                "- {} ({}): {} J over [{:.4}, {:.4}] s: {what}",
                run.summary.controller,
                run.summary.mode,
                e(c.rise),
                c.interval[0],
                c.interval[1]
            );
        }
    }
    s.push('\n');
}

/// Per level and controller: largest level energy, its largest rise, clutch switches.
fn levels_table(s: &mut String, study: &Study) {
    let sc = &study.scenario;
    let r = sc.levels.len();
    let _ = writeln!(s, "## Levels\n");
    let _ = writeln!(
        s,
        "`S_i` = ½ v_iᵀΛ_iv_i + V_i + E_i (25). Max rise = largest increase of `S_i` over any interval \
         (without external forces, local tanks keep every level passive: it should be ~0).\n"
    );
    let mut head = "| level | name |".to_string();
    let mut sep = "|---|---|".to_string();
    for run in &study.runs {
        let c = controller_name(run.kind);
        let _ = write!(
            head,
            " {c}: max S_i [J] | {c}: max rise [J] | {c}: β switches |"
        );
        sep.push_str("---|---|---|");
    }
    let _ = writeln!(s, "{head}\n{sep}");
    for i in 0..r {
        let mut line = format!("| {} | {} |", i + 1, sc.levels[i].name);
        for run in &study.runs {
            let l = &run.summary.levels[i];
            let _ = write!(
                line,
                " {} | {} | {} |",
                e(l.max_level_energy),
                e(l.max_level_energy_increase),
                l.beta_switches
            );
        }
        let _ = writeln!(s, "{line}");
    }
    s.push('\n');
}

/// Per level and controller: settling time and overshoot.
fn convergence_table(s: &mut String, study: &Study) {
    let sc = &study.scenario;
    let r = sc.levels.len();
    let _ = writeln!(s, "## Convergence\n");
    let _ = writeln!(
        s,
        "Settling time: last time the task error exceeds 2 % of its initial value. Overshoot: how far the error \
         goes past zero along its initial direction, relative to the initial error (– for unilateral or \
         rotation levels).\n"
    );
    let mut head = "| level |".to_string();
    let mut sep = "|---|".to_string();
    for run in &study.runs {
        let c = controller_name(run.kind);
        let _ = write!(head, " {c}: settling [s] | {c}: overshoot |");
        sep.push_str("---|---|");
    }
    let _ = writeln!(s, "{head}\n{sep}");
    for i in 0..r {
        let mut line = format!("| {} |", i + 1);
        for run in &study.runs {
            let l = &run.summary.levels[i];
            let _ = write!(
                line,
                " {} | {} |",
                l.settling_time.map_or("–".into(), |x| format!("{x:.3}")),
                l.overshoot
                    .map_or("–".into(), |x| format!("{:.1} %", 100.0 * x))
            );
        }
        let _ = writeln!(s, "{line}");
    }
    s.push('\n');
}

/// The figures, with captions and, for a scenario built for one of the paper's results,
/// the paper's figure that shows the same quantities.
fn figures(s: &mut String, sc: &Scenario) {
    let _ = writeln!(s, "## Figures\n");
    for f in &FIGURES {
        let paper = match (f.paper_figure(sc), f.paper.0) {
            (Some(n), PaperChecks::Simulation) => format!(" The paper's Fig. {n} (simulation)."),
            (Some(n), PaperChecks::Experiment) => format!(" The paper's Fig. {n} (experiment)."),
            (None, _) => String::new(),
        };
        let title = f.title;
        let file = f.file;
        let _ = writeln!(
            s,
            "![{title}]({file}.png)\n\n*{}{} — {}*{paper} ([SVG]({file}.svg))\n",
            title[..1].to_uppercase(),
            &title[1..],
            f.caption()
        );
    }
}

/// The runs in the other integration mode, if any.
fn other_mode(s: &mut String, study: &Study) {
    let sc = &study.scenario;
    let r = sc.levels.len();
    if !study.other_mode.is_empty() {
        let other = study.other_mode[0].mode;
        let _ = writeln!(s, "## {} mode for comparison\n", other.name());
        let _ = writeln!(
            s,
            "Sampled mode: the controller runs at {} Hz with zero-order-hold torque and advances x̂ and E by explicit Euler; \
             the plant is integrated with RK4. The tank laws settle every sample at their port, paying from the tanks what \
             sampling generated; an energy rise that remains is their port deficit (in `summary.json`) plus the plant's \
             integration error.\n",
            sc.control_rate
        );
        let mut head =
            "| controller | max energy increase [J] | energy generated [J] |".to_string();
        let mut sep = "|---|---|---|".to_string();
        for i in 1..=r {
            let _ = write!(head, " max ‖Δerror‖ L{i} |");
            sep.push_str("---|");
        }
        let _ = writeln!(s, "{head} wall time [s] |\n{sep}---|");
        for run in &study.other_mode {
            let m = &run.summary;
            let mut line = format!(
                "| {} | {} | {} |",
                m.controller,
                e(m.max_energy_increase),
                e(m.energy_generated)
            );
            let main = study.runs.iter().find(|x| x.kind == run.kind);
            for i in 1..=r {
                let d = main.map(|mr| {
                    let a = mr.log.column(&format!("error_{i}")).unwrap_or_default();
                    let b = run.log.column(&format!("error_{i}")).unwrap_or_default();
                    a.iter()
                        .zip(&b)
                        .map(|(x, y)| (x - y).abs())
                        .fold(0.0, f64::max)
                });
                let _ = write!(line, " {} |", d.map_or("–".into(), e));
            }
            let _ = writeln!(s, "{line} {:.3} |", m.wall_time_s);
        }
        s.push('\n');
    }
}

/// The sampled-mode runs at other control rates, if any.
fn sampled_rates(s: &mut String, study: &Study) {
    let sc = &study.scenario;
    if !study.sampled_rates.is_empty() {
        let _ = writeln!(s, "## Sampled mode at other control rates\n");
        let _ = writeln!(
            s,
            "The controller at the given rate (zero-order hold, explicit Euler on x̂ and E), the plant with the \
             scenario's RK4 step ({} s). The energy the tank controllers then generate is the cost of sampling \
             (continuous mode: the first table). Outputs in `sampled-<rate>Hz/<controller>/`.\n",
            sc.step()
        );
        let _ = writeln!(
            s,
            "| rate [Hz] | controller | max energy increase [J] | energy generated [J] | final errors | wall time [s] |\n|---|---|---|---|---|---|"
        );
        let rows = study
            .other_mode
            .iter()
            .filter(|r| r.mode == Mode::Sampled)
            .map(|r| (sc.control_rate, r))
            .chain(
                study
                    .sampled_rates
                    .iter()
                    .flat_map(|(rate, v)| v.iter().map(move |r| (*rate, r))),
            );
        for (rate, run) in rows {
            let m = &run.summary;
            let errs: Vec<String> = m.levels.iter().map(|l| e(l.final_error)).collect();
            let _ = writeln!(
                s,
                "| {rate} | {} | {} | {} | {} | {:.3} |",
                m.controller,
                e(m.max_energy_increase),
                e(m.energy_generated),
                errs.join(", "),
                m.wall_time_s
            );
        }
        s.push('\n');
    }
}

/// The decoupling checks, if any.
fn decoupling(s: &mut String, study: &Study) {
    if !study.decoupling.is_empty() {
        let _ = writeln!(s, "## Lower levels do not disturb higher ones\n");
        let _ = writeln!(
            s,
            "Each row compares the full hierarchy with the one cut after level k (the rest of the null space goes to the \
             damping-only residual level). *Accel.*: largest difference of the task accelerations ẍ_j (j ≤ k) at the \
             states of the full run, relative — exact decoupling means round-off. *Trajectory*: largest |x_j(t) − x_j'(t)| \
             between the two runs — not zero, because the lower levels move the null-space posture, which enters the \
             higher levels' inertia Λ_j(q).\n"
        );
        let _ = writeln!(s, "| controller | levels kept | accel. rel. diff | trajectory diff per kept level |\n|---|---|---|---|");
        for d in &study.decoupling {
            let tr: Vec<String> = d.max_trajectory_diff.iter().map(|x| e(*x)).collect();
            let _ = writeln!(
                s,
                "| {} | 1–{} | {} | {} |",
                d.controller,
                d.kept,
                d.max_accel_rel_diff.map_or("–".into(), e),
                tr.join(", ")
            );
        }
        s.push('\n');
    }
}

/// The scenario's levels, tasks, gains and tanks.
fn scenario(s: &mut String, study: &Study) {
    let sc = &study.scenario;
    let _ = writeln!(s, "## Scenario\n");
    let _ = writeln!(s, "| level | name | tasks | drift gain K_P | tank (init / max / min) [J] |\n|---|---|---|---|---|");
    for (i, l) in sc.levels.iter().enumerate() {
        let tasks: Vec<String> = l
            .tasks
            .iter()
            .map(|t| {
                let k = match &t.stiffness {
                    Stiffness::Scalar(k) => format!("K = {k}"),
                    Stiffness::Matrix(_) => "K matrix".into(),
                    Stiffness::Unilateral {
                        k,
                        bound,
                        active_below,
                    } => format!(
                        "K = {k} if {} {bound}",
                        if *active_below { "≤" } else { "≥" }
                    ),
                };
                format!("{} ({k})", t.kind.label())
            })
            .collect();
        let tank = l.tank.map_or("–".into(), |t| {
            format!("{} / {} / {}", t.initial, t.max, t.min)
        });
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            i + 1,
            l.name,
            tasks.join("; "),
            l.drift_gain,
            tank
        );
    }
    if let Some(g) = sc.global_tank {
        let _ = writeln!(s, "\nGlobal tank: {} / {} / {} J.", g.initial, g.max, g.min);
    }
}
