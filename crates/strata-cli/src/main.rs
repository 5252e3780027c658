//! `strata`: the command-line front end of Strata.

mod campaign_cmd;
mod dynamics_cmd;
mod sim_cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Strictly prioritized impedance control with energy tanks: dynamics, simulation, reports.
#[derive(Parser, Debug)]
#[command(name = "strata", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Evaluate the rigid-body dynamics (M, C, g, RNEA, Ṁ, frame J and J̇) of a robot at
    /// given states and print JSON.
    Dynamics(dynamics_cmd::DynamicsArgs),
    /// Simulate a scenario (file or embedded name) with one or all controllers; writes
    /// `DIR/<controller>/{log.csv, summary.json}`, figures and `DIR/report.md`.
    Run(sim_cmd::RunArgs),
    /// Reproduce a result of the paper: runs the three controllers on `paper-sim`
    /// (Section V-A) or `paper-experiment` (Section V-B) in both modes and writes their
    /// logs, five figures and the report with the paper's checks.
    Reproduce(sim_cmd::ReproduceArgs),
    /// List the embedded scenarios.
    Scenarios,
    /// The passivity campaign: random robots and hierarchies, each run with the three
    /// laws in continuous mode and sampled at 1 kHz, 200 Hz and 50 Hz; prints the errors
    /// by kind and the worst energy and port values per law and mode with their seeds, and
    /// fails if a tank law generated energy or broke the port inequality.
    Campaign(campaign_cmd::CampaignArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Dynamics(args) => dynamics_cmd::run(&args),
        Command::Run(args) => sim_cmd::run(&args),
        Command::Reproduce(args) => sim_cmd::reproduce(&args),
        Command::Scenarios => sim_cmd::scenarios(),
        Command::Campaign(args) => campaign_cmd::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
