//! What happened when the audited energy rose: the events a run records (rank changes,
//! clutch switches) and the scenario's own (load steps, set-point changes), matched to
//! the audit's intervals, so a reported rise names its likely cause.

use crate::controller_io as cio;
use crate::scenario::Scenario;
use serde::Serialize;
use strata_control::Controller;

/// Rises of the audited energy at least this large are explained (J).
pub const EXPLAINED_RISE: f64 = 1e-6;

/// One rise of the audited energy and what happened around it.
#[derive(Clone, Debug, Serialize)]
pub struct RiseCause {
    /// The interval `[t0, t1]` (s).
    pub interval: [f64; 2],
    /// The rise within it (J).
    pub rise: f64,
    /// Events within a control period of the interval ("clutch switch on level 2 at
    /// t = …", "rank of level 3 4 → 3 at t = …", "load 1 starts at t = …", …); empty when
    /// none was seen there.
    pub causes: Vec<String>,
}

/// The events of a run, observed once per control period.
#[derive(Clone, Debug, Default)]
pub struct Events {
    ranks: Vec<usize>,
    switches: Vec<u64>,
    global_switches: u64,
    seen: Vec<(f64, String)>,
}

impl Events {
    /// Notes the rank changes and clutch switches since the last call.
    pub fn observe(&mut self, t: f64, ctrl: &Controller) {
        let r = cio::level_count(ctrl);
        let first = self.ranks.is_empty();
        if first {
            self.ranks = vec![0; r];
            self.switches = vec![0; r];
        }
        for i in 0..r {
            let l = cio::level(ctrl, i);
            if !first && l.rank != self.ranks[i] {
                self.seen.push((
                    t,
                    format!(
                        "rank of level {} {} → {} at t = {t:.4} s",
                        i + 1,
                        self.ranks[i],
                        l.rank
                    ),
                ));
            }
            if l.beta_switches > self.switches[i] {
                self.seen.push((
                    t,
                    format!("clutch switch on level {} at t = {t:.4} s", i + 1),
                ));
            }
            self.ranks[i] = l.rank;
            self.switches[i] = l.beta_switches;
        }
        let g = cio::global(ctrl).beta_switches;
        if g > self.global_switches {
            self.seen
                .push((t, format!("global clutch switch at t = {t:.4} s")));
        }
        self.global_switches = g;
    }

    /// The rises of at least [`EXPLAINED_RISE`] among `intervals` (with their `rises`),
    /// each with the events within one control period of it.
    pub fn explain(&self, sc: &Scenario, intervals: &[[f64; 2]], rises: &[f64]) -> Vec<RiseCause> {
        let h = 1.0 / sc.control_rate;
        let mut scenario_events: Vec<(f64, String)> = Vec::new();
        for (k, l) in sc.external.iter().enumerate() {
            let how = if l.ramp > 0.0 { "ramped" } else { "step" };
            scenario_events.push((
                l.start,
                format!("load {} starts at t = {:.4} s ({how})", k + 1, l.start),
            ));
            if l.end.is_finite() && l.end < sc.duration {
                scenario_events.push((
                    l.end,
                    format!("load {} ends at t = {:.4} s ({how})", k + 1, l.end),
                ));
            }
        }
        for p in &sc.setpoints {
            scenario_events.push((
                p.time,
                format!("set-point of level {} at t = {:.4} s", p.level + 1, p.time),
            ));
        }
        intervals
            .iter()
            .zip(rises)
            .filter(|(_, &r)| r >= EXPLAINED_RISE)
            .map(|(iv, &rise)| {
                let near = |t: f64| t >= iv[0] - h * 1.01 && t <= iv[1] + h * 1.01;
                let mut causes: Vec<String> = self
                    .seen
                    .iter()
                    .chain(&scenario_events)
                    .filter(|(t, _)| near(*t))
                    .map(|(_, s)| s.clone())
                    .collect();
                causes.dedup();
                causes.truncate(8);
                RiseCause {
                    interval: *iv,
                    rise,
                    causes,
                }
            })
            .collect()
    }
}
