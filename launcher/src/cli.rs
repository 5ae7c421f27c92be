//! Command-line interface of `hawk`.

use crate::command::run::RunArgs;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use hawk_agent::safety::methods;
use hawk_runtime::error::Failure;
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
    /// The safety methods this binary knows, one line each: the names `--safety`,
    /// `--methods` and a scenario's `safety` key take.
    Methods,
    /// One agent of `hawk bench`'s floor barrier (started by `hawk bench`).
    #[command(hide = true)]
    FloorAgent(crate::bench::FloorAgentArgs),
}

/// The `hawk` executable: parses the command line, runs the command, maps its outcome to the
/// exit code (0 success, 1 mission failed, 2 bad input, 3 runtime failure).
pub fn main() -> ExitCode {
    main_with(Vec::new())
}

/// A `hawk` that also knows `methods`: the whole command line of `hawk`, for a binary built
/// outside hawk's crates to fly its own methods beside the paper's (`examples/own-method/`).
/// Its multi-process runs start this same binary as their agents, so every agent knows the
/// methods too. A method whose name is taken, or no name at all, is bad input (exit 2).
pub fn main_with(methods: Vec<methods::Method>) -> ExitCode {
    if let Err(e) = crate::log::init() {
        return Failure::BadInput(e).report();
    }
    for m in methods {
        if let Err(e) = methods::register_method(m) {
            return Failure::BadInput(e.into()).report();
        }
    }
    let cli = match Cli::from_arg_matches(&with_method_names(Cli::command()).get_matches()) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    match execute(cli.command) {
        Ok(code) => ExitCode::from(code),
        Err(failure) => failure.report(),
    }
}

/// `hawk ARGS…` inside this process, for a library caller (the Python package): the exit
/// code of a command that ran (0 success, 1 mission failed, 130 interrupted), or its failure.
/// A command line that does not parse is bad input, with clap's message; `--help` too.
pub fn run_args<I, T>(args: I) -> Result<u8, Failure>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let matches = with_method_names(Cli::command())
        .try_get_matches_from(args)
        .map_err(|e| Failure::BadInput(anyhow::anyhow!("{}", e.render().to_string().trim_end())))?;
    let cli = Cli::from_arg_matches(&matches)
        .map_err(|e| Failure::BadInput(anyhow::anyhow!("{}", e.to_string().trim_end())))?;
    execute(cli.command)
}

/// Runs one command: its exit code when it ran (0, 1 or 130), or its failure.
pub fn execute(command: Command) -> Result<u8, Failure> {
    let ran = |r: Result<bool, Failure>| r.map(|ok| if ok { 0 } else { 1 });
    match command {
        Command::Run(args) => ran(crate::command::run::execute(&args)),
        Command::World(args) => ran(crate::command::world::host_main(&args)),
        Command::Agent(args) => ran(hawk_runtime::join_main(&args).map(|()| true)),
        Command::RunWorld(args) => ran(hawk_runtime::run_world_main(&args)),
        Command::RunAgent(args) => ran(hawk_runtime::run_agent_main(&args).map(|()| true)),
        Command::Compare(args) => crate::campaign::compare_main(&args),
        Command::Sweep(args) => crate::campaign::sweep_main(&args),
        Command::View(args) => ran(crate::command::view::view_main(&args).map(|()| true)),
        Command::Merge(args) => ran(crate::campaign::merge::merge_main(&args).map(|()| true)),
        Command::Bench(args) => ran(crate::bench::bench_main(&args)),
        Command::Methods => {
            print!("{}", methods_table());
            Ok(0)
        }
        Command::FloorAgent(args) => ran(crate::bench::floor_agent_main(&args).map(|()| true)),
    }
}

/// `hawk methods`: every known method, its name and its one line.
pub fn methods_table() -> String {
    let all = methods::all();
    let width = all.iter().map(|e| e.method.name().len()).max().unwrap_or(0);
    all.iter()
        .map(|e| format!("{:<width$}  {}\n", e.method.name(), e.doc))
        .collect()
}

/// The help of every `--safety` and `--methods` ends with the names this binary knows.
fn with_method_names(cli: clap::Command) -> clap::Command {
    let names: Vec<String> = methods::all()
        .iter()
        .map(|e| e.method.name().to_owned())
        .collect();
    let known = format!(" Known: {}.", names.join(", "));
    let subcommands: Vec<String> = cli
        .get_subcommands()
        .map(|c| c.get_name().to_owned())
        .collect();
    subcommands.iter().fold(cli, |cli, sub| {
        cli.mut_subcommand(sub, |mut c| {
            for id in ["safety", "methods"] {
                if c.get_arguments().any(|a| a.get_id() == id) {
                    let known = known.clone();
                    c = c.mut_arg(id, |a| {
                        let help = a.get_help().map(|h| h.to_string()).unwrap_or_default();
                        a.help(format!("{help}{known}"))
                    });
                }
            }
            c
        })
    })
}
