//! The campaign's results: the bounds the tank laws must keep, the violations, and the
//! table `strata campaign` prints.

use super::run::{CaseMode, CaseOutcome, ErrorKind, LAWS, MODES};
use crate::scenario::controller_name;
use std::collections::BTreeMap;
use std::fmt::Write;
use strata_control::ControllerKind;

/// Energy a tank law may generate in a run (J): `max_energy_increase` above it fails.
pub const ENERGY_BOUND: f64 = 1e-6;

/// Sampled mode: port deficit and per-sample port excess a tank law may leave (J).
pub const PORT_BOUND: f64 = 1e-9;

/// What a tank-law run broke.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Broken {
    /// It generated more than [`ENERGY_BOUND`].
    Energy,
    /// Its port deficit exceeds [`PORT_BOUND`].
    PortDeficit,
    /// Its recomputed per-sample port excess exceeds [`PORT_BOUND`].
    PortMargin,
    /// It diverged (its kinetic energy ran away: energy generated without bound).
    Diverged,
}

impl Broken {
    /// A short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            Broken::Energy => "energy generated",
            Broken::PortDeficit => "port deficit",
            Broken::PortMargin => "port excess at a sample",
            Broken::Diverged => "diverged",
        }
    }
}

/// One broken bound of a tank-law run.
#[derive(Clone, Debug)]
pub struct Violation {
    /// The case's seed.
    pub seed: u64,
    /// The law.
    pub law: ControllerKind,
    /// The mode.
    pub mode: CaseMode,
    /// What broke.
    pub broken: Broken,
    /// The value (J; divergence: NaN).
    pub value: f64,
}

impl CaseOutcome {
    /// The bounds the case's tank-law runs break (the classical law runs for comparison
    /// only and has none).
    pub fn violations(&self) -> Vec<Violation> {
        let mut v = Vec::new();
        for r in &self.runs {
            if r.law == ControllerKind::Classical {
                continue;
            }
            let mut push = |broken, value| {
                v.push(Violation {
                    seed: self.seed,
                    law: r.law,
                    mode: r.mode,
                    broken,
                    value,
                })
            };
            match &r.result {
                Ok(m) => {
                    if m.generated > ENERGY_BOUND || m.generated.is_nan() {
                        push(Broken::Energy, m.generated);
                    }
                    if m.port_deficit > PORT_BOUND || m.port_deficit.is_nan() {
                        push(Broken::PortDeficit, m.port_deficit);
                    }
                    if let Some(e) = m.port_margin.filter(|e| *e > PORT_BOUND || e.is_nan()) {
                        push(Broken::PortMargin, e);
                    }
                }
                Err(f) if f.kind == ErrorKind::Diverged => push(Broken::Diverged, f64::NAN),
                Err(_) => {}
            }
        }
        v
    }
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "seed {}: {}, {}: {} {:.3e} J",
            self.seed,
            controller_name(self.law),
            self.mode.label(),
            self.broken.name(),
            self.value
        )
    }
}

/// The worst value of a measure and the seed it came from.
#[derive(Clone, Copy, Debug)]
pub struct Worst {
    /// Value (J; −∞ before any run).
    pub value: f64,
    /// Seed.
    pub seed: Option<u64>,
}

impl Default for Worst {
    fn default() -> Self {
        Self {
            value: f64::NEG_INFINITY,
            seed: None,
        }
    }
}

impl Worst {
    fn add(&mut self, value: f64, seed: u64) {
        if value > self.value || (value.is_nan() && !self.value.is_nan()) {
            *self = Worst {
                value,
                seed: Some(seed),
            };
        }
    }

    fn cell(&self) -> String {
        match self.seed {
            Some(s) => format!("{:.2e} ({s})", self.value),
            None => "–".into(),
        }
    }
}

/// The results of one law in one mode over all cases.
#[derive(Clone, Debug, Default)]
pub struct Cell {
    /// Runs that finished.
    pub finished: usize,
    /// Runs that stopped with an error.
    pub failed: usize,
    /// Largest energy generated.
    pub energy: Worst,
    /// Largest port deficit (sampled).
    pub deficit: Worst,
    /// Largest per-sample port excess (sampled).
    pub margin: Worst,
    /// Runs that broke a bound (tank laws).
    pub violating: usize,
}

/// Everything a campaign found.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    /// Cases generated.
    pub cases: usize,
    /// Cases that loaded.
    pub loaded: usize,
    /// Cases with a load-time warning.
    pub warned: usize,
    /// Load and run errors by kind.
    pub errors: BTreeMap<ErrorKind, usize>,
    /// Per law and mode.
    pub cells: BTreeMap<(usize, CaseMode), Cell>,
    /// Every broken bound.
    pub violations: Vec<Violation>,
    /// How many cases had each trait.
    pub traits: BTreeMap<&'static str, usize>,
}

fn law_index(k: ControllerKind) -> usize {
    LAWS.iter().position(|l| *l == k).unwrap_or(0)
}

impl Tally {
    /// Adds one case.
    pub fn add(&mut self, c: &CaseOutcome) {
        self.cases += 1;
        let t = &c.traits;
        let h = &t.hierarchy;
        for (name, has) in [
            ("tree", t.tree),
            ("Σm_i > n", t.overdetermined()),
            ("dependent tasks", h.dependent),
            ("singular start", t.singular_start),
            ("gravity", t.gravity),
            ("initial velocity", t.moving_start),
            ("push", h.pushes > 0),
            ("wall", h.walls > 0),
            ("set-point step", h.setpoint_steps > 0),
            ("5 levels", h.levels == 5),
            ("≥ 15 joints", t.joints >= 15),
        ] {
            *self.traits.entry(name).or_default() += usize::from(has);
        }
        if let Some(f) = &c.load_error {
            *self.errors.entry(f.kind).or_default() += 1;
            return;
        }
        self.loaded += 1;
        self.warned += usize::from(c.warnings > 0);
        let violations = c.violations();
        for r in &c.runs {
            let cell = self.cells.entry((law_index(r.law), r.mode)).or_default();
            match &r.result {
                Ok(m) => {
                    cell.finished += 1;
                    cell.energy.add(m.generated, c.seed);
                    if r.mode != CaseMode::Continuous {
                        cell.deficit.add(m.port_deficit, c.seed);
                    }
                    if let Some(e) = m.port_margin {
                        cell.margin.add(e, c.seed);
                    }
                }
                Err(f) => {
                    cell.failed += 1;
                    *self.errors.entry(f.kind).or_default() += 1;
                }
            }
            if violations
                .iter()
                .any(|v| v.law == r.law && v.mode == r.mode)
            {
                cell.violating += 1;
            }
        }
        self.violations.extend(violations);
    }

    /// One line per tank-law run that broke a bound, by seed: `seed S: law, mode: what
    /// value J; …`.
    pub fn broken_runs(&self) -> Vec<String> {
        let mut runs: BTreeMap<(u64, usize, CaseMode), Vec<String>> = BTreeMap::new();
        for v in &self.violations {
            runs.entry((v.seed, law_index(v.law), v.mode))
                .or_default()
                .push(format!("{} {:.3e} J", v.broken.name(), v.value));
        }
        runs.into_iter()
            .map(|((seed, law, mode), what)| {
                format!(
                    "seed {seed}: {}, {}: {}",
                    controller_name(LAWS[law]),
                    mode.label(),
                    what.join("; ")
                )
            })
            .collect()
    }

    /// The table: counts, errors by kind, the worst energy, deficit and port excess per
    /// law and mode (each with its seed), and the worst violating seeds.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let runs: usize = self.cells.values().map(|c| c.finished + c.failed).sum();
        let _ = writeln!(
            s,
            "cases {}, loaded {}, with load-time warnings {}; runs {runs} ({} laws × {} modes per case)",
            self.cases,
            self.loaded,
            self.warned,
            LAWS.len(),
            MODES.len()
        );
        let traits: Vec<String> = self
            .traits
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        let _ = writeln!(s, "cases with: {}", traits.join(", "));
        let _ = writeln!(s, "\nerrors by kind:");
        if self.errors.is_empty() {
            let _ = writeln!(s, "  none");
        }
        for (k, v) in &self.errors {
            let _ = writeln!(s, "  {:<42} {v}", k.name());
        }
        let _ = writeln!(
            s,
            "\nworst per law and mode, J (seed); bounds for the tank laws: energy ≤ {ENERGY_BOUND:.0e}, \
             port deficit and per-sample excess ≤ {PORT_BOUND:.0e}"
        );
        let _ = writeln!(
            s,
            "| law | mode | finished | errors | energy generated | port deficit | port excess at a sample | over a bound |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
        for ((law, mode), c) in &self.cells {
            let name = controller_name(LAWS[*law]);
            let over = if *law == 0 {
                "(not asserted)".to_string()
            } else {
                c.violating.to_string()
            };
            let _ = writeln!(
                s,
                "| {name} | {} | {} | {} | {} | {} | {} | {over} |",
                mode.label(),
                c.finished,
                c.failed,
                c.energy.cell(),
                c.deficit.cell(),
                c.margin.cell()
            );
        }
        let _ = writeln!(s, "\ntank-law bounds broken: {}", self.violations.len());
        let mut worst = self.violations.clone();
        worst.sort_by(|a, b| b.value.total_cmp(&a.value));
        for v in worst.iter().take(15) {
            let _ = writeln!(s, "  {v}");
        }
        if worst.len() > 15 {
            let _ = writeln!(s, "  … and {} more", worst.len() - 15);
        }
        s
    }
}
