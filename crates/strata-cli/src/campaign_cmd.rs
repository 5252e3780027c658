//! `strata campaign`: the passivity campaign (random robots and hierarchies, every law
//! in continuous mode and sampled at 1 kHz, 200 Hz and 50 Hz), and writing one case out
//! as files.

use clap::Args;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;
use strata_sim::campaign::{generate, run_campaign, write_case, CaseOutcome};
use strata_sim::controller_name;

/// Arguments of `strata campaign`.
#[derive(Args, Debug)]
pub struct CampaignArgs {
    /// Number of cases (seeds `SEED .. SEED + CASES`).
    #[arg(long, default_value_t = 200)]
    cases: usize,
    /// First seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Also write `DIR/campaign.md` (the table), `DIR/runs.csv` (every run) and the
    /// files of the worst cases (`DIR/case-<seed>/`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write the robot and scenario of one case into DIR (`robot.urdf`,
    /// `campaign-<SEED>.toml`, for `strata run`) and stop.
    #[arg(long, num_args = 2, value_names = ["SEED", "DIR"])]
    write_case: Option<Vec<String>>,
    /// No progress line.
    #[arg(long, short)]
    quiet: bool,
}

/// Runs `strata campaign`. Fails when a tank law broke a bound.
pub fn run(args: &CampaignArgs) -> Result<(), String> {
    if let Some(w) = &args.write_case {
        let seed: u64 = w[0]
            .parse()
            .map_err(|_| format!("--write-case: '{}' is not a seed (an integer ≥ 0)", w[0]))?;
        let path =
            write_case(&generate(seed), Path::new(&w[1])).map_err(|e| format!("{}: {e}", w[1]))?;
        println!(
            "wrote {} (run it with `strata run {}`)",
            path.display(),
            path.display()
        );
        return Ok(());
    }
    let start = Instant::now();
    let tty = std::io::stderr().is_terminal() && !args.quiet;
    let quiet = args.quiet;
    let progress = move |done: usize, total: usize| {
        if tty {
            eprint!("\r{done}/{total} cases");
        } else if !quiet && total >= 10 && done.is_multiple_of(total / 10) {
            eprintln!("{done}/{total} cases");
        }
    };
    let (tally, outcomes) = run_campaign(args.seed, args.cases, args.jobs, &progress);
    if tty {
        eprintln!();
    }
    let table = format!(
        "strata campaign --cases {} --seed {} ({:.1} s)\n\n{}",
        args.cases,
        args.seed,
        start.elapsed().as_secs_f64(),
        tally.table()
    );
    print!("{table}");
    if let Some(dir) = &args.out {
        write_out(dir, &table, &outcomes, &tally).map_err(|e| format!("{}: {e}", dir.display()))?;
        println!("\nwrote {}", dir.display());
    }
    match tally.violations.len() {
        0 => Ok(()),
        k => Err(format!(
            "the tank laws broke a bound in {k} runs (re-run one with `strata campaign \
             --write-case SEED DIR` and `strata run DIR/campaign-SEED.toml`)"
        )),
    }
}

/// `DIR/campaign.md`, `DIR/runs.csv` and the worst cases' files.
fn write_out(
    dir: &Path,
    table: &str,
    outcomes: &[CaseOutcome],
    tally: &strata_sim::campaign::Tally,
) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join("campaign.md"), table)?;
    let mut csv = String::from(
        "seed,joints,levels,task_dims,law,mode,status,energy_generated,port_deficit,port_excess,message\n",
    );
    for o in outcomes {
        let t = &o.traits;
        let head = format!(
            "{},{},{},{}",
            o.seed, t.joints, t.hierarchy.levels, t.hierarchy.task_dims
        );
        if let Some(f) = &o.load_error {
            let _ = writeln!(
                csv,
                "{head},,,{},,,,\"{}\"",
                f.kind.name(),
                quote(&f.message)
            );
        }
        for r in &o.runs {
            let (law, mode) = (controller_name(r.law), r.mode.label());
            match &r.result {
                Ok(m) => {
                    let margin = m.port_margin.map_or(String::new(), |x| format!("{x:e}"));
                    let _ = writeln!(
                        csv,
                        "{head},{law},{mode},ok,{:e},{:e},{margin},",
                        m.generated, m.port_deficit
                    );
                }
                Err(f) => {
                    let _ = writeln!(
                        csv,
                        "{head},{law},{mode},{},,,,\"{}\"",
                        f.kind.name(),
                        quote(&f.message)
                    );
                }
            }
        }
    }
    std::fs::write(dir.join("runs.csv"), csv)?;
    let mut worst = tally.violations.clone();
    worst.sort_by(|a, b| b.value.total_cmp(&a.value));
    let mut seeds: Vec<u64> = Vec::new();
    for v in worst {
        if !seeds.contains(&v.seed) && seeds.len() < 10 {
            seeds.push(v.seed);
        }
    }
    for s in seeds {
        write_case(&generate(s), &dir.join(format!("case-{s}")))?;
    }
    Ok(())
}

fn quote(s: &str) -> String {
    s.replace('"', "'").replace('\n', " ")
}
