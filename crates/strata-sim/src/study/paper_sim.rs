//! The paper's simulation (Section V-A, Table I), checked: for scenarios with
//! `paper_checks = "simulation"`. Each row states an expectation of the paper, whether it
//! holds in this study and the numbers measured; the tank sizing compares the scenario's
//! tanks with the paper's rule (25 % of the classical run's largest level energy).

use super::format::e;
use super::Study;
use crate::summary::Summary;
use std::fmt::Write as _;
use strata_control::ControllerKind;

/// The expectations of Section V-A (needs the three controllers; nothing otherwise).
pub(super) fn expectations(s: &mut String, study: &Study) {
    let find = |k: ControllerKind| study.runs.iter().find(|r| r.kind == k);
    if let (Some(c), Some(l), Some(g)) = (
        find(ControllerKind::Classical),
        find(ControllerKind::LocalTanks),
        find(ControllerKind::GlobalTank),
    ) {
        let yes = |b: bool| if b { "yes" } else { "**no**" };
        let (c, l, g) = (&c.summary, &l.summary, &g.summary);
        let _ = writeln!(s, "## The paper's expectations (Section V-A), checked\n");
        let _ = writeln!(s, "| expectation | holds | measured |\n|---|---|---|");
        let _ = writeln!(
            s,
            "| classical: intervals where the total energy rises | {} | {} interval(s), {} J generated |",
            yes(!c.active_intervals.is_empty()),
            c.active_intervals.len(),
            e(c.energy_generated)
        );
        let _ = writeln!(
            s,
            "| classical: level energies rise on all subtask levels | {} | max rises {} J |",
            yes(c.levels[1..]
                .iter()
                .all(|x| x.max_level_energy_increase > 1e-6)),
            c.levels[1..]
                .iter()
                .map(|x| e(x.max_level_energy_increase))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let _ = writeln!(
            s,
            "| both tank controllers never raise the total energy (≤ 1e-6 J) | {} | local {} J, global {} J |",
            yes(l.max_energy_increase <= 1e-6 && g.max_energy_increase <= 1e-6),
            e(l.max_energy_increase),
            e(g.max_energy_increase)
        );
        let _ = writeln!(
            s,
            "| only local tanks keep every level passive (≤ 1e-6 J) | {} | local max level rise {} J; global {} J |",
            yes(l.levels.iter().all(|x| x.max_level_energy_increase <= 1e-6)
                && g.levels.iter().any(|x| x.max_level_energy_increase > 1e-6)),
            e(l.levels.iter().map(|x| x.max_level_energy_increase).fold(0.0, f64::max)),
            e(g.levels.iter().map(|x| x.max_level_energy_increase).fold(0.0, f64::max))
        );
        let settle =
            |m: &Summary| -> Vec<f64> { m.levels.iter().filter_map(|x| x.settling_time).collect() };
        let (sc_, sl, sg) = (settle(c), settle(l), settle(g));
        let fmt = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let all_settled = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        let (tc, tl, tg) = (all_settled(&sc_), all_settled(&sl), all_settled(&sg));
        let _ = writeln!(
            s,
            "| all three converge; the classical one marginally faster (time until every level has settled) | {} | {:.2} s classical, {:.2} s local, {:.2} s global; per level [s]: classical {}; local {}; global {} |",
            yes(tc <= tl + 1e-3 && tc <= tg + 1e-3),
            tc,
            tl,
            tg,
            fmt(&sc_),
            fmt(&sl),
            fmt(&sg)
        );
        let over =
            |m: &Summary| -> Vec<f64> { m.levels.iter().filter_map(|x| x.overshoot).collect() };
        let (oc, ol) = (over(c), over(l));
        let fmtp = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{:.0} %", 100.0 * x))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = writeln!(
            s,
            "| local tanks overshoot less | {} | overshoot classical {}; local {} |",
            yes(oc.iter().zip(&ol).all(|(a, b)| b <= a)),
            fmtp(&oc),
            fmtp(&ol)
        );
        let lowest_last = |v: &[f64]| v.last().is_some_and(|l| v.iter().all(|x| x <= l));
        let mono = |v: &[f64]| v.windows(2).all(|w| w[0] <= w[1]);
        let _ = writeln!(
            s,
            "| lower levels converge later: the lowest level settles last (strictly in level order: {}) | {} | (settling times above, by level) |",
            if mono(&sc_) && mono(&sl) && mono(&sg) { "yes" } else { "no" },
            yes(lowest_last(&sc_) && lowest_last(&sl) && lowest_last(&sg))
        );
        if let Some(worst) = study
            .decoupling
            .iter()
            .filter_map(|d| d.max_accel_rel_diff)
            .reduce(f64::max)
        {
            let _ = writeln!(
                s,
                "| higher levels are never disturbed by lower ones | {} | task accelerations with and without the lower levels differ by ≤ {} (relative) |",
                yes(worst < 1e-9),
                e(worst)
            );
        }
        s.push('\n');
    }
}

/// The paper's tank sizing against the classical run (nothing without one).
pub(super) fn tank_sizing(s: &mut String, study: &Study) {
    let sc = &study.scenario;
    let r = sc.levels.len();
    if let Some(classical) = study
        .runs
        .iter()
        .find(|r| r.kind == ControllerKind::Classical)
    {
        let _ = writeln!(s, "## Tank sizing (paper: E_init = E_max = 25 % of the classical run's max level energy)\n");
        let _ = writeln!(
            s,
            "| level | classical max S_i [J] | 25 % of it [J] | scenario E_init [J] |\n|---|---|---|---|"
        );
        for i in 1..r {
            let l = &classical.summary.levels[i];
            let init = sc.levels[i].tank.map_or("–".to_string(), |t| e(t.initial));
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} |",
                i + 1,
                e(l.max_level_energy),
                e(0.25 * l.max_level_energy),
                init
            );
        }
        let _ = writeln!(
            s,
            "\nThe paper's Table I tank sizes correspond to maxima of 1.51, 1.82, 0.25 and 0.05 J on levels 2–5. \
             On levels 2 and 4 these maxima are the initial potentials, which the model here reproduces; on levels 3 \
             and 5 they depend on the planar robot's kinematic convention, which the paper leaves open (the one used \
             here is described in `docs/theory.md`, robot model): with it the classical maxima are those in the table \
             (about 0.82 J and 0.11 J). The scenario keeps the paper's Table I tank sizes.\n"
        );
    }
}
