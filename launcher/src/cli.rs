//! Command-line interface of `hawk`.

use crate::run::run_command;
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "hawk",
    version,
    about = "Hawk-inspired cooperative encirclement guidance of a fixed-wing UAV swarm: run, measure, compare",
    long_about = None
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Play one scenario end to end and write a run folder (summary, telemetry, plots).
    Run(RunArgs),
    /// The world process of a multi-process run (started by `hawk run`).
    #[command(hide = true)]
    World(crate::runtime::WorldArgs),
    /// One UAV's process of a multi-process run (started by `hawk run`).
    #[command(hide = true)]
    Agent(crate::runtime::AgentArgs),
    /// The paper's method against its baselines over many seeds: a table with 95% intervals
    /// and the causes of the failures, compare.csv / compare.json / compare.png; or, with
    /// --figure SEED, the paper's Figure 5 for one seed.
    #[command(after_help = crate::campaign::RESULTS_HELP)]
    Compare(crate::campaign::CompareArgs),
    /// The same table for each value of one scenario key, and success against the value.
    #[command(after_help = crate::campaign::RESULTS_HELP)]
    Sweep(crate::campaign::SweepArgs),
    /// The iceoryx2 floor, the multi-process runtime and the in-process engine for each N,
    /// side by side: bench.json, bench.md and a table.
    Bench(crate::bench::BenchArgs),
    /// One agent of `hawk bench`'s floor barrier (started by `hawk bench`).
    #[command(hide = true)]
    FloorAgent(crate::bench::FloorAgentArgs),
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scenario file (TOML), e.g. configs/paper-4.1.toml.
    pub config: PathBuf,
    // clap prints this text as --help; rustdoc would read <scenario> as an HTML tag.
    #[allow(rustdoc::invalid_html_tags)]
    /// Run folder to write. Default: runs/<scenario>-seed<N>/ (a numbered suffix is added
    /// rather than overwrite an earlier run). An explicit folder that exists is an error
    /// unless --force is given.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace an existing --out folder.
    #[arg(long)]
    pub force: bool,
    /// Seed of the generated initial states (default: the scenario's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Safety layer: proposed | none | apf | distance-cbf | vo-cbf-nothreat | vo-cbf-horizon
    /// (default: the scenario's `safety`). They differ in the threat layer only: the UAV–UAV
    /// avoidance is the same in every method, `none` included.
    #[arg(long, value_name = "METHOD")]
    pub safety: Option<String>,
    /// Simulated duration limit in seconds (default: the scenario's `duration`).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Run the world and all agents in this one process. Default: the world and every UAV
    /// each in its own process, talking over shared memory.
    #[arg(long)]
    pub in_process: bool,
    /// Also write deliveries.csv: every peer message the radio delivered (tick, sender,
    /// receiver).
    #[arg(long)]
    pub log_deliveries: bool,
    /// Override any scenario key, e.g. --set params.D_com=2000 --set n_threats=12.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Fault: drop each message on each link with probability P (= --set
    /// faults.drop_probability=P).
    #[arg(long, value_name = "P")]
    pub drop: Option<f64>,
    /// Fault: delay every delivered message by D ticks, or uniformly by MIN..MAX ticks
    /// (= --set faults.delay_ticks=D or [MIN, MAX]).
    #[arg(long, value_name = "D|MIN..MAX")]
    pub delay: Option<String>,
    /// Fault: agent ID stops answering for good at sim time SECONDS (adds a [[faults.kill]];
    /// repeatable).
    #[arg(long, value_name = "ID@SECONDS")]
    pub kill: Vec<String>,
    /// Fault: agent ID is silent from FROM for DURATION seconds, then resumes (adds a
    /// [[faults.stall]]; repeatable).
    #[arg(long, value_name = "ID@FROM+DURATION")]
    pub stall: Vec<String>,
    /// Tick on the wall clock: one tick every dt / SPEED seconds (sleeping in between). An
    /// agent whose report misses the tick is flown on its last command and the miss is
    /// counted. Real-time runs do not replay byte for byte.
    #[arg(long)]
    pub realtime: bool,
    /// With --realtime: simulated seconds per wall second (default 1).
    #[arg(long, value_name = "X", requires = "realtime")]
    pub speed: Option<f64>,
    /// Skip the PNG plots (faster; telemetry and summary are still written).
    #[arg(long)]
    pub no_plots: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The `hawk` executable: parses the command line, runs the command, maps its outcome to the
/// exit code (0 success, 1 mission failed, 2 bad input, 3 runtime failure).
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run_command(&args),
        Command::World(args) => crate::runtime::world_main(&args),
        Command::Agent(args) => crate::runtime::agent_main(&args).map(|()| true),
        Command::Compare(args) => return crate::campaign::compare_main(&args),
        Command::Sweep(args) => return crate::campaign::sweep_main(&args),
        Command::Bench(args) => crate::bench::bench_main(&args),
        Command::FloorAgent(args) => crate::bench::floor_agent_main(&args).map(|()| true),
    };
    match result {
        Ok(true) => ExitCode::from(0),
        Ok(false) => ExitCode::from(1),
        Err(failure) => failure.report(),
    }
}
