//! `hawk`: the command-line launcher. Exit codes: 0 success, 1 mission failed, 2 bad input,
//! 3 runtime failure.

use clap::Parser;
use hawk::cli::{Cli, Command};
use hawk::run::{run_command, RunError};
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run_command(&args),
        Command::World(args) => hawk::runtime::world_main(&args),
        Command::Agent(args) => hawk::runtime::agent_main(&args).map(|()| true),
        Command::Compare(args) => return hawk::campaign::compare_main(&args),
        Command::Sweep(args) => return hawk::campaign::sweep_main(&args),
        Command::Bench(args) => hawk::bench::bench_main(&args),
        Command::FloorAgent(args) => hawk::bench::floor_agent_main(&args).map(|()| true),
    };
    match result {
        Ok(true) => ExitCode::from(0),
        Ok(false) => ExitCode::from(1),
        Err(RunError::BadInput(e)) => {
            eprintln!("hawk: error: {e:#}");
            ExitCode::from(2)
        }
        Err(RunError::Runtime(e)) => {
            eprintln!("hawk: runtime failure: {e:#}");
            ExitCode::from(3)
        }
    }
}
