//! The paper's experiment (Section V-B, Figs. 7–8), checked in simulation: for scenarios
//! with `paper_checks = "experiment"` (`paper-experiment` and its variants). Each
//! observation of the paper becomes a criterion on the logs of the three controllers.

use super::format::{e, intervals};
use super::Study;
use crate::sim::Run;
use serde::Serialize;
use std::fmt::Write as _;
use strata_control::ControllerKind;

/// Root mean square of a log column (0 if absent or empty).
pub fn rms(run: &Run, column: &str) -> f64 {
    let v = run.log.column(column).unwrap_or_default();
    if v.is_empty() {
        return 0.0;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// Largest value of a log column (0 if absent).
pub fn col_max(run: &Run, column: &str) -> f64 {
    run.log
        .column(column)
        .unwrap_or_default()
        .into_iter()
        .fold(0.0, f64::max)
}

/// Largest rise of a log column above its first value (0 if absent).
pub fn col_rise(run: &Run, column: &str) -> f64 {
    let v = run.log.column(column).unwrap_or_default();
    let first = v.first().copied().unwrap_or(0.0);
    v.into_iter().map(|x| x - first).fold(0.0, f64::max)
}

/// One observation of Section V-B: what the paper says, whether it holds, the numbers.
#[derive(Clone, Debug, Serialize)]
pub struct Observation {
    /// The paper's observation and the criterion used.
    pub expectation: String,
    /// Whether it holds here.
    pub holds: bool,
    /// The measured numbers.
    pub measured: String,
    /// A stricter reading of another observation, reported for information (the paper's
    /// claim is the other row).
    pub stricter_reading: bool,
}

/// The observations of the paper's Section V-B, evaluated on a study with the three
/// controllers (empty if one is missing): each states an observation of the paper, the
/// criterion it is checked by, whether it holds and the numbers measured.
pub fn experiment_observations(study: &Study) -> Vec<Observation> {
    let find = |k: ControllerKind| study.runs.iter().find(|r| r.kind == k);
    let (Some(c), Some(l), Some(g)) = (
        find(ControllerKind::Classical),
        find(ControllerKind::LocalTanks),
        find(ControllerKind::GlobalTank),
    ) else {
        return Vec::new();
    };
    let r = study.scenario.levels.len();
    let mut out = similar_performance(c, l, g, r);
    out.extend(energies(c, l, g, r));
    out.extend(deviations_and_lowest_level(c, l, g, r));
    out
}

/// 1. Similar performance on levels 1 and 2, in two readings.
fn similar_performance(c: &Run, l: &Run, g: &Run, r: usize) -> Vec<Observation> {
    let mut out = Vec::new();
    // 1. Similar performance on levels 1 and 2. The paper compares the curves of Fig. 7;
    // here: the RMS task error of each tank controller differs from the classical one by
    // at most 10 % of the level's largest transient (its largest error in the classical
    // run, i.e. the size of its largest set-point step). A stricter reading (RMS within
    // ±20 % of the classical RMS) is reported as well.
    let mut similar = true;
    let mut strict = true;
    let mut txt = Vec::new();
    for i in 1..=r.min(2) {
        let col = format!("error_{i}");
        let (ec, el, eg) = (rms(c, &col), rms(l, &col), rms(g, &col));
        let step = col_max(c, &col);
        similar &= (el - ec).abs() <= 0.1 * step && (eg - ec).abs() <= 0.1 * step;
        strict &= (el - ec).abs() <= 0.2 * ec && (eg - ec).abs() <= 0.2 * ec;
        txt.push(format!(
            "L{i} RMS error: classical {}, local {}, global {} (largest transient {})",
            e(ec),
            e(el),
            e(eg),
            e(step)
        ));
    }
    out.push(Observation {
        expectation: "similar performance on levels 1–2 for all three controllers (RMS task error of each tank controller within 10 % of the level's largest transient from the classical one)".into(),
        holds: similar,
        measured: txt.join("; "),
        stricter_reading: false,
    });
    // The stricter reading, with what explains a difference: a tank that starts below
    // E_min keeps its clutch open (β = 0) until it has collected E_min.
    let mut why = Vec::new();
    for (name, run) in [("local", l), ("global", g)] {
        let beta = run.log.column("beta_2").unwrap_or_default();
        let t = run.log.column("t").unwrap_or_default();
        if beta.first().is_some_and(|b| *b < 0.5) {
            match beta.iter().position(|b| *b > 0.5) {
                Some(k) => why.push(format!(
                    "{name}: level-2 clutch closed from t = {:.2} s",
                    t[k]
                )),
                None => why.push(format!("{name}: level-2 clutch never closed")),
            }
        }
    }
    let dev = col_max(l, "deviation_2").max(col_max(g, "deviation_2"));
    out.push(Observation {
        expectation: "(stricter reading) RMS task error on levels 1–2 of each tank controller within ±20 % of the classical RMS".into(),
        holds: strict,
        measured: if why.is_empty() {
            txt.join("; ")
        } else {
            format!(
                "{}; the level-2 tank starts below E_min, so β_2 = 0 until it has collected E_min ({}); meanwhile x̂_2 lags x_2 by up to {} rad",
                txt.join("; "),
                why.join(", "),
                e(dev)
            )
        },
        stricter_reading: true,
    });
    out
}

/// 2.–4. The lowest level's potential, and the energy of the classical and the tank
/// controllers.
fn energies(c: &Run, l: &Run, g: &Run, r: usize) -> Vec<Observation> {
    let mut out = Vec::new();
    // 2. Classical level-3 potential grows far more (rise ≥ 2× both tank controllers').
    let pr = format!("potential_{r}");
    let (vc, vl, vg) = (col_rise(c, &pr), col_rise(l, &pr), col_rise(g, &pr));
    out.push(Observation {
        expectation: format!("with the classical controller the level-{r} potential grows far more (largest rise of V_{r} above its initial value ≥ 2× that of both tank controllers)"),
        holds: vc >= 2.0 * vl.max(vg) && vc > 0.0,
        measured: format!(
            "rise of V_{r}: classical {} J, local {} J, global {} J (max V_{r}: {} / {} / {} J)",
            e(vc),
            e(vl),
            e(vg),
            e(col_max(c, &pr)),
            e(col_max(l, &pr)),
            e(col_max(g, &pr))
        ),
        stricter_reading: false,
    });
    // 3. Classical: active periods.
    let cs = &c.summary;
    out.push(Observation {
        expectation: "the classical controller's total energy has active periods (intervals where it rises, and a rise > 1e-3 J)".into(),
        holds: !cs.active_intervals.is_empty() && cs.max_energy_increase > 1e-3,
        measured: format!(
            "{} interval(s) {}, max increase {} J, energy generated {} J",
            cs.active_intervals.len(),
            intervals(&cs.active_intervals),
            e(cs.max_energy_increase),
            e(cs.energy_generated)
        ),
        stricter_reading: false,
    });
    // 4. Both tank controllers passive.
    let (ls, gs) = (&l.summary, &g.summary);
    out.push(Observation {
        expectation: format!(
            "both tank controllers are passive (max energy increase ≤ 1e-6 J, {} mode)",
            ls.mode
        ),
        holds: ls.max_energy_increase <= 1e-6 && gs.max_energy_increase <= 1e-6,
        measured: format!(
            "local {} J, global {} J",
            e(ls.max_energy_increase),
            e(gs.max_energy_increase)
        ),
        stricter_reading: false,
    });
    out
}

/// 5.–7. Deviations on levels 2 and `r`, and the performance on the lowest level.
fn deviations_and_lowest_level(c: &Run, l: &Run, g: &Run, r: usize) -> Vec<Observation> {
    let mut out = Vec::new();
    let (cs, ls, gs) = (&c.summary, &l.summary, &g.summary);
    // 5. Level-2 deviation small (paper < 0.031 rad).
    if r >= 2 {
        let (dl, dg) = (col_max(l, "deviation_2"), col_max(g, "deviation_2"));
        out.push(Observation {
            expectation: "the level-2 deviation ‖x̂_2 − x_2‖ stays small (paper: < 0.031 rad)"
                .into(),
            holds: dl < 0.031 && dg < 0.031,
            measured: format!("max: local {} rad, global {} rad", e(dl), e(dg)),
            stricter_reading: false,
        });
    }
    // 6. Level-3 deviations large compared with level 2.
    if r >= 3 {
        let d2 = col_max(l, "deviation_2").max(col_max(g, "deviation_2"));
        let d3l = col_max(l, &format!("deviation_{r}"));
        let d3g = col_max(g, &format!("deviation_{r}"));
        out.push(Observation {
            expectation: format!("the level-{r} coordinates deviate largely (max ‖x̂_{r} − x_{r}‖ ≥ 10× the largest level-2 deviation, both tank controllers)"),
            holds: d3l.min(d3g) >= 10.0 * d2,
            measured: format!(
                "max ‖x̂_{r} − x_{r}‖: local {} rad, global {} rad; level 2: {} rad",
                e(d3l),
                e(d3g),
                e(d2)
            ),
            stricter_reading: false,
        });
    }
    // 7. Best level-3 performance classical; global better than local.
    let er = format!("error_{r}");
    let (rc, rl, rg) = (rms(c, &er), rms(l, &er), rms(g, &er));
    out.push(Observation {
        expectation: format!("the classical controller performs best on level {r} (smallest RMS error in the original coordinates)"),
        holds: rc <= rl && rc <= rg,
        measured: format!(
            "RMS ‖x_{r} − x_{r}^d‖: classical {}, local {}, global {}",
            e(rc),
            e(rl),
            e(rg)
        ),
        stricter_reading: false,
    });
    let fl = ls.levels[r - 1].final_error;
    let fg = gs.levels[r - 1].final_error;
    out.push(Observation {
        expectation: format!(
            "the global tank ends with a smaller level-{r} error than the local tanks"
        ),
        holds: fg < fl,
        measured: format!(
            "final ‖x_{r} − x_{r}^d‖: global {}, local {} (classical {}); RMS: global {}, local {}",
            e(fg),
            e(fl),
            e(cs.levels[r - 1].final_error),
            e(rg),
            e(rl)
        ),
        stricter_reading: false,
    });
    out
}

/// The observations of Section V-B and the step schedule (nothing without the three
/// controllers).
pub(super) fn section(s: &mut String, study: &Study) {
    let obs = experiment_observations(study);
    if obs.is_empty() {
        return;
    }
    let _ = writeln!(s, "## The paper's observations (Section V-B), checked\n");
    let _ = writeln!(
        s,
        "Each row is an observation of the paper's Section V-B, the quantity that tests it here, and the result. \
         \"Similar performance on levels 1–2\" holds when the RMS task error of each tank controller is within 10 % \
         of the level's largest transient in the classical run from the classical RMS: the curves of the paper's \
         Fig. 7 differ by about that much. The row marked \"stricter reading\" asks for the RMS within ±20 % of the \
         classical RMS and names what makes the difference where it fails; it is information, not one of the \
         paper's statements. The robot is a 17-DOF upper body of the class of the paper's Rollin' Justin with its \
         own step schedule: the rows compare the paper's qualitative statements, not its numbers.\n"
    );
    let _ = writeln!(s, "| observation | holds | measured |\n|---|---|---|");
    for o in &obs {
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            o.expectation,
            if o.holds { "yes" } else { "**no**" },
            o.measured
        );
    }
    s.push('\n');
    let sc = &study.scenario;
    let _ = writeln!(s, "Step schedule (set-point changes):\n");
    let _ = writeln!(s, "| t [s] | level | task | target |\n|---|---|---|---|");
    for p in &sc.setpoints {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            p.time,
            p.level + 1,
            p.task + 1,
            p.target
                .iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    s.push('\n');
}
