//! `strata run`, `strata reproduce`, `strata scenarios`: closed-loop simulations with a
//! progress bar, written out by `strata-sim` (logs, summaries, figures, report).

use clap::Args;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::Instant;
use strata_control::ControllerKind;
use strata_sim::{
    controller_name, parse_controller, run_study, write_study, Mode, Scenario, StudyOptions,
    EMBEDDED,
};

/// Arguments of `strata run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Scenario file (TOML, see docs/scenario-format.md) or embedded scenario name
    /// (`strata scenarios` lists them).
    scenario: String,
    /// Controller(s) to run: classical, local, global or all (default: the scenario's).
    #[arg(long, value_parser = ["classical", "local", "global", "all"])]
    controller: Option<String>,
    /// Output directory (default: `out/<scenario>`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Integration mode (default: the scenario's).
    #[arg(long, value_parser = ["continuous", "sampled"])]
    mode: Option<String>,
    /// Log every control period (default: the scenario's `log_every`, about 100 Hz when
    /// it gives none). The energy audit uses every period either way.
    #[arg(long)]
    full_log: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

/// Arguments of `strata reproduce`.
#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// What to reproduce: `paper-sim` (Section V-A; with the decoupling checks),
    /// `paper-experiment` (Section V-B in simulation; with sampled mode at 200 Hz) or
    /// `all` (both, into `out/<name>`). Each writes per-controller logs and summaries in
    /// both modes, five figures (`energies`, `errors`, `level_energies`,
    /// `level_potentials`, `deviations`; PNG and SVG; the report names the paper's figure
    /// each corresponds to), `report.md` and `study.json`.
    #[arg(value_parser = ["paper-sim", "paper-experiment", "all"])]
    what: String,
    /// Output directory (default: `out/<what>`; with `all`: `DIR/<name>` for each).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Log every control period (default: the scenario's `log_every`, about 100 Hz when
    /// it gives none). The energy audit uses every period either way.
    #[arg(long)]
    full_log: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

/// A one-line progress bar on standard error (only when it is a terminal).
struct Progress {
    tty: bool,
    quiet: bool,
    label: String,
    last_drawn: Option<(String, usize, u32)>,
    start: Instant,
}

impl Progress {
    fn new(quiet: bool) -> Self {
        Self {
            tty: std::io::stderr().is_terminal(),
            quiet,
            label: String::new(),
            last_drawn: None,
            start: Instant::now(),
        }
    }

    fn update(&mut self, label: &str, f: f64) {
        if self.quiet {
            return;
        }
        let width = 32;
        let filled = ((f.clamp(0.0, 1.0)) * width as f64).round() as usize;
        if label != self.label {
            if self.tty && !self.label.is_empty() {
                eprintln!();
            }
            if !self.tty {
                eprintln!("running {label} …");
            }
            self.label = label.to_owned();
            self.start = Instant::now();
        }
        if !self.tty {
            return;
        }
        let key = (
            label.to_owned(),
            filled,
            (100.0 * f.clamp(0.0, 1.0)).round() as u32,
        );
        if self.last_drawn.as_ref() == Some(&key) {
            return;
        }
        self.last_drawn = Some(key);
        let bar: String = "#".repeat(filled) + &"-".repeat(width - filled);
        let mut e = std::io::stderr().lock();
        let _ = write!(
            e,
            "\r{label:<28} [{bar}] {:>3.0}% {:>6.2}s",
            100.0 * f,
            self.start.elapsed().as_secs_f64()
        );
        let _ = e.flush();
    }

    fn finish(&mut self) {
        if self.tty && !self.quiet && !self.label.is_empty() {
            eprintln!();
        }
    }
}

fn kinds_of(arg: &Option<String>, sc: &Scenario) -> Vec<ControllerKind> {
    match arg.as_deref() {
        None => sc.controllers.clone(),
        Some("all") => vec![
            ControllerKind::Classical,
            ControllerKind::LocalTanks,
            ControllerKind::GlobalTank,
        ],
        Some(s) => vec![parse_controller(s).expect("clap checked the name")],
    }
}

fn study(sc: &Scenario, opts: StudyOptions, out: PathBuf, quiet: bool) -> Result<(), String> {
    for w in &sc.warnings {
        eprintln!("warning: {w}");
    }
    let mut bar = Progress::new(quiet);
    let st =
        run_study(sc, &opts, &mut |label, f| bar.update(label, f)).map_err(|e| e.to_string())?;
    bar.finish();
    write_study(&out, &st).map_err(|e| e.to_string())?;
    let mut o = std::io::stdout().lock();
    let _ = writeln!(
        o,
        "scenario {} ({} mode), output in {}",
        sc.name,
        opts.mode.name(),
        out.display()
    );
    for r in &st.runs {
        let m = &r.summary;
        let errs: Vec<String> = m
            .levels
            .iter()
            .map(|l| format!("{:.1e}", l.final_error))
            .collect();
        // Sampled tank laws: what the port guard could not pay, and how far it softened.
        let port = if r.mode == Mode::Sampled && r.kind != ControllerKind::Classical {
            let soft = if m.min_port_scale < 1.0 {
                format!(", softened to γ = {:.3}", m.min_port_scale)
            } else {
                String::new()
            };
            format!(", port deficit {:.3e} J{soft}", m.port_deficit)
        } else if r.mode == Mode::Continuous && m.refined_steps > 0 {
            format!(
                ", integrator error {:.3e} J ({} steps refined)",
                m.integrator_error, m.refined_steps
            )
        } else {
            String::new()
        };
        let _ = writeln!(
            o,
            "  {:<9} energy generated {:.3e} J, max increase {:.3e} J{port}, final errors [{}], {:.2} s",
            controller_name(r.kind),
            m.energy_generated,
            m.max_energy_increase,
            errs.join(", "),
            m.wall_time_s
        );
        if r.mode == Mode::Continuous && m.refined_steps * 20 > m.steps.max(1) {
            let _ = writeln!(
                o,
                "            {} of {} steps had to be refined: the step is long for this robot's dynamics (raise `substeps` under [rates])",
                m.refined_steps, m.steps
            );
        }
        // The largest rise that was not the integrator's noise, with its likely cause.
        if let Some(c) = m
            .rise_causes
            .iter()
            .max_by(|a, b| a.rise.total_cmp(&b.rise))
        {
            let what = c
                .causes
                .first()
                .map_or("no event seen there", |s| s.as_str());
            let _ = writeln!(
                o,
                "            largest rise {:.3e} J over [{:.4}, {:.4}] s: {what}",
                c.rise, c.interval[0], c.interval[1]
            );
        }
    }
    let _ = writeln!(o, "  report: {}", out.join("report.md").display());
    if st.failures.is_empty() {
        return Ok(());
    }
    let failed: Vec<String> = st.failures.iter().map(|e| e.to_string()).collect();
    Err(format!(
        "{} run(s) failed (the others are written above):\n  {}",
        failed.len(),
        failed.join("\n  ")
    ))
}

/// `strata run`.
pub fn run(args: &RunArgs) -> Result<(), String> {
    let sc = Scenario::load(&args.scenario).map_err(|e| e.to_string())?;
    let mode = match args.mode.as_deref() {
        None => sc.mode,
        Some("sampled") => Mode::Sampled,
        Some(_) => Mode::Continuous,
    };
    let kinds = kinds_of(&args.controller, &sc);
    let mut sc = sc;
    if args.full_log {
        sc.log_every = 1;
    }
    // A controller asked for on the command line that the file did not list must still
    // be buildable (e.g. it needs tanks the file does not give).
    for &k in &kinds {
        if !sc.controllers.contains(&k) {
            strata_control::Controller::new(sc.model.clone(), sc.controller_config(k))
                .map_err(|e| format!("controller '{}': {e}", controller_name(k)))?;
            if k == ControllerKind::GlobalTank && sc.global_tank.is_none() {
                return Err(
                    "the global-tank controller needs [global_tank] in the scenario".into(),
                );
            }
            sc.controllers.push(k);
        }
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&sc.name));
    let opts = StudyOptions {
        threads: 0,
        kinds,
        mode,
        compare_modes: false,
        decoupling: false,
        sampled_rates: Vec::new(),
    };
    study(&sc, opts, out, args.quiet)
}

/// `strata reproduce`.
pub fn reproduce(args: &ReproduceArgs) -> Result<(), String> {
    let names: Vec<&str> = if args.what == "all" {
        vec!["paper-sim", "paper-experiment"]
    } else {
        vec![args.what.as_str()]
    };
    for name in names {
        let mut sc = Scenario::load(name).map_err(|e| e.to_string())?;
        if args.full_log {
            sc.log_every = 1;
        }
        let out = match (&args.out, args.what == "all") {
            (Some(o), true) => o.join(name),
            (Some(o), false) => o.clone(),
            (None, _) => PathBuf::from("out").join(name),
        };
        let opts = StudyOptions {
            threads: 0,
            kinds: vec![
                ControllerKind::Classical,
                ControllerKind::LocalTanks,
                ControllerKind::GlobalTank,
            ],
            mode: Mode::Continuous,
            compare_modes: true,
            // The decoupling check reruns cut hierarchies: cheap on the planar robot,
            // too slow on the 17-DOF robot for a default run.
            decoupling: name == "paper-sim",
            // What sampling costs: at the scenario's rate (the other mode) and at 200 Hz.
            sampled_rates: if name == "paper-experiment" {
                vec![200.0]
            } else {
                Vec::new()
            },
        };
        study(&sc, opts, out, args.quiet)?;
    }
    Ok(())
}

/// `strata scenarios`.
pub fn scenarios() -> Result<(), String> {
    let mut o = std::io::stdout().lock();
    for (name, _) in EMBEDDED {
        let sc = Scenario::load(name).map_err(|e| e.to_string())?;
        let _ = writeln!(o, "{name}\t{}", sc.description);
    }
    Ok(())
}
