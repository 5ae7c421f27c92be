//! The hidden command lines of the world and agent processes, and how the launcher builds
//! them. Every process of a run gets the same scenario file — the launcher's effective
//! scenario (file, `--set`s, fault flags), written out as TOML — and the same seed, method
//! and duration, so each builds the same [`RunSpec`] — and the same seeded initial state —
//! itself.

use crate::engine::RunSpec;
use crate::input::load_scenario;
use clap::Args;
use hawk_model::SafetyMethod;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// What every process of a run is started with.
#[derive(Debug, Clone, Args)]
pub struct ChildArgs {
    /// Scenario file (TOML): the launcher's effective scenario.
    pub config: PathBuf,
    /// Scenario overrides, in order (the launcher passes none: its file is already final).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The run's seed.
    #[arg(long)]
    pub seed: u64,
    /// The safety method, by name (as `--safety` of `hawk run`).
    #[arg(long, value_name = "METHOD")]
    pub safety: String,
    /// Sim time to play (s).
    #[arg(long, value_name = "S")]
    pub duration: f64,
    /// The run's iceoryx2 namespace ([`hawk_bus::ipc::RunId`]).
    #[arg(long)]
    pub run_id: String,
    /// The wire protocol version the launcher speaks; a child that speaks another refuses
    /// to start.
    #[arg(long)]
    pub protocol: u32,
    /// The launcher's process id: the child exits if it is not (or no longer) its parent.
    #[arg(long)]
    pub parent: u32,
    /// `--realtime --speed X` of the launcher: the world ticks on the wall clock.
    #[arg(long, value_name = "X")]
    pub realtime_speed: Option<f64>,
    /// `--no-latency` of the launcher: time nothing per tick.
    #[arg(long)]
    pub no_latency: bool,
}

/// `hawk world`: the world process of a multi-process run.
#[derive(Debug, Clone, Args)]
pub struct WorldArgs {
    /// What every process of the run is started with.
    #[command(flatten)]
    pub child: ChildArgs,
    /// Process ids of agents 0, 1, …, recorded in the summary.
    #[arg(long, value_delimiter = ',', required = true)]
    pub agent_pids: Vec<u32>,
    /// The run folder to write (the launcher has already checked it may be written).
    #[arg(long)]
    pub out: PathBuf,
    /// Replace an existing --out folder.
    #[arg(long)]
    pub force: bool,
    /// Skip the PNG plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
    /// Also write deliveries.csv: every peer message the radio delivered.
    #[arg(long)]
    pub log_deliveries: bool,
    /// Also write anchors.csv: every agent's anchor position per tick (`hawk run --rerun`).
    #[arg(long)]
    pub log_anchors: bool,
    /// How long to wait for every agent to connect before tick 0.
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    pub ready_timeout: f64,
    /// How long to wait for the agents' reports of one tick.
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub deadline: f64,
}

/// `hawk agent --id i`: one UAV's process.
#[derive(Debug, Clone, Args)]
pub struct AgentArgs {
    /// What every process of the run is started with.
    #[command(flatten)]
    pub child: ChildArgs,
    /// The UAV this agent flies.
    #[arg(long)]
    pub id: u32,
    /// How long to wait for the world to appear before giving up.
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    pub startup_timeout: f64,
}

impl ChildArgs {
    /// The launcher's view of a run, to hand to its children; `config` is the effective
    /// scenario's file ([`crate::output::folder::scenario_toml`]).
    pub fn for_run(
        config: &Path,
        spec: &RunSpec,
        run_id: &str,
        protocol: u32,
        realtime_speed: Option<f64>,
    ) -> ChildArgs {
        ChildArgs {
            config: config.to_path_buf(),
            set: Vec::new(),
            seed: spec.seed,
            safety: spec.method.name().to_owned(),
            duration: spec.duration,
            run_id: run_id.to_owned(),
            protocol,
            parent: std::process::id(),
            realtime_speed,
            no_latency: false,
        }
    }

    /// The command-line form parsed back by [`ChildArgs`] (the config path comes last).
    pub fn to_args(&self) -> Vec<OsString> {
        let mut out: Vec<OsString> = Vec::new();
        for s in &self.set {
            out.push("--set".into());
            out.push(s.into());
        }
        // `{}` of an f64 is its shortest round-trip form: the child parses the same bits.
        for (flag, value) in [
            ("--seed", self.seed.to_string()),
            ("--safety", self.safety.clone()),
            ("--duration", self.duration.to_string()),
            ("--run-id", self.run_id.clone()),
            ("--protocol", self.protocol.to_string()),
            ("--parent", self.parent.to_string()),
        ] {
            out.push(flag.into());
            out.push(value.into());
        }
        if let Some(x) = self.realtime_speed {
            out.push("--realtime-speed".into());
            out.push(x.to_string().into());
        }
        if self.no_latency {
            out.push("--no-latency".into());
        }
        out.push("--".into());
        out.push(self.config.clone().into_os_string());
        out
    }

    /// The run spec, built exactly as the launcher built it.
    pub fn spec(&self) -> anyhow::Result<RunSpec> {
        let scenario = load_scenario(&self.config, &self.set)?;
        // The launcher placed any nominal-path threats before writing the file.
        crate::placement::ensure_resolved(&scenario)?;
        let method = self
            .safety
            .parse::<SafetyMethod>()
            .map_err(|e| anyhow::anyhow!("--safety: {e}"))?;
        anyhow::ensure!(
            self.duration.is_finite() && self.duration > 0.0,
            "--duration must be positive"
        );
        Ok(RunSpec {
            scenario,
            seed: self.seed,
            method,
            duration: self.duration,
        })
    }
}

/// Seconds from the command line as a [`Duration`] (non-finite or negative → zero).
pub fn seconds(s: f64) -> Duration {
    Duration::try_from_secs_f64(s).unwrap_or(Duration::ZERO)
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
