//! Command-line interface of `hawk`.

use crate::command::run::RunArgs;
use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Debug, Parser)]
/// The `hawk` command line.
#[command(
    name = "hawk",
    version,
    about = "Hawk-inspired cooperative encirclement guidance of a fixed-wing UAV swarm: run, measure, compare",
    long_about = None
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands of `hawk`; the hidden ones are the processes the others start.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Play one scenario end to end and write a run folder (summary, telemetry, plots).
    Run(RunArgs),
    /// The world of a run over zenoh, whose agents join it from this host or others: it
    /// prepares the run as `hawk run` does, listens (loopback unless --listen says
    /// otherwise), waits for the scenario's N agents (`hawk agent --connect`), plays the run
    /// and writes the run folder here.
    World(crate::command::world::HostArgs),
    /// One UAV's agent, joining a world over zenoh (`hawk world --listen`) from any host:
    /// the world sends it the scenario.
    Agent(hawk_runtime::JoinArgs),
    /// The world process of a multi-process run (started by `hawk run`).
    #[command(name = "run-world", hide = true)]
    RunWorld(hawk_runtime::RunWorldArgs),
    /// One UAV's process of an iceoryx2 run (started by `hawk run`).
    #[command(name = "run-agent", hide = true)]
    RunAgent(hawk_runtime::RunAgentArgs),
    /// The paper's method against its baselines over many seeds: a table with 95% intervals
    /// and the causes of the failures, compare.csv / compare.json / compare.png; or, with
    /// --figure SEED, the paper's Figure 5 for one seed.
    #[command(after_help = crate::campaign::RESULTS_HELP)]
    Compare(crate::campaign::CompareArgs),
    /// The same table for each value of one scenario key, and success against the value.
    #[command(after_help = crate::campaign::RESULTS_HELP)]
    Sweep(crate::campaign::SweepArgs),
    /// A Rerun recording (.rrd) of a finished run folder: the UAVs, threats, targets, anchors,
    /// task sphere, comm links and events in 3D over sim time, the scalars of Figures 7–9
    /// per UAV and the summary. Needs Python with rerun-sdk (tools/rerun/requirements.txt;
    /// the interpreter is $HAWK_PYTHON, else python3). Open it with `rerun FILE.rrd`.
    View(crate::command::view::ViewArgs),
    /// Put the shard folders of one campaign (`compare`/`sweep … --shard I/K --out DIR`)
    /// together into OUT: the same CSV, JSON and plot as the campaign run on one machine.
    Merge(crate::campaign::merge::MergeArgs),
    /// The iceoryx2 floor, the multi-process runtime and the in-process engine for each N,
    /// side by side: bench.json, bench.md and a table.
    Bench(crate::bench::BenchArgs),
    /// One agent of `hawk bench`'s floor barrier (started by `hawk bench`).
    #[command(hide = true)]
    FloorAgent(crate::bench::FloorAgentArgs),
}

/// The `hawk` executable: parses the command line, runs the command, maps its outcome to the
/// exit code (0 success, 1 mission failed, 2 bad input, 3 runtime failure).
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => crate::command::run::execute(&args),
        Command::World(args) => crate::command::world::host_main(&args),
        Command::Agent(args) => hawk_runtime::join_main(&args).map(|()| true),
        Command::RunWorld(args) => hawk_runtime::run_world_main(&args),
        Command::RunAgent(args) => hawk_runtime::run_agent_main(&args).map(|()| true),
        Command::Compare(args) => return crate::campaign::compare_main(&args),
        Command::Sweep(args) => return crate::campaign::sweep_main(&args),
        Command::View(args) => crate::command::view::view_main(&args).map(|()| true),
        Command::Merge(args) => crate::campaign::merge::merge_main(&args).map(|()| true),
        Command::Bench(args) => crate::bench::bench_main(&args),
        Command::FloorAgent(args) => crate::bench::floor_agent_main(&args).map(|()| true),
    };
    match result {
        Ok(true) => ExitCode::from(0),
        Ok(false) => ExitCode::from(1),
        Err(failure) => failure.report(),
    }
}
