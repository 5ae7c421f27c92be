//! The command lines of the processes of a run. A child started by the launcher takes only
//! its identity here (the run file, its id, the launcher's pid, an endpoint): everything about
//! the run is in the run file ([`super::setup::RunFile`]).

use clap::Args;
use std::path::PathBuf;

/// `hawk run-world`: the world process the launcher starts.
#[derive(Debug, Clone, Args)]
pub struct RunWorldArgs {
    /// The run file the launcher wrote.
    #[arg(long, value_name = "FILE")]
    pub run: PathBuf,
    /// The launcher's process id: the world exits if it is not (or no longer) its parent.
    #[arg(long)]
    pub parent: u32,
    /// Over iceoryx2: the process ids of agents 0, 1, …, recorded in the summary.
    #[arg(
        long,
        value_delimiter = ',',
        required_unless_present = "listen",
        conflicts_with = "listen"
    )]
    pub agent_pids: Vec<u32>,
    /// Over zenoh: where to listen for the agents.
    #[arg(long, value_name = "tcp/ADDR:PORT")]
    pub listen: Option<String>,
}

/// `hawk run-agent --id I`: one UAV's process the launcher starts, over iceoryx2.
#[derive(Debug, Clone, Args)]
pub struct RunAgentArgs {
    /// The run file the launcher wrote.
    #[arg(long, value_name = "FILE")]
    pub run: PathBuf,
    /// The launcher's process id: the agent exits if it is not (or no longer) its parent.
    #[arg(long)]
    pub parent: u32,
    /// The UAV this agent flies.
    #[arg(long)]
    pub id: u32,
}

/// `hawk agent --connect tcp/ADDR:PORT --id I`: one UAV's agent joining a world over zenoh.
#[derive(Debug, Args)]
pub struct JoinArgs {
    /// The world's endpoint (its `--listen`).
    #[arg(long, value_name = "tcp/ADDR:PORT")]
    pub connect: String,
    /// The UAV this agent flies (0 … N−1).
    #[arg(long)]
    pub id: u32,
    /// Join only the run with this id (the world refuses the agent if it plays another);
    /// default: whatever run the world plays.
    #[arg(long, value_name = "ID")]
    pub run_id: Option<String>,
    /// How long to try to reach the world, and to wait for the first tick (s).
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    pub startup_timeout: f64,
    /// The run's key, the world's (`hawk world --key-file`): a file of at least 16 bytes.
    /// Without it, the key in HAWK_RUN_KEY if set.
    #[arg(long, value_name = "FILE")]
    pub key_file: Option<PathBuf>,
    /// The host name this agent tells the world (default: this host's). Another name than
    /// the world's makes the world treat the agent as remote — a scheduled kill is then an
    /// order over zenoh, not a SIGKILL — as if it ran on another host.
    #[arg(long, value_name = "NAME", hide = true)]
    pub as_host: Option<String>,
    /// The launcher's process id, when started by `hawk run`.
    #[arg(long, hide = true)]
    pub parent: Option<u32>,
}

/// This host's name, as agents and the world tell each other.
pub fn host_name() -> String {
    nix::unistd::gethostname()
        .ok()
        .and_then(|h| h.into_string().ok())
        .unwrap_or_else(|| "unknown".to_owned())
}
